"""Surface repair: self-intersections and slivers fixed outside a protected footprint."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import icosphere

from cargen_fe.errors import MeshingError
from cargen_fe.geometry.intersect import intersecting_pairs
from cargen_fe.meshing.repair import repair_surface, triangle_min_angles
from cargen_fe.surface import Surface


def fold(s: Surface, near: np.ndarray, factor: float = 1.6) -> tuple[Surface, int]:
    """Drag the vertex nearest ``near`` past one of its neighbours (its fan folds over)."""
    p = s.points.copy()
    v = int(np.argmin(np.linalg.norm(p - near, axis=1)))
    nbr = np.unique(s.faces[np.any(s.faces == v, axis=1)])
    w = int([x for x in nbr if x != v][0])
    p[v] = p[v] + factor * (p[w] - p[v])
    return Surface(p, s.faces, "folded"), v


def needle(s: Surface, near: np.ndarray, t: float = 0.01) -> Surface:
    """Split the edge nearest ``near`` at 1 % of its length: two needle triangles."""
    f = s.faces
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    mid = s.points[e].mean(axis=1)
    a, b = e[int(np.argmin(np.linalg.norm(mid - near, axis=1)))]
    x = len(s.points)
    p = np.vstack([s.points, s.points[a] + t * (s.points[b] - s.points[a])])
    new = []
    for tri in f.tolist():
        if a in tri and b in tri:
            i = tri.index(a)
            # rotate to (a, ., .) keeping orientation, then split the edge a-b
            r = tri[i:] + tri[:i]
            if r[1] == b:
                new += [[a, x, r[2]], [x, b, r[2]]]
            else:
                new += [[a, r[1], x], [x, r[1], b]]
        else:
            new.append(tri)
    return Surface(p, np.array(new), "needles")


def top_cap(s: Surface, z: float = 10.0) -> np.ndarray:
    return np.flatnonzero(s.face_centroids[:, 2] > z)


def test_fold_is_fixed_and_footprint_kept_bit_for_bit():
    s0 = icosphere(20.0, 4)
    s, v = fold(s0, np.array([0, 0, -20.0]))
    assert len(intersecting_pairs(s.points, s.faces, exclude_shared=False)) > 0
    fp = top_cap(s)
    res = repair_surface(s, fp, verify=True)
    r = res.report
    out = res.surface
    assert out.is_closed and out.is_consistently_oriented
    assert len(intersecting_pairs(out.points, out.faces, exclude_shared=False)) == 0
    assert r.intersections_before > 0 and r.intersections_after == 0
    assert r.n_vertices_moved > 0 and 0 < r.max_displacement < 10
    # footprint faces: same vertices, same coordinates, same order, bit for bit
    assert np.array_equal(out.points[out.faces[res.protected]], s.points[s.faces[fp]])
    assert r.locked_vertices == len(np.unique(s.faces[fp]))
    # vertices far from the fold did not move
    far = np.linalg.norm(s.points - s.points[v], axis=1) > 8
    assert np.array_equal(out.points[res.vertex_map[far]], s.points[far])


def test_needles_are_collapsed():
    s = needle(icosphere(20.0, 4), np.array([0, 0, -20.0]))
    assert triangle_min_angles(s.points, s.faces).min() < 2
    res = repair_surface(s, top_cap(s))
    assert res.report.slivers_before == 2 and res.report.slivers_after == 0
    assert res.report.n_collapses >= 1
    assert triangle_min_angles(res.surface.points, res.surface.faces).min() >= 10
    assert res.surface.n_faces == s.n_faces - 2 * res.report.n_collapses
    assert np.all(res.face_map[top_cap(s)] >= 0)


def test_slivers_inside_the_footprint_are_left_alone():
    s = needle(icosphere(20.0, 4), np.array([0, 0, 20.0]))
    fp = top_cap(s)
    res = repair_surface(s, fp)
    assert np.array_equal(res.surface.points[res.surface.faces[res.protected]],
                          s.points[s.faces[fp]])
    assert res.report.slivers_before == 0  # counted over free faces only
    assert triangle_min_angles(res.surface.points, res.surface.faces).min() < 2


def test_intersections_inside_the_footprint_raise():
    s, _ = fold(icosphere(20.0, 4), np.array([0, 0, 20.0]))
    with pytest.raises(MeshingError, match="protected footprint"):
        repair_surface(s, top_cap(s, 5.0), name="femur")


def test_clean_surface_is_untouched():
    s = icosphere(20.0, 3)
    res = repair_surface(s, top_cap(s))
    assert res.report.n_vertices_moved == 0 and res.report.n_collapses == 0
    assert np.array_equal(res.surface.points, s.points)
    assert np.array_equal(res.surface.faces, s.faces)


def test_tetgen_refuses_the_fold_and_accepts_the_repair():
    pytest.importorskip("tetgen")
    from cargen_fe.meshing.tetgen_backend import tetrahedralize

    s, _ = fold(icosphere(20.0, 3), np.array([0, 0, -20.0]), 2.5)
    with pytest.raises(MeshingError, match="self-intersect"):
        tetrahedralize(s, name="folded", timeout=60)
    out = repair_surface(s).surface
    nodes, tets = tetrahedralize(out, name="repaired", timeout=60)
    assert np.array_equal(nodes[:out.n_points], out.points)
    assert len(tets) > 100


@pytest.mark.slow
@pytest.mark.needs_shared
@pytest.mark.parametrize("bone", ["lfemur", "lpelvis"])
def test_shared_bones_repair(hip_dir, bone):
    import meshio

    m = meshio.read(hip_dir / f"{bone}.stl")
    s = Surface(m.points.astype(np.float64), m.cells_dict["triangle"], bone)
    fp = np.flatnonzero(s.face_centroids[:, 2] > s.bounds[1, 2] - 15)  # a made-up footprint
    res = repair_surface(s, fp, verify=True)
    r = res.report
    assert r.intersections_before > 0 and r.intersections_after == 0
    assert r.slivers_after == 0 and r.creases_after == 0
    assert r.max_displacement < 1.0
    assert np.array_equal(res.surface.points[res.surface.faces[res.protected]],
                          s.points[s.faces[fp]])
