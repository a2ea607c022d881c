"""Physiological loads: frames from the shape and from landmarks, the load cases, body mass,
the seat, and the load on a model (synthetic bones, blocks; the shared hip where present)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from anatomy import femur, hemipelvis, points_to_scan, rotation, to_scan
from blocks import blocks_parts

from cargen_fe.config import load_toml_overrides, override
from cargen_fe.errors import GeometryError, InputError
from cargen_fe.febio.scenario import Scenario, scenario_to_toml
from cargen_fe.geometry.fitting import fit_line
from cargen_fe.geometry.rays import distances_along
from cargen_fe.joints import HIP
from cargen_fe.layout import joint_layout
from cargen_fe.loads.cases import HIP_CASES, get_load_case, read_load_cases
from cargen_fe.loads.frame import Frame, socket_opening
from cargen_fe.loads.hip_femur import long_bone_frame
from cargen_fe.loads.hip_frames import femur_landmark_frame, pelvis_landmark_frame
from cargen_fe.loads.hip_pelvis import hemipelvis_frame
from cargen_fe.loads.joint_load import (
    GRAVITY,
    JointFrames,
    bone_frames,
    check_body_mass,
    custom_case,
    resolve_load,
    seat_distance,
)
from cargen_fe.loads.landmarks import canonical, place_landmarks, read_landmarks
from cargen_fe.phantom import sphere

ROT = rotation(5.0, -8.0, 12.0)


def _toml_values(text: str):
    return load_toml_overrides(text=text).items()


def _truth(side: str, rot: np.ndarray = ROT) -> np.ndarray:
    """The anatomical axes (rows) in scan coordinates."""
    return rot.T @ np.diag([-1.0 if side == "left" else 1.0, 1.0, 1.0])


def _angles(frame: Frame, truth: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", frame.axes, truth), -1, 1)))


def _frames(side: str, rot: np.ndarray = ROT, **kw):
    f, hp = femur(**kw)
    p, sp = hemipelvis()
    fs, ps = to_scan(f, rot, side), to_scan(p, rot, side)
    hps, sps = points_to_scan(hp, rot, side), points_to_scan(sp, rot, side)
    pf = hemipelvis_frame(ps, sps)
    _, opening, _, _ = socket_opening(sps)
    ff = long_bone_frame(fs, hps, opening=opening, reference=pf)
    return ff, pf


# ---------------------------------------------------------------------------- geometry
def test_fit_line_and_rays():
    t = np.linspace(-5, 5, 11)[:, None]
    line = fit_line(t * np.array([0.0, 0.6, 0.8]) + [1.0, 2.0, 3.0])
    assert abs(line.direction @ [0.0, 0.6, 0.8]) == pytest.approx(1.0)
    assert line.rms == pytest.approx(0.0, abs=1e-12)
    ball = sphere(10.0, 1.0)
    d = distances_along(np.array([[0.0, 0.0, -30.0], [0.0, 0.0, 0.0], [50.0, 0, 0]]),
                        [0, 0, 1.0], ball)
    assert d.ahead[0] == pytest.approx(20.0, abs=0.05)   # the near side of the ball
    assert d.ahead[1] == pytest.approx(10.0, abs=0.05) and d.behind[1] == pytest.approx(
        10.0, abs=0.05)
    assert np.isinf(d.ahead[2]) and np.isinf(d.behind[2])


# ---------------------------------------------------------------------------- frames
@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("condyles", [False, True])
def test_frames_of_synthetic_bones(side, condyles):
    """The frames recover the bones' known axes, on either side, turned in the scan."""
    ff, pf = _frames(side, condyles=condyles, shaft_length=300.0 if condyles else 120.0)
    truth = _truth(side)
    assert ff.side == pf.side == side
    assert _angles(ff, truth).max() < 3.0
    assert _angles(pf, truth).max() < 10.0
    assert ff.origin == pytest.approx(points_to_scan(np.zeros(3), ROT, side), abs=0.2)
    assert ff.details["head_radius_mm"] == pytest.approx(24.0, abs=0.2)
    assert ff.details["neck_shaft_angle_deg"] == pytest.approx(130.0, abs=4.0)
    assert ff.details["x"].startswith("the posterior condylar line" if condyles else
                                      "the pelvis's lateral axis")
    if condyles:
        # the neck plane lies the anteversion (15 degrees) from the condylar line
        assert ff.details["neck_plane_to_x_deg"] == pytest.approx(15.0, abs=3.0)
    d = ff.to_dict()
    assert d["side"] == side and len(d["scan_angles"]) == 3


def test_frames_turn_with_the_bones():
    """Rotating the scan rotates the frames by the same rotation."""
    a, pa = _frames("right", rotation(0, 0, 0))
    b, pb = _frames("right", rotation(20.0, 10.0, -30.0))
    rot = rotation(20.0, 10.0, -30.0)
    assert np.abs(a.axes @ rot.T - b.axes).max() < 0.02
    assert np.abs(pa.axes @ rot.T - pb.axes).max() < 0.02


def test_femur_without_a_shaft_is_refused():
    f, hp = femur(shaft_length=5.0)
    p, sp = hemipelvis()
    with pytest.raises(InputError, match=r"synthetic femur: only \d+ mm of femur shaft is "
                                         r"segmented .* at least 25 mm"):
        long_bone_frame(f, hp, opening=socket_opening(sp)[1], reference=hemipelvis_frame(p, sp))


def test_femur_alone_needs_a_side_cue():
    f, hp = femur()
    with pytest.raises(GeometryError, match="anterior cannot be told"):
        long_bone_frame(f, hp)


# ---------------------------------------------------------------------------- landmarks
def _write_marks(tmp_path, points: dict[str, np.ndarray]):
    """The same landmarks as .mrk.json (LPS), .fcsv (RAS) and a plain CSV."""
    flip = np.array([-1.0, -1.0, 1.0])
    mrk = {"markups": [{"type": "Fiducial", "coordinateSystem": "LPS", "controlPoints": [
        {"label": k, "position": list(v * flip)} for k, v in points.items()]}]}
    (tmp_path / "m.mrk.json").write_text(json.dumps(mrk))
    rows = "\n".join(f"vtkMRMLMarkupsFiducialNode_{i},{v[0]},{v[1]},{v[2]},0,0,0,1,1,1,1,{k},,"
                     for i, (k, v) in enumerate(points.items()))
    (tmp_path / "m.fcsv").write_text("# Markups fiducial file version = 4.11\n"
                                     "# CoordinateSystem = RAS\n# columns = id,x,y,z,ow,ox,oy,"
                                     "oz,vis,sel,lock,label,desc,associatedNodeID\n" + rows)
    (tmp_path / "m.csv").write_text("label,x,y,z\n" + "\n".join(
        f"{k},{v[0]},{v[1]},{v[2]}" for k, v in points.items()))
    return [tmp_path / "m.mrk.json", tmp_path / "m.fcsv", tmp_path / "m.csv"]


def test_landmark_labels():
    assert canonical("R_ASIS") == canonical("asis right") == canonical("RASIS") == "ASIS_R"
    assert canonical("ICN") == "P2" and canonical("lec_l") == "LEC_L"
    assert canonical("SIC_R") == "SIC_R"


def test_landmark_formats_and_frames(tmp_path):
    """One set of landmarks in three formats gives the same points; the pelvis and femur
    frames from them match the synthetic bones' axes."""
    side = "right"
    asis_r = np.array([18.0, 40.0, 95.0])
    pt_r = np.array([-75.0, 41.0, -40.0])
    mid_x = -95.0  # the symmetry plane: x = mid_x in the anatomical frame
    mirror = lambda p: np.array([2 * mid_x - p[0], p[1], p[2]])  # noqa: E731
    anat = {"ASIS_R": asis_r, "ASIS_L": mirror(asis_r), "PT_R": pt_r, "PT_L": mirror(pt_r)}
    scan = {k: points_to_scan(v, ROT, side) for k, v in anat.items()}
    files = _write_marks(tmp_path, scan)
    read = [read_landmarks(f) for f in files]
    assert read[0].system == "LPS" and read[1].system == "RAS" and read[2].system == ""
    for m in read[1:]:
        for k in anat:
            assert m.points[k] == pytest.approx(scan[k])
    assert read[0].points["ASIS_R"] == pytest.approx(scan["ASIS_R"] * [-1, -1, 1])
    p, sp = hemipelvis()
    ps, sps = to_scan(p, ROT, side), points_to_scan(sp, ROT, side)
    right = type(read[0])({k: v for k, v in read[0].points.items() if k.endswith("_R")},
                          read[0].path, read[0].system)
    placed = place_landmarks(right, {"pelvis": ps}, tolerance=12.0)
    assert "converted" in placed.note and placed.points["ASIS_R"] == pytest.approx(
        scan["ASIS_R"])
    fr = pelvis_landmark_frame(read[2], origin=socket_opening(sps)[0])
    # the anterior pelvic plane of these points is tilted by their geometry; its lateral
    # axis is exact and it is a right frame
    assert fr.side == "right" and set(fr.landmarks) == set(anat)
    assert _angles(fr, _truth(side))[0] < 1e-6


def test_femur_landmark_frame(tmp_path):
    side = "left"
    f, hp = femur(condyles=True, shaft_length=300.0)
    p, sp = hemipelvis()
    ff, _ = _frames(side, condyles=True, shaft_length=300.0)
    marks = {"P2": np.array([40.0, 0.0, -350.0]), "MPC": np.array([15.0, -30.0, -360.0]),
             "LPC": np.array([65.0, -30.0, -360.0])}
    scan = {f"{k}_L": points_to_scan(v, ROT, side) for k, v in marks.items()}
    path = tmp_path / "f.csv"
    path.write_text("\n".join(f"{k},{v[0]},{v[1]},{v[2]}" for k, v in scan.items()))
    m = read_landmarks(path)
    fr = femur_landmark_frame(m, head_centre=ff.origin, anterior_hint=ff.axes[1],
                              p1=points_to_scan(np.array([40.0, 0.0, -20.0]), ROT, side),
                              side="left")
    assert fr.side == "left"
    assert _angles(fr, _truth(side)).max() < 1e-6
    assert "posterior condyles" in fr.method and "P1 from the shape" in fr.method


def test_landmarks_missing_a_label(tmp_path):
    path = tmp_path / "pelvis.csv"
    path.write_text("label,x,y,z\nASIS_L,0,0,0\nASIS_R,1,0,0\nPT_L,0,1,0\n")
    m = read_landmarks(path)
    with pytest.raises(InputError, match=r"pelvis.csv: the pelvis frame needs the landmarks "
                                         r"ASIS_L\+ASIS_R\+PT_L\+PT_R or .*the file has "
                                         r"ASIS_L, ASIS_R, PT_L"):
        pelvis_landmark_frame(m, origin=np.zeros(3))


def test_landmarks_without_a_complete_set_name_each_bones_needs(tmp_path):
    """Landmarks on the bones that complete no set of either frame rule: the message says
    what each bone's frame needs."""
    f, hp = femur()
    p, sp = hemipelvis()
    path = tmp_path / "few.csv"
    a = p.points[0]
    path.write_text(f"label,x,y,z\nASIS_L,{a[0]},{a[1]},{a[2]}\n")
    with pytest.raises(InputError, match=r"few.csv: no complete landmark set for a frame: "
                                         r"the pelvis needs ASIS_L\+ASIS_R\+PT_L\+PT_R or .*, "
                                         r"the femur needs P2\+MPC\+LPC or P2\+MEC\+LEC"):
        bone_frames(HIP, f, p, hp, sp, read_landmarks(path))


@pytest.mark.parametrize("text, match", [
    ("label,x,y,z\nASIS_L,0,0\n", "expected label,x,y,z"),
    ("label,x,y,z\nASIS_L,0,a,0\nPT_L,1,2,3\n", "not numbers"),
    ("label,x,y,z\nASIS_L,0,0,0\nasis l,1,1,1\n", "given twice"),
    ("# nothing\n", "no landmarks"),
])
def test_bad_landmark_files(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        read_landmarks(path)
    with pytest.raises(InputError, match="not found"):
        read_landmarks(tmp_path / "missing.fcsv")
    (tmp_path / "x.mrk.json").write_text("{\"no\": 1}")
    with pytest.raises(InputError, match="no 'markups'"):
        read_landmarks(tmp_path / "x.mrk.json")


def test_landmarks_off_the_bones(tmp_path):
    p, _ = hemipelvis()
    path = tmp_path / "far.csv"
    path.write_text("ASIS_L,500,500,500\nASIS_R,600,500,500\n")
    with pytest.raises(InputError, match=r"far.csv: no landmark lies within 5 mm of the "
                                         r"bones"):
        place_landmarks(read_landmarks(path), {"pelvis": p})


# ---------------------------------------------------------------------------- cases
def test_every_case_has_its_sources():
    names = [c.name for c in HIP_CASES]
    assert len(set(names)) == len(names)
    assert {"walking", "walking-heel-strike", "one-leg-stance", "stairs-up",
            "stairs-down"} <= set(names)
    for c in HIP_CASES:
        assert c.magnitude_source and c.direction_source
        assert any(y in c.magnitude_source for y in ("2001", "2012", "2016"))
        fx, fy, fz = c.force
        assert fz < 0 < fx  # distal and lateral on the head (Bergmann 1993)
    assert get_load_case("walking-heel-strike").magnitude == pytest.approx(233.0, abs=0.1)
    assert get_load_case("stairs-down-heel-strike").magnitude == pytest.approx(261.0,
                                                                                  abs=0.1)
    with pytest.raises(InputError, match="unknown load case 'jogging'.*walking-heel-strike"):
        get_load_case("jogging")


def test_load_case_file(tmp_path):
    f = tmp_path / "cases.toml"
    f.write_text('[[case]]\nname = "toe-off"\nforce_bw = [60.0, -10.0, -200.0]\n'
                 'source = "my CD"\n')
    (c,) = read_load_cases(f)
    assert c.name == "toe-off" and c.magnitude_source == "my CD"
    assert get_load_case("toe-off", extra=(c,)) is c
    f.write_text('[[case]]\nname = "x"\nforce_bw = [1, 2]\nsource = "s"\n')
    with pytest.raises(InputError, match="force_bw must be three numbers"):
        read_load_cases(f)
    f.write_text('[[case]]\nname = "x"\nforce_bw = [1, 2, 3]\n')
    with pytest.raises(InputError, match="has no 'source'"):
        read_load_cases(f)


@pytest.mark.parametrize("kg", [0, 500, -70, "heavy"])
def test_bad_body_mass(kg):
    with pytest.raises(InputError, match="body mass"):
        check_body_mass(kg, "subject s01")
    assert check_body_mass(70) == 70.0


# ---------------------------------------------------------------------------- resolve
def test_resolve_load_in_newtons():
    ff, pf = _frames("left")
    frames = JointFrames(head=ff, socket=pf)
    lay = joint_layout(HIP)
    case = get_load_case("walking-heel-strike")
    jl = resolve_load([case, custom_case([0, 0, -1000.0], "scan", "N")], frames, lay, 80.0)
    bw = 80.0 * GRAVITY
    assert jl.body_weight_n == pytest.approx(bw)
    hs, cu = jl.phases
    assert hs.magnitude_n == pytest.approx(2.33 * bw, rel=1e-4)
    # the components along the femur's axes are the case's (a left femur: mirrored frame)
    assert ff.from_scan(hs.force_n) == pytest.approx(np.array(case.force) * bw / 100)
    assert hs.push_n == pytest.approx(hs.force_n)  # the hip's pelvis is driven: the force
    assert cu.force_n == pytest.approx([0, 0, -1000.0]) and cu.frame == "scan"
    vals = jl.scenario_values(0.3)
    s = override(Scenario(), vals)
    assert s.load.control == "force" and s.load.step_names == ("walking-heel-strike",
                                                              "custom2")
    back = override(Scenario(), {f"{k}": v for k, v in _toml_values(scenario_to_toml(s))})
    assert back == s
    with pytest.raises(InputError, match="give the subject's body mass"):
        resolve_load([case], frames, lay)
    with pytest.raises(InputError, match="outside 25-250 kg"):
        resolve_load([case], frames, lay, 500)


def test_seat_is_the_gap_along_the_force():
    parts = blocks_parts(gap=0.8)
    s = seat_distance(parts, joint_layout(HIP), np.array([0.0, 0.0, -1.0]))
    assert s.gap_mm == pytest.approx(0.8) and s.seat_mm == pytest.approx(0.85)
    tilted = seat_distance(parts, joint_layout(HIP), np.array([0.0, 0.6, -0.8]))
    assert tilted.gap_mm == pytest.approx(0.8 / 0.8)
    with pytest.raises(GeometryError, match="points away from the joint"):
        seat_distance(parts, joint_layout(HIP), np.array([0.0, 0.0, 1.0]))
