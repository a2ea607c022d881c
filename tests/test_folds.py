"""Folds of the closed cartilage surface over a clean bone that overhangs (the ledge of
:func:`defect_bones.ledge`): found, resolved and reported, the result checked with libigl;
a no-op where nothing folds."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from defect_bones import ledge
from helpers import igl_check_clean, igl_manifold, phantom, phantom_cartilage

from cargen_fe.cartilage import folds
from cargen_fe.cartilage import generate as gen
from cargen_fe.cartilage.checks import check_closed_surface
from cargen_fe.cartilage.generate import generate_cartilage
from cargen_fe.errors import CartilageError
from cargen_fe.geometry.normals import smooth_vertex_normals
from cargen_fe.surface import Surface


def _ledge_hip(edge: float = 2.0):
    ph = phantom(edge)
    return ledge(ph.femur), ph.pelvis


def _no_resolution(c, **_):
    return c, folds.FoldReport(c.name, 0, 0, 0, 0, 0.0, float(c.thickness.min()), []), \
        np.zeros(0, dtype=np.int64)


def _check(jc) -> None:
    for c in (jc.head, jc.socket):
        s = c.closed_surface
        assert s.is_closed and s.is_edge_manifold and s.is_vertex_manifold, c.name
        assert igl_manifold(s), c.name
        igl_check_clean(s)  # closed, edge-manifold, 0 self-intersections (CGAL)
        assert s.volume > 0, c.name
        check_closed_surface(c)


@pytest.mark.parametrize("edge", [2.0, 3.0])
def test_the_ledge_is_clean_but_overhangs_and_the_cartilage_folds_over_it(edge, monkeypatch):
    femur, pelvis = _ledge_hip(edge)
    igl_check_clean(femur)
    assert igl_manifold(femur)
    # faces turned more than 90 degrees away from the smoothed normals under the cartilage
    sn = smooth_vertex_normals(femur)[femur.faces].mean(axis=1)
    assert np.einsum("ij,ij->i", femur.face_normals, sn).min() < -0.05
    # without the fold resolution the closed femoral surface intersects itself
    monkeypatch.setattr(gen, "resolve_folds", _no_resolution)
    with pytest.raises(CartilageError, match="femoral cartilage: the closed surface "
                                             "intersects itself"):
        generate_cartilage(femur, pelvis)


@pytest.mark.parametrize("edge", [2.0, 3.0])
def test_the_fold_is_resolved_by_turning_the_extrusion(edge, caplog):
    femur, pelvis = _ledge_hip(edge)
    with caplog.at_level(logging.INFO, logger="cargen_fe.cartilage.folds"):
        jc = generate_cartilage(femur, pelvis)
    _check(jc)
    rep = jc.head.info["folds"]
    assert rep["pairs_before"] >= 8 and rep["vertices_turned"] > 0
    assert rep["pairs_left"] == 0 and rep["faces_dropped"] == 0
    assert "folds" not in jc.socket.info
    assert jc.measures_dict()["folds"] == {"femoral": rep}
    assert any("femoral" in r.getMessage() and "directions turned" in r.getMessage()
               for r in caplog.records)
    # only the vertices around the ledge were turned; the footprint is the one built
    ref = phantom_cartilage(edge).head
    assert len(jc.head.footprint) == pytest.approx(len(ref.footprint), rel=0.02)
    moved = np.linalg.norm(jc.head.normals - folds_free_normals(jc.head), axis=1) > 1e-9
    assert 0 < moved.sum() <= 3 * rep["vertices_turned"]


def folds_free_normals(c) -> np.ndarray:
    """The smoothed normals the layer was extruded along before any turn."""
    return smooth_vertex_normals(c.bone)[c.vertices]


def test_where_turning_is_not_enough_the_faces_are_dropped(monkeypatch, caplog):
    """No round of turning or lowering (``ROUNDS = 0``): the footprint faces at the pairs
    are dropped and the layer is built again without them."""
    femur, pelvis = _ledge_hip(2.0)
    ref = generate_cartilage(femur, pelvis).head
    monkeypatch.setattr(folds, "ROUNDS", 0)
    with caplog.at_level(logging.INFO, logger="cargen_fe.cartilage.folds"):
        jc = generate_cartilage(femur, pelvis)
    _check(jc)
    rep = jc.head.info["folds"]
    assert rep["faces_dropped"] > 0 and rep["vertices_turned"] == 0
    assert len(jc.head.footprint) <= len(ref.footprint) - rep["faces_dropped"]
    assert any("footprint faces there dropped" in r.getMessage() for r in caplog.records)


def test_a_layer_without_folds_is_returned_as_it_is():
    jc = phantom_cartilage(2.0)
    for c in (jc.head, jc.socket):
        out, rep, drop = folds.resolve_folds(c)
        assert out is c and rep.pairs_before == 0 and not rep.changed and len(drop) == 0
        assert "folds" not in c.info
    assert "folds" not in jc.measures_dict()


def test_best_directions_of_a_fan():
    """A vertex on a ridge of two planes whose normals are ``angle`` degrees from z on
    either side: the best direction is z, seen at cos ``angle``, from the fan's
    area-weighted normal turned as far as it needs."""
    from cargen_fe.cartilage.model import Cartilage

    def ridge(angle: float):
        a = np.radians(angle)
        pts = np.array([[0, 0, 0], [0, 1, 0], [0, -1, 0],
                        [np.cos(a), 0, -np.sin(a)], [-np.cos(a), 0, -np.sin(a)]], float)
        faces = np.array([[0, 3, 1], [0, 2, 3], [0, 1, 4], [0, 4, 2]])
        s = Surface(pts, faces, "ridge")
        v = np.arange(5)
        return Cartilage("femoral", s, np.arange(4), v, np.tile([0.0, 0, 1], (5, 1)),
                         np.ones(5), np.ones(5, dtype=bool))

    for angle in (30.0, 60.0, 85.0):
        d, cos = folds.best_directions(ridge(angle), np.array([0]))
        assert np.allclose(d[0], [0, 0, 1], atol=1e-6)
        assert cos[0] == pytest.approx(np.cos(np.radians(angle)))
