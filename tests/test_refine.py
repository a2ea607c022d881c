"""Longest-edge bisection of part of a closed surface: conforming, nothing moves, the faces
that may not be split untouched, angles bounded (the bone mesher's thin-wall refinement is
tested in test_bone_mesh.py)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import icosphere, igl_check_clean
from scipy.spatial import cKDTree

from cargen_fe.errors import GeometryError
from cargen_fe.geometry.distance import SurfaceDistance
from cargen_fe.geometry.refine import split_long_edges
from cargen_fe.geometry.triangles import triangle_min_angles


@pytest.mark.parametrize("target", [1.0, 0.4])
def test_split_long_edges_refines_only_where_allowed(target):
    s = icosphere(10.0, 3)
    allowed = s.face_centroids[:, 2] > 0.0
    r = split_long_edges(s, np.full(s.n_points, target), allowed)
    out = r.surface
    assert out.is_closed and out.is_consistently_oriented and out.is_vertex_manifold
    igl_check_clean(out)
    # nothing moved; the new vertices lie on the input's faces
    assert np.array_equal(out.points[:s.n_points], s.points)
    assert SurfaceDistance(s)(out.points)[0].max() < 1e-9
    # the faces that may not be split are the input's, with their ids
    assert np.array_equal(out.faces[:s.n_faces][~allowed], s.faces[~allowed])
    assert np.all(r.parent[:s.n_faces] == np.arange(s.n_faces))
    assert np.allclose(np.bincount(r.parent, weights=out.face_areas), s.face_areas)
    # every edge away from the kept faces is at most 4/3 of its target (next to them, a
    # face whose longest edge a kept face shares is left as it is)
    inner = allowed[r.parent]
    kept = out.points[np.unique(out.faces[~inner])]
    far = inner & (cKDTree(kept).query(out.face_centroids)[0] > 4.0)
    x = out.points[out.faces[far]]
    lengths = np.linalg.norm(x[:, [1, 2, 0]] - x, axis=2)
    assert far.sum() > 100 and lengths.max() <= 4.0 / 3.0 * target + 1e-9
    # bisection halves angles at worst (the icosphere's are above 54 degrees)
    assert triangle_min_angles(out.points, out.faces).min() >= 0.5 * triangle_min_angles(
        s.points, s.faces).min() - 1e-9


def test_split_long_edges_checks_its_input():
    s = icosphere(1.0, 1)
    with pytest.raises(GeometryError, match="size has"):
        split_long_edges(s, np.ones(3))
    r = split_long_edges(s, np.full(s.n_points, np.inf))
    assert r.splits == 0 and np.array_equal(r.surface.faces, s.faces)


def test_local_edge_length_is_each_vertexs_mean_edge():
    """The mean length of the edges at each vertex, against a loop over the vertices, on a
    sphere stretched so that its edges differ."""
    from cargen_fe.geometry.sizing import local_edge_length
    from cargen_fe.surface import Surface

    s = icosphere(10.0, 2)
    s = Surface(s.points * [1.0, 2.0, 0.5], s.faces)
    e, ln = s.edges, s.edge_lengths
    want = np.array([ln[(e == v).any(axis=1)].mean() for v in range(s.n_points)])
    assert local_edge_length(s) == pytest.approx(want, rel=1e-12)
