"""The results summary, its files, the pictures and the VTU export."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from _xplt_writer import State, Var, block_tets, write_xplt

from cargen_fe.cells import cell_volumes
from cargen_fe.febio.febfile import read_feb_info
from cargen_fe.febio.logfile import parse_logfile, read_declared_logfiles, read_logfile
from cargen_fe.febio.xplt import read_xplt
from cargen_fe.results.locate import load_results
from cargen_fe.results.outputs import summarise_results, write_outputs
from cargen_fe.results.summary import is_cartilage, summarise, von_mises
from cargen_fe.results.tables import format_table, write_summary_csv, write_summary_json
from cargen_fe.stats import weighted_quantile
from cargen_fe.topology import boundary_faces, face_neighbours


@pytest.fixture(scope="module")
def folder(febio_fixtures):
    return febio_fixtures / "blocks_tied_sliding"


@pytest.fixture(scope="module")
def summary(folder):
    info = read_feb_info(folder / "model_small.feb")
    return summarise(read_xplt(folder / "model_small.xplt"), info=info,
                     logfiles=read_declared_logfiles(info.logfiles, folder))


def test_von_mises_known_values():
    s = np.array([[1, 0, 0, 0, 0, 0], [1, 1, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0],
                  [2, -1, 0, 0, 0.5, 0]], dtype=float)
    vm = von_mises(s)
    assert vm[:3] == pytest.approx([1.0, 0.0, np.sqrt(3)])
    assert vm[3] == pytest.approx(np.sqrt(0.5 * (9 + 1 + 4) + 3 * 0.25))
    with pytest.raises(ValueError, match=r"\(k, 6\)"):
        von_mises(np.zeros((3, 3)))


def test_summary_matches_logfile(summary, folder):
    log = read_logfile(folder / "model_small_stress.txt")
    plot = read_xplt(folder / "model_small.xplt")
    dom = next(d for d in plot.mesh.domains if d.name == "femur_cart")
    vol = dict(zip(dom.element_ids.tolist(),
                   np.abs(cell_volumes(plot.mesh.nodes, dom.cells, dom.cell_type)),
                   strict=True))
    assert len(summary.states) == 11
    for st in summary.states:
        ids, eff = log.column("effective stress", st.index)
        w = np.array([vol[int(i)] for i in ids])
        d = st.domain("femur_cart")
        assert d.cartilage and d.n_elements == 108
        assert d.vm_max == pytest.approx(eff.max(), rel=1e-6, abs=1e-12)
        assert d.vm_mean == pytest.approx(np.sum(eff * w) / w.sum(), rel=1e-6, abs=1e-12)
        assert d.vm_p99 == pytest.approx(weighted_quantile(eff, w, 0.99), rel=1e-6, abs=1e-12)
        assert d.vm_p95 == pytest.approx(weighted_quantile(eff, w, 0.95), rel=1e-6, abs=1e-12)
        if eff.max() > 0:
            assert eff[list(ids).index(d.max_element_id)] == pytest.approx(eff.max(), rel=1e-6)
    fin = summary.final.domain("femur_cart")
    assert 0 <= fin.max_position[0] <= 10 and 4 <= fin.max_position[2] <= 5.5
    assert fin.peak_ratio == pytest.approx(fin.vm_max / fin.vm_p99)
    assert not fin.spurious_peak


def test_contact_summary_matches_logfile(summary, folder):
    area = read_logfile(folder / "model_small_carea.txt")
    cp = read_logfile(folder / "model_small_cpress.txt")
    for st in summary.states:
        top = st.surface("femur_cart_top")
        assert top.articulating and top.contact_area_source == "plot"
        assert top.contact_area == pytest.approx(area.column("contact area", st.index)[1][0],
                                                 rel=1e-6)
        p = cp.column("contact pressure", st.index)[1]
        assert top.pressure_max == pytest.approx(p.max(), rel=1e-6, abs=1e-9)
    assert not summary.final.surface("femur_cart_bottom").articulating  # tied


def test_reaction_forces_from_logfile(tmp_path, folder):
    plot = read_xplt(folder / "model_small.xplt")
    ids = plot.mesh.node_ids[plot.mesh.node_sets["femur_distal"]]
    text = ""
    for k, t in enumerate(plot.times):
        text += f"*Step  = {k}\n*Time  = {t:g}\n*Data  = Rx;Ry;Rz\n"
        text += "".join(f"{i},0.5,0,{-t}\n" for i in ids)
    log = parse_logfile(text, "m_reaction.txt", kind="node", set_name="femur_distal")
    s = summarise(plot, logfiles={"m_reaction.txt": log})
    r = s.final.reactions[0]
    assert r.node_set == "femur_distal" and r.n_nodes == ids.size
    assert r.force == pytest.approx((0.5 * ids.size, 0.0, -1.0 * ids.size))
    assert s.states[0].reactions[0].force[2] == 0.0


def test_reaction_listed_once_as_the_supports_force(tmp_path, folder):
    """A held set's reaction is listed once: from its logfile when there is one, else from
    the plot file's ``reaction forces`` turned to the logfile's sign (FEBio stores the plot
    variable as minus the logfile's residual)."""
    info = read_feb_info(folder / "model_small.feb")
    assert "femur_distal" in {b.node_set for b in info.boundaries}
    pts, tets = block_tets(2, 2, 2, h=1.0)
    base = np.flatnonzero(pts[:, 2] == 0.0)
    rf = np.zeros((len(pts), 3))
    rf[base] = (0.0, 0.25, -1.0)
    path = write_xplt(tmp_path / "r.xplt", pts,
                      [("femur_bone", "tet4", 1, np.arange(1, len(tets) + 1), tets)],
                      [Var("reaction forces", "node", 3)],
                      [State(1.0, {"reaction forces": rf})],
                      node_sets={"femur_distal": base})
    plot = read_xplt(path)
    only_plot = summarise(plot, info=info).final.reactions
    assert [r.node_set for r in only_plot] == ["femur_distal"]
    assert only_plot[0].force == pytest.approx((0.0, -0.25 * base.size, 1.0 * base.size))
    assert only_plot[0].source.startswith("plot")
    text = "*Step  = 1\n*Time  = 1\n*Data  = Rx;Ry;Rz\n" + "".join(
        f"{i + 1},0,{-0.25},1\n" for i in base)
    log = parse_logfile(text, "m_reaction.txt", kind="node", set_name="femur_distal")
    both = summarise(plot, info=info, logfiles={"m_reaction.txt": log}).final.reactions
    assert [(r.node_set, r.source) for r in both] == [("femur_distal", "m_reaction.txt")]
    assert both[0].force == pytest.approx(only_plot[0].force)


def test_zero_reaction_is_explained(folder):
    info = read_feb_info(folder / "model_small.feb")
    plot = read_xplt(folder / "model_small.xplt")
    log = parse_logfile("*Step = 10\n*Time = 1\n*Data = Rx;Ry;Rz\n1,0,0,0\n4,0,0,0\n", "r.txt",
                        set_name="femur_distal")
    s = summarise(plot, info=info, logfiles={"r.txt": log})
    assert any("prescribed displacement of 0" in n for n in s.notes)


def _field_plot(tmp_path, spike: bool):
    pts, tets = block_tets(6, 6, 3, h=1.0)
    c = pts[tets].mean(axis=1)
    sxx = 1.0 + 0.05 * c[:, 0]  # a smooth field
    if spike:
        sxx[len(sxx) // 2] = 25.0
    stress = np.zeros((len(tets), 6))
    stress[:, 0] = sxx
    path = write_xplt(tmp_path / f"f{int(spike)}.xplt", pts,
                      [("femur_cart", "tet4", 1, np.arange(1, len(tets) + 1), tets)],
                      [Var("stress", "domain", 6)], [State(1.0, {"stress": {0: stress}})])
    return read_xplt(path)


def test_von_mises_statistics_are_volume_weighted(tmp_path):
    """A cold region of many small elements does not hide a hot region of few big ones.

    A bar of 21 columns of 6 equal tets: 20 columns 0.45 mm wide at 1 MPa (volume 9 mm^3,
    120 tets) and one 1 mm wide at 10 MPa (volume 1 mm^3, 6 tets). By volume 10 % of the bar
    is at 10 MPa, so its 95th and 99th percentiles are 10 and its mean 1.9 MPa; counting
    elements the hot column is 4.8 % and the 95th percentile would be 1 MPa.
    """
    pts, tets = block_tets(21, 1, 1, h=1.0)
    i = np.rint(pts[:, 0]).astype(int)
    pts[:, 0] = np.where(i <= 20, 0.45 * i, 10.0)
    hot = pts[tets].mean(axis=1)[:, 0] > 9.0
    assert hot.sum() == 6
    stress = np.zeros((len(tets), 6))
    stress[:, 0] = np.where(hot, 10.0, 1.0)
    path = write_xplt(tmp_path / "bar.xplt", pts,
                      [("femur_cart", "tet4", 1, np.arange(1, len(tets) + 1), tets)],
                      [Var("stress", "domain", 6)], [State(1.0, {"stress": {0: stress}})])
    d = summarise(read_xplt(path)).final.domain("femur_cart")
    assert d.vm_p95 == pytest.approx(10.0) and d.vm_p99 == pytest.approx(10.0)
    assert d.vm_mean == pytest.approx(1.9)
    assert np.percentile(stress[:, 0], 95) == pytest.approx(1.0)  # what counting would give


def test_spurious_peak_is_flagged(tmp_path):
    smooth = summarise(_field_plot(tmp_path, False)).final.domain("femur_cart")
    assert not smooth.spurious_peak and smooth.peak_ratio < 1.1
    bad_sum = summarise(_field_plot(tmp_path, True))
    bad = bad_sum.final.domain("femur_cart")
    assert bad.spurious_peak and bad.peak_ratio > 10 and bad.jump_ratio > 10
    assert bad.max_element_id in bad.max_jump_elements
    assert any("spurious stress peak" in n for n in bad_sum.notes)


def test_topology_of_a_box():
    pts, tets = block_tets(3, 2, 2)
    pairs = face_neighbours(tets)
    faces, owner = boundary_faces(tets, "tet4")
    assert 2 * len(pairs) + len(faces) == 4 * len(tets)
    assert np.all(pairs[:, 0] < pairs[:, 1])
    a, b, c = (pts[faces[:, i]] for i in range(3))
    n = 0.5 * np.cross(b - a, c - a)
    assert np.linalg.norm(n, axis=1).sum() == pytest.approx(2 * (6 + 6 + 4))
    # outward: the normals point away from the box centre
    centre = pts.mean(axis=0)
    assert np.all(np.einsum("ij,ij->i", n, (a + b + c) / 3 - centre) > 0)
    assert is_cartilage("pelvis_CART") and not is_cartilage("femur_bone")


# --- files ---------------------------------------------------------------------------------


def test_json_and_csv(summary, tmp_path):
    j = write_summary_json(summary, tmp_path / "s.json")
    c = write_summary_csv(summary, tmp_path / "s.csv")
    d = json.loads(j.read_text())
    assert d["n_states"] == 11 and d["units"] == "mm-N-s"
    fem = next(x for x in d["final"]["domains"] if x["domain"] == "femur_cart")
    assert fem["von_mises"]["unit"] == "MPa" and fem["cartilage"] is True
    assert fem["von_mises"]["max"] == pytest.approx(1.12733, rel=1e-5)
    rows = list(csv.DictReader(c.open()))
    assert list(rows[0]) == ["state", "time", "kind", "region", "quantity", "value", "unit"]
    hit = [r for r in rows if r["state"] == "10" and r["region"] == "femur_cart_top"
           and r["quantity"] == "contact_area"]
    assert float(hit[0]["value"]) == pytest.approx(105.302, rel=1e-5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.csv", "s.json"]  # no temp files


def test_table(summary):
    t = format_table(summary)
    assert "von Mises stress (MPa)" in t and "femur_cart *" in t
    assert "femur_cart_top" in t and "articulating" in t and "femur_cart_bottom" not in t


def test_load_results_folders(febio_fixtures):
    rs = load_results(febio_fixtures / "blocks_tied_sliding")
    assert rs.plot is not None and rs.outcome.status == "normal"
    assert rs.info is not None and len(rs.logfiles) == 4
    err = load_results(febio_fixtures / "blocks_error_termination")
    assert err.plot is None and err.outcome.status == "error_termination"
    s = summarise_results(err)
    assert s.states == () and s.status == "error_termination"
    bad = load_results(febio_fixtures / "parse_error")
    assert bad.plot is None and bad.outcome.status == "input_error"
    assert summarise_results(bad).run["exit_code"] == 2


def test_pictures_not_blank(folder, tmp_path):
    from cargen_fe.render import image_variance, render_backend
    from cargen_fe.results.pictures import write_pictures

    plot = read_xplt(folder / "model_small.xplt")
    backends = ["matplotlib"] + (["pyvista"] if render_backend() == "pyvista" else [])
    for b in backends:
        files = write_pictures(plot, tmp_path / b, "m", backend=b)
        names = sorted(f.name for f in files)
        assert names == ["m_hist_femur_cart.png", "m_hist_pelvis_cart.png",
                         "m_pressure_femur_cart_top.png",
                         "m_pressure_femur_cart_top_nodal.png", "m_vonmises_femur_cart.png",
                         "m_vonmises_pelvis_cart.png"]
        for f in files:
            assert f.stat().st_size > 5000
            assert image_variance(f) > 1e-3, f"{f.name} looks blank"


def test_write_outputs_and_vtu(febio_fixtures, tmp_path):
    import meshio

    rs = load_results(febio_fixtures / "blocks_compressed_plot")
    s = summarise_results(rs)
    out = write_outputs(s, rs, tmp_path, pictures=False, vtu=True)
    assert out.errors == () and out.json.exists() and out.csv.exists()
    d = json.loads(out.json.read_text())
    assert d["status"] == "normal" and d["outputs"]["vtu"]
    vtus = [p for p in out.vtu if p.name.startswith("model_comp_0") and p.suffix == ".vtu"]
    assert len(vtus) == 11
    m = meshio.read(vtus[-1])
    assert m.points.shape == (192, 3) and "displacement" in m.point_data
    vm = np.concatenate(m.cell_data["von_mises"])
    ref = np.concatenate([von_mises(rs.plot.element_data("stress", n)) for n in
                          rs.plot.mesh.domain_names])
    np.testing.assert_allclose(vm, ref, rtol=1e-6)
    pvd = (tmp_path / "model_comp.pvd").read_text()
    assert pvd.count("<DataSet") == 11 and 'timestep="1"' in pvd
    surf = meshio.read(tmp_path / "model_comp_surfaces_0010.vtu")
    assert "contact_pressure" in surf.cell_data


def test_secondary_of_single_pass_contact_is_explained(summary):
    """The fixture's sliding contact is single pass: its secondary surface reports no
    pressure, and the summary says why instead of showing a silent zero."""
    notes = [n for n in summary.notes if "secondary surface" in n]
    assert len(notes) == 1
    assert "pelvis_cart_bottom" in notes[0] and "two_pass" in notes[0]
