"""Logfile data files, the main .log, and what the .feb declares about its outputs."""

from __future__ import annotations

import numpy as np
import pytest

from cargen_fe.errors import InputError, ResultsError
from cargen_fe.febio.febfile import read_feb_info
from cargen_fe.febio.logfile import (
    parse_febio_log,
    parse_logfile,
    read_declared_logfiles,
    read_febio_log,
    read_logfile,
)


@pytest.fixture(scope="module")
def sliding(febio_fixtures):
    return febio_fixtures / "blocks_tied_sliding"


def test_element_data(sliding):
    log = read_logfile(sliding / "model_small_stress.txt")
    assert log.columns == ("effective stress", "sx", "sy", "sz", "sxy", "syz", "sxz")
    assert len(log.blocks) == 11
    assert np.array_equal(log.steps, np.arange(11))
    assert np.allclose(log.times, np.linspace(0, 1, 11))
    ids, vm = log.column("effective stress")
    assert np.array_equal(ids, np.arange(109, 217)) and vm.dtype == np.float64
    assert vm.max() == pytest.approx(1.12733020314)
    assert log.stacked("sz").shape == (11, 108)
    assert np.all(log.stacked("effective stress")[0] == 0)
    with pytest.raises(KeyError, match="no column 'Rx'"):
        log.column("Rx")


def test_node_face_and_surface_data(sliding):
    disp = read_logfile(sliding / "model_small_disp.txt")
    assert disp.columns == ("ux", "uy", "uz")
    ids, uz = disp.column("uz")
    assert ids[:3].tolist() == [147, 150, 153] and np.allclose(uz, -0.2)
    cp = read_logfile(sliding / "model_small_cpress.txt")
    assert cp.columns == ("contact pressure", "contact gap")
    assert np.array_equal(cp.column("contact pressure")[0], np.arange(1, 19))
    area = read_logfile(sliding / "model_small_carea.txt")  # space-delimited
    assert area.columns == ("contact area",)
    assert area.column("contact area")[1][0] == pytest.approx(105.302146211)


def test_declared_logfiles(sliding):
    info = read_feb_info(sliding / "model_small.feb")
    logs = read_declared_logfiles(info.logfiles, sliding)
    assert set(logs) == {"model_small_disp.txt", "model_small_stress.txt",
                         "model_small_cpress.txt", "model_small_carea.txt"}
    assert logs["model_small_disp.txt"].kind == "node"
    assert logs["model_small_disp.txt"].set_name == "pelvis_top"
    assert logs["model_small_stress.txt"].kind == "element"
    assert logs["model_small_carea.txt"].kind == "surface"
    # missing files (an early stop) are skipped unless asked otherwise
    assert read_declared_logfiles(info.logfiles, sliding.parent) == {}
    with pytest.raises(ResultsError, match="logfile not found"):
        read_declared_logfiles(info.logfiles, sliding.parent, missing_ok=False)


def test_parse_text_variants():
    text = ("*Step  = 1\n*Time  = 0.5\n*Data  = Rx;Ry;Rz\n1 0.5 -1 2\n2 nan 0 -inf\n"
            "*Step  = 2\n*Time  = 1\n*Data  = Rx;Ry;Rz\n")
    log = parse_logfile(text, "r.txt", kind="node", set_name="fixed")
    assert len(log.blocks) == 2 and log.blocks[1].ids.size == 0
    assert np.isnan(log.blocks[0].values[1, 0]) and log.blocks[0].values[1, 2] == -np.inf
    semi = parse_logfile("*Step = 0\n*Time = 0\n*Data = a;b\n7;1;2\n", delim=";")
    assert semi.column("b")[1].tolist() == [2.0]


def test_malformed_rows_are_named():
    with pytest.raises(ResultsError, match=r"bad\.txt: block at line 1: row 2 has 2 fields"):
        parse_logfile("*Step = 0\n*Time = 0\n*Data = a;b\n1,2,3\n4,5\n", "bad.txt")
    with pytest.raises(ResultsError, match="not numeric"):
        parse_logfile("*Step = 0\n*Time = 0\n*Data = a\n1,abc\n", "bad.txt")
    with pytest.raises(ResultsError, match="before the first"):
        parse_logfile("1,2\n", "bad.txt")


def test_main_log_normal(sliding):
    log = read_febio_log(sliding / "model_small.log")
    assert log.termination == "normal" and log.version == "4.11.0"
    assert log.converged_times.size == 10 and log.last_converged_time == 1.0
    assert log.failed_times.size == 0 and log.errors == ()
    assert len(log.warnings) == 1 and "sliding-elastic" in log.warnings[0]
    assert (log.time_steps_completed, log.total_iterations, log.total_reformations) == (10, 71,
                                                                                       71)
    assert log.elapsed_seconds == pytest.approx(0.311981)


def test_main_log_error_termination(febio_fixtures):
    log = read_febio_log(febio_fixtures / "blocks_error_termination" / "model.log")
    assert log.termination == "error"
    assert log.last_converged_time == pytest.approx(0.567112)
    assert log.last_failed_time == pytest.approx(0.583211)
    assert log.failed_times.size == 6
    assert log.negative_jacobians == 6
    assert log.max_retries_reached and log.max_reformations_reached
    assert "Max nr of reformations reached." in log.errors


def test_parse_error_stdout(febio_fixtures):
    text = (febio_fixtures / "parse_error" / "bad_mat.stdout").read_text()
    log = parse_febio_log(text)
    assert log.termination is None and log.input_failed
    assert log.errors == ('tag "SolidDomain" (line 814) : invalid value for attribute "mat"',)
    assert not (febio_fixtures / "parse_error" / "bad_mat.log").exists()


def test_negative_jacobian_element_ids():
    text = ("\n *************************************************************************\n"
            " *                                ERROR                                  *\n"
            " * Negative jacobian was detected at element 1234 at gauss point 2       *\n"
            " * jacobian = -0.0123                                                    *\n"
            " *************************************************************************\n"
            "Negative jacobian was detected at element 77 at gauss point 1\n"
            " 2 negative jacobians detected.\n\n E R R O R   T E R M I N A T I O N\n")
    log = parse_febio_log(text)
    assert log.negative_jacobian_elements.tolist() == [77, 1234]
    assert log.negative_jacobians == 2 and log.termination == "error"


def test_missing_log(tmp_path):
    with pytest.raises(ResultsError, match="FEBio log not found"):
        read_febio_log(tmp_path / "x.log")


# --- .feb output declarations ---------------------------------------------------------------


def test_feb_info(sliding):
    info = read_feb_info(sliding / "model_small.feb")
    assert info.final_time == pytest.approx(1.0)
    assert info.plot_file == sliding / "model_small.xplt"
    assert info.log_file == sliding / "model_small.log"
    assert info.domains == ("femur_bone", "femur_cart", "pelvis_cart", "pelvis_bone")
    assert info.articulating_surfaces == ("femur_cart_top", "pelvis_cart_bottom")
    tied = [c for c in info.contacts if not c.articulating]
    assert {c.name for c in tied} == {"femur_tie", "pelvis_tie"}
    assert [b.node_set for b in info.boundaries][:1] == ["femur_distal"]
    assert "stress" in info.plot_variables
    assert sliding / "model_small_stress.txt" in info.output_files()


def test_feb_info_steps_and_names(tmp_path):
    feb = tmp_path / "m.feb"
    feb.write_text("""<?xml version="1.0"?>
<febio_spec version="4.0"><Module type="solid"/>
<Mesh><Nodes name="n"><node id="1">0,0,0</node></Nodes>
<Elements type="tet4" name="femur_cart"><elem id="1">1,1,1,1</elem></Elements>
<Surface name="a"><tri3 id="1">1,1,1</tri3></Surface></Mesh>
<Contact><contact type="sliding-elastic" name="j"><primary>a</primary><secondary>b</secondary>
</contact></Contact>
<Step><step id="1"><Control><time_steps>4</time_steps><step_size>0.25</step_size></Control>
</step><step id="2"><Control><time_steps>10</time_steps><step_size>0.1</step_size></Control>
</step></Step>
<Output><plotfile type="febio" file="out.xplt"/><logfile file="run.log">
<node_data data="Rx;Ry;Rz" file="m_reaction.txt" node_set="femur_bone_fixed"/></logfile>
</Output></febio_spec>""")
    info = read_feb_info(feb)
    assert info.final_time == pytest.approx(2.0)
    assert info.plot_file.name == "out.xplt" and info.log_file.name == "run.log"
    assert info.logfiles[0].columns == ("Rx", "Ry", "Rz")
    assert info.logfiles[0].set_name == "femur_bone_fixed" and info.logfiles[0].delim is None
    assert info.articulating_surfaces == ("a", "b")


def test_feb_info_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_feb_info(tmp_path / "none.feb")
    bad = tmp_path / "bad.feb"
    bad.write_text("<febio_spec><Mesh></febio_spec>")
    with pytest.raises(InputError, match=r"bad\.feb: not well-formed XML"):
        read_feb_info(bad)
