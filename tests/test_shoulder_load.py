"""The shoulder's FE scenario on the phantom: the scapula's and the humerus's frames, the
published compression cases, and the model the chain writes by default (the humeral head
pushed into the glenoid along its axis)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cargen_fe.phantom as phantom_module
from cargen_fe.errors import InputError
from cargen_fe.joints import SHOULDER
from cargen_fe.layout import joint_layout
from cargen_fe.loads.cases import SHOULDER_CASES, get_load_case, read_load_cases
from cargen_fe.loads.joint_load import bone_frames, custom_case, resolve_load
from cargen_fe.loads.landmarks import read_landmarks
from cargen_fe.loads.shoulder import humerus_frame, scapula_frame
from cargen_fe.phantom import shoulder_phantom

EDGE = 2.5


def _angle(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a)
                                              / np.linalg.norm(b), -1, 1))))


def _glenoid_points(ph):
    """The scapula's points on its face (the dish's spherical part)."""
    s = ph.scapula
    axis = ph.glenoid_axis
    centre = axis * (ph.head_radius + ph.gap - ph.glenoid_radius)
    r = np.linalg.norm(s.points - centre, axis=1)
    return s.points[np.abs(r - ph.glenoid_radius) < 1e-3]


def _head_points(ph):
    h = ph.humerus
    r = np.linalg.norm(h.points, axis=1)
    up = h.points[:, 2] / np.maximum(r, 1e-9) > np.cos(ph.neck_angle)
    return h.points[(np.abs(r - ph.head_radius) < 1e-3) & up]


def test_scapula_frame_of_the_phantom():
    ph = shoulder_phantom(EDGE)
    f = scapula_frame(ph.scapula, _glenoid_points(ph))
    # lateral: out of the glenoid, toward the head (the glenoid axis points from the head
    # to the glenoid)
    assert _angle(f.axes[0], -ph.glenoid_axis) < 3.0
    # superior: away from the farthest point (the body's wedge, inferior and posterior)
    tilted_y = phantom_module._tilt(np.array([[0.0, 1.0, 0.0]]), ph.tilt)[0]
    assert _angle(f.axes[2], tilted_y) < 30.0
    assert "round glenoid" in f.details["superior"]
    # the phantom's body is a wedge: no surface behind the glenoid tells the side
    assert f.details["side_assumed"] and f.side == "right"


def test_scapula_side_from_the_bone_behind_the_glenoid():
    """A scapula whose surface lies posterior of the glenoid: the phantom's shifted back."""
    from cargen_fe.surface import Surface

    ph = shoulder_phantom(EDGE)
    s = ph.scapula
    glenoid = _glenoid_points(ph)
    f0 = scapula_frame(s, glenoid)
    behind = (s.points - f0.origin) @ f0.axes[0] < -3.0
    for sign, side in ((1.0, "right"), (-1.0, "left")):
        pts = s.points.copy()
        pts[behind] -= sign * 6.0 * f0.axes[1]  # the body moved posterior (of a right one)
        f = scapula_frame(Surface(pts, s.faces, "scapula"), glenoid)
        assert not f.details["side_assumed"] and f.side == side
        assert f.details["posterior_offset_mm"] >= 2.0
        assert _angle(f.axes[0], f0.axes[0]) < 1e-6


def test_unknown_side_refuses_an_anterior_load():
    ph = shoulder_phantom(EDGE)
    fr = bone_frames(SHOULDER, ph.humerus, ph.scapula, _head_points(ph), _glenoid_points(ph))
    layout = joint_layout(SHOULDER)
    with pytest.raises(InputError, match="side is not known"):
        resolve_load([custom_case([400.0, 50.0, 0.0], "scapula", "N")], fr, layout)
    resolve_load([custom_case([400.0, 0.0, 30.0], "scapula", "N")], fr, layout)


def test_shoulder_landmarks_are_refused_by_its_frame_rules(tmp_path):
    """The shoulder's frame rules have no landmark frame: a landmark file is refused by
    name, not passed over."""
    ph = shoulder_phantom(EDGE)
    path = tmp_path / "marks.csv"
    c = ph.scapula.points[0]
    path.write_text(f"label,x,y,z\nSAA,{c[0]},{c[1]},{c[2]}\n")
    with pytest.raises(InputError, match="landmark frames are not implemented for the "
                                         "shoulder"):
        bone_frames(SHOULDER, ph.humerus, ph.scapula, _head_points(ph), _glenoid_points(ph),
                    read_landmarks(path))


def test_humerus_frame_follows_the_shaft_and_the_scapula():
    ph = shoulder_phantom(EDGE)
    sf = scapula_frame(ph.scapula, _glenoid_points(ph))
    hf = humerus_frame(ph.humerus, _head_points(ph), sf)
    assert np.linalg.norm(hf.origin) < 0.05  # the head's centre
    assert _angle(hf.axes[2], [0.0, 0.0, 1.0]) < 2.0  # the shaft's axis, toward the head
    assert hf.side == sf.side == "right"
    assert hf.axes[0] @ sf.axes[0] > 0  # lateral the scapula's, across the shaft


def test_too_short_a_humerus_is_refused():
    ph = shoulder_phantom(EDGE, shaft_end=30.0)
    sf = scapula_frame(ph.scapula, _glenoid_points(ph))
    with pytest.raises(InputError, match="segment more of the shaft"):
        humerus_frame(ph.humerus, _head_points(ph), sf)


def test_shoulder_cases_carry_their_sources():
    names = [c.name for c in SHOULDER_CASES]
    assert names == ["compression-444", "compression-222"]
    for c in SHOULDER_CASES:
        assert c.units == "N" and c.frame == "socket" and not c.per_body_weight
        assert "Warner et al. 1998" in c.magnitude_source and c.direction_source
        assert c.force[0] > 0 and c.force[1] == c.force[2] == 0  # lateral on the head
    assert get_load_case("compression-444", "shoulder").magnitude == 444.0
    with pytest.raises(InputError, match="for the hip"):
        get_load_case("compression-444", "hip")


def test_compression_pushes_the_humerus_into_the_glenoid():
    ph = shoulder_phantom(EDGE)
    fr = bone_frames(SHOULDER, ph.humerus, ph.scapula, _head_points(ph), _glenoid_points(ph))
    jl = resolve_load([get_load_case("compression-444", "shoulder")], fr,
                      joint_layout(SHOULDER))
    (p,) = jl.phases
    assert jl.body_mass_kg is None and p.force_bw is None and p.frame == "scapula"
    assert p.magnitude_n == pytest.approx(444.0)
    # the humerus is the driven bone: pushed along the glenoid's axis, into it
    assert _angle(p.push_n, ph.glenoid_axis) < 3.0
    assert "scapula frame" in jl.posture


def test_case_file_in_newtons(tmp_path):
    f = tmp_path / "cases.toml"
    f.write_text('[[case]]\nname = "press"\njoint = "shoulder"\nforce_n = [300, 0, -50]\n'
                 'frame = "socket"\nsource = "my rig"\n')
    (c,) = read_load_cases(f, "shoulder")
    assert c.units == "N" and c.frame == "socket" and c.magnitude == pytest.approx(304.1, 0.01)
    f.write_text('[[case]]\nname = "x"\nforce_n = [1, 2, 3]\nforce_bw = [1, 2, 3]\n'
                 'source = "s"\n')
    with pytest.raises(InputError, match="one of them"):
        read_load_cases(f)


def test_scenario_cases_must_be_names():
    from cargen_fe.febio.scenario import Load

    assert Load(cases=["compression-444"]).cases == ("compression-444",)
    with pytest.raises(InputError, match="load case names"):
        Load(cases=[3])


@pytest.fixture(scope="module")
def shoulder_mesh(tmp_path_factory):
    from cargen_fe.io import write_surface
    from cargen_fe.pipeline import PipelineOptions, run_pipeline

    d = tmp_path_factory.mktemp("shoulder")
    ph = shoulder_phantom(2.0)
    h = write_surface(d / "humerus.ply", ph.humerus)
    s = write_surface(d / "scapula.ply", ph.scapula)
    res = run_pipeline([h, s], d / "out", PipelineOptions.for_joint("shoulder"),
                       stop_after="mesh")
    return ph, res.stages["mesh"].folder


def test_shoulder_model_has_its_default_load(shoulder_mesh, tmp_path):
    from cargen_fe.pipeline import PipelineOptions
    from cargen_fe.stages import feb_stage

    ph, mesh = shoulder_mesh
    opt = PipelineOptions.for_joint("shoulder")
    out = feb_stage(mesh, tmp_path / "model.feb", opt.scenario)
    assert out.summary["load"]["cases"] == ["compression-444"]
    rec = json.loads((tmp_path / "model.load.json").read_text(encoding="utf-8"))
    push = rec["load"]["phases"][0]["push_n"]
    assert np.linalg.norm(push) == pytest.approx(444.0)
    assert _angle(push, ph.glenoid_axis) < 3.0
    text = (tmp_path / "model.feb").read_text(encoding="utf-8")
    assert "humerus_grip" in text and 'type="rigid_force"' in text
    assert "<load_type>TARGET</load_type>" in text


def test_cli_load_none_keeps_the_displacement(shoulder_mesh, tmp_path):
    from cargen_fe.cli import main

    _, mesh = shoulder_mesh
    out = tmp_path / "m.feb"
    assert main(["feb", str(mesh), "-o", str(out), "--load", "none", "--direction", "0",
                 "0", "1", "-q"]) == 0
    assert not (tmp_path / "m.load.json").exists()
    assert 'type="rigid_force"' not in out.read_text(encoding="utf-8")


def test_cli_loads_lists_the_shoulder(capsys):
    from cargen_fe.cli import main

    assert main(["loads", "--joint", "shoulder"]) == 0
    text = capsys.readouterr().out
    assert "compression-444" in text and "444 N" in text and "scapula frame" in text
    assert "Warner" in text


@pytest.mark.slow
@pytest.mark.needs_febio
def test_shoulder_phantom_solves_under_its_default_load(shoulder_mesh, tmp_path):
    """``run --joint shoulder --solve`` on the phantom: the default compression solves to
    normal termination, the contact is reported, and the scapula holds the 444 N."""
    from cargen_fe.pipeline import PipelineOptions
    from cargen_fe.results.phases import phase_results
    from cargen_fe.stages import SolveOptions, feb_stage, solve_stage

    _, mesh = shoulder_mesh
    f = feb_stage(mesh, tmp_path / "model.feb", PipelineOptions.for_joint("shoulder").scenario)
    out = solve_stage(f.value.path, tmp_path / "solve",
                      SolveOptions(timeout=1800, pictures=False))
    assert out.value.status == "normal", out.summary["message"]
    rec = json.loads((tmp_path / "model.load.json").read_text(encoding="utf-8"))
    (p,) = phase_results(out.value, rec)
    assert p.reached and p.reaction_error < 0.01
    assert p.peak_mpa > 0 and p.contact_area_mm2 > 50


def test_demo_shoulder(tmp_path):
    """``cargen-fe demo --joint shoulder``: the phantom shoulder to its model (not solved
    without FEBio), with the shoulder's names and its default load."""
    from cargen_fe.cli import main

    out = tmp_path / "demo"
    assert main(["demo", str(out), "--joint", "shoulder", "--edge", "3", "--febio",
                 str(tmp_path / "no-febio"), "-q"]) == 0
    for f in ("1_cartilage/humeral_cartilage.ply", "1_cartilage/glenoid_cartilage.ply",
              "3_feb/model.feb", "3_feb/model.load.json"):
        assert (out / f).exists(), f
    assert "humerus_cart" in (out / "3_feb" / "model.feb").read_text(encoding="utf-8")
    assert main(["demo", str(out), "--joint", "shoulder", "--gap-layers", "-q"]) != 0
