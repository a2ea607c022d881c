"""Element quality metrics against hand-computed values, the gate and its writers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cargen_fe.errors import QualityError
from cargen_fe.meshing.quality import (
    METRICS,
    QualityThresholds,
    cell_metrics,
    quality_report,
    require_quality,
)
from cargen_fe.meshing.store import format_report_table, write_report_json, write_report_table
from cargen_fe.part import Part
from cargen_fe.render import quality_histograms

A = 2.0  # edge length of the regular tet

REGULAR_TET = np.array([[0, 0, 0], [A, 0, 0], [A / 2, A * np.sqrt(3) / 2, 0],
                        [A / 2, A * np.sqrt(3) / 6, A * np.sqrt(2.0 / 3.0)]])
SLIVER = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.01]])  # 4 nearly coplanar
TRI = np.array([[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0]])
PRISM = np.vstack([TRI, TRI + [0, 0, 1.0]])
CUBE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                 [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1.0]])


def one(points, cell_type, order=None):
    n = {"tet4": 4, "penta6": 6, "hex8": 8}[cell_type]
    cells = np.array([order if order is not None else list(range(n))])
    return {k: float(v[0]) for k, v in cell_metrics(points, cells, cell_type).items()}


def test_regular_tet_by_hand():
    m = one(REGULAR_TET, "tet4")
    assert m["volume"] == pytest.approx(A**3 / (6 * np.sqrt(2)))
    assert m["min_dihedral"] == pytest.approx(np.degrees(np.arccos(1 / 3)))  # 70.5288
    assert m["max_dihedral"] == pytest.approx(70.528779, abs=1e-5)
    for k in ("scaled_jacobian", "radius_ratio", "aspect_ratio", "edge_ratio"):
        assert m[k] == pytest.approx(1.0), k


def test_right_corner_tet_by_hand():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    m = one(p, "tet4")
    assert m["volume"] == pytest.approx(1 / 6)
    assert m["min_dihedral"] == pytest.approx(np.degrees(np.arccos(1 / np.sqrt(3))))  # 54.74
    assert m["max_dihedral"] == pytest.approx(90.0)
    # corner at the origin: det = 1, edge product 1 -> sqrt(2) before clipping; the
    # other corners: det 1 / (1 * sqrt2 * sqrt2) = 0.5 -> 0.7071
    assert m["scaled_jacobian"] == pytest.approx(np.sqrt(2) * 0.5)
    assert m["edge_ratio"] == pytest.approx(np.sqrt(2))
    # inradius (3V/A) = 0.5 / (1.5 + sqrt(3)/2); circumradius = sqrt(3)/2
    r_in = 0.5 / (1.5 + np.sqrt(3) / 2)
    assert m["radius_ratio"] == pytest.approx(3 * r_in / (np.sqrt(3) / 2))
    assert m["aspect_ratio"] == pytest.approx(np.sqrt(2) / (2 * np.sqrt(6) * r_in))


def test_flat_sliver_fails_min_dihedral_and_jacobian():
    m = one(SLIVER, "tet4")
    assert 0 < m["volume"] < 1e-2
    assert m["min_dihedral"] < 2.0
    assert m["max_dihedral"] > 178.0
    assert m["scaled_jacobian"] < 0.05
    assert m["radius_ratio"] < 0.05
    rep = quality_report(SLIVER, np.array([[0, 1, 2, 3]]), "tet4", name="sliver")
    assert not rep.passed
    assert {g.metric for g in rep.failures} == {"min_dihedral", "max_dihedral",
                                                "scaled_jacobian"}


def test_inverted_tet_is_negative_and_fails():
    m = one(REGULAR_TET, "tet4", order=[0, 2, 1, 3])
    assert m["volume"] == pytest.approx(-A**3 / (6 * np.sqrt(2)))
    assert m["scaled_jacobian"] == pytest.approx(-1.0)
    assert m["min_dihedral"] == pytest.approx(70.528779, abs=1e-5)  # shape is still regular
    rep = quality_report(REGULAR_TET, np.array([[0, 2, 1, 3]]), "tet4", name="flipped")
    assert [g.metric for g in rep.failures] == ["volume", "scaled_jacobian"]
    assert "inverted" in rep.message()
    ok = quality_report(REGULAR_TET, np.array([[0, 2, 1, 3]]), "tet4",
                        thresholds=QualityThresholds(allow_inverted=True,
                                                     min_scaled_jacobian=None))
    assert ok.passed


def test_regular_prism_and_cube():
    w = one(PRISM, "penta6")
    assert w["volume"] == pytest.approx(np.sqrt(3) / 4)
    assert w["min_dihedral"] == pytest.approx(60.0)
    assert w["max_dihedral"] == pytest.approx(90.0)
    for k in ("scaled_jacobian", "radius_ratio", "aspect_ratio", "edge_ratio"):
        assert w[k] == pytest.approx(1.0), k
    h = one(CUBE, "hex8")
    assert h["volume"] == pytest.approx(1.0)
    for k in ("min_dihedral", "max_dihedral"):
        assert h[k] == pytest.approx(90.0)
    for k in ("scaled_jacobian", "radius_ratio", "aspect_ratio", "edge_ratio"):
        assert h[k] == pytest.approx(1.0), k


def test_wedge_and_hex_volumes_are_exact_under_affine_maps_and_twist():
    rng = np.random.default_rng(3)
    M = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
    if np.linalg.det(M) < 0:
        M[:, 0] *= -1
    b = np.array([1.0, -2.0, 0.5])
    assert one(PRISM @ M.T + b, "penta6")["volume"] == pytest.approx(
        np.sqrt(3) / 4 * np.linalg.det(M))
    assert one(CUBE @ M.T + b, "hex8")["volume"] == pytest.approx(np.linalg.det(M))
    # a wedge whose top is not parallel: volume = area * mean height (linear top)
    p = PRISM.copy()
    p[3:, 2] = [0.1, 1.0, 0.5]
    assert one(p, "penta6")["volume"] == pytest.approx(np.sqrt(3) / 4 * 1.6 / 3)
    # reversing the bottom triangle (and top) inverts the wedge
    assert one(PRISM, "penta6", order=[0, 2, 1, 3, 5, 4])["volume"] < 0
    assert one(CUBE, "hex8", order=[4, 5, 6, 7, 0, 1, 2, 3])["scaled_jacobian"] < 0


def test_thin_wedge_keeps_its_jacobian_but_not_its_radius_ratio():
    p = np.vstack([TRI, TRI + [0, 0, 0.03]])
    m = one(p, "penta6")
    assert m["scaled_jacobian"] == pytest.approx(1.0)
    assert m["min_dihedral"] == pytest.approx(60.0)
    assert m["radius_ratio"] < 0.1
    assert m["aspect_ratio"] > 10


def test_thresholds_and_report_contents():
    pts = np.vstack([REGULAR_TET, SLIVER + [10, 0, 0]])
    cells = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])
    part = Part("two", "bone", pts, cells, "tet4")
    rep = quality_report(part)
    assert rep.part == "two" and rep.n_cells == 2 and not rep.passed
    g = {x.metric: x for x in rep.gates}
    assert g["min_dihedral"].n_failed == 1 and g["min_dihedral"].worst_ids == (1,)
    assert np.allclose(g["min_dihedral"].worst_centroids[0], SLIVER.mean(axis=0) + [10, 0, 0])
    assert g["volume"].passed
    assert set(rep.metrics) == set(METRICS)
    s = rep.metrics["min_dihedral"]
    assert s.min < 2.0 and s.max == pytest.approx(70.528779, abs=1e-5)
    # a looser gate passes both; an optional edge-ratio gate fails the sliver (sqrt 2)
    loose = QualityThresholds(min_dihedral=0.1, max_dihedral=179.9, min_scaled_jacobian=0.001)
    assert quality_report(part, thresholds=loose).passed
    strict = QualityThresholds(max_edge_ratio=1.2)
    assert "edge_ratio" in [x.metric for x in quality_report(part, thresholds=strict).failures]


def test_require_quality_names_part_metric_count_location():
    pts = np.vstack([REGULAR_TET, SLIVER + [10, 0, 0]])
    part = Part("femur_bone", "bone", pts, np.array([[0, 1, 2, 3], [4, 5, 6, 7]]), "tet4")
    rep = quality_report(part)
    with pytest.raises(QualityError) as ei:
        require_quality([rep])
    msg = str(ei.value)
    assert "femur_bone" in msg and "min_dihedral" in msg and "1 of 2" in msg
    assert "(10.50, 0.50, 0.00) mm" in msg
    require_quality(quality_report(Part("ok", "bone", REGULAR_TET, np.array([[0, 1, 2, 3]]))))


def test_writers(tmp_path):
    pts = np.vstack([REGULAR_TET, SLIVER + [10, 0, 0]])
    part = Part("p", "bone", pts, np.array([[0, 1, 2, 3], [4, 5, 6, 7]]), "tet4")
    reps = [quality_report(part)]
    doc = json.loads(write_report_json(tmp_path / "q.json", reps).read_text())
    assert doc["passed"] is False and doc["parts"][0]["part"] == "p"
    assert doc["parts"][0]["metrics"]["min_dihedral"]["min"] < 2
    text = write_report_table(tmp_path / "q.txt", reps).read_text()
    assert text == format_report_table(reps)
    assert "FAILED" in text and "min_dihedral" in text and "scaled_jacobian" in text
    pngs = quality_histograms(tmp_path / "h", reps[0])
    assert [p.name for p in pngs][:2] == ["p_min_dihedral.png", "p_max_dihedral.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert not list(tmp_path.rglob("*.tmp*"))


def test_bad_input_shapes():
    with pytest.raises(ValueError, match="unknown cell type"):
        cell_metrics(REGULAR_TET, np.array([[0, 1, 2, 3]]), "tet10")
    with pytest.raises(ValueError, match=r"\(k, 6\)"):
        cell_metrics(REGULAR_TET, np.array([[0, 1, 2, 3]]), "penta6")
    assert cell_metrics(REGULAR_TET, np.zeros((0, 4), int), "tet4")["volume"].shape == (0,)
    empty = quality_report(REGULAR_TET, np.zeros((0, 4), int), "tet4")
    assert not empty.passed and "no elements" in empty.message()
