"""Triangle-triangle intersection: a KD-tree broad phase and a vectorised narrow phase.

The narrow phase uses only float64 orientation determinants (no epsilon):

* two triangles that are not coplanar intersect iff an edge of one meets the other
  triangle (the endpoints of the intersection segment lie on edges), so each pair costs six
  segment-triangle tests of five determinants each;
* a segment lying in the plane of the other triangle (both end determinants exactly zero),
  and coplanar pairs, fall back to a 2D test after dropping the dominant axis of the normal.

Touching counts as intersecting (the tests are non-strict), except for the trivial contact of
faces that share vertices in self mode: pairs sharing a vertex are skipped by default
(``exclude_shared=True``); with ``exclude_shared=False`` they are tested for contact *beyond*
the shared vertex or edge (a fold or a flipped fan triangle). A zero-area triangle is never the
target of the 2D test, but its edges are still tested against the other triangle.

Its cost on real bones is measured in the docs (explanation/bone-repair).

Examples
--------
>>> import numpy as np
>>> p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -1], [0.2, 0.2, 1], [1, 1, 1.]])
>>> intersecting_pairs(p[:3], np.array([[0, 1, 2]]), p[3:], np.array([[0, 1, 2]])).tolist()
[[0, 0]]
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..surface import Surface, check_faces, check_points

__all__ = [
    "intersecting_pairs",
    "self_intersections",
    "triangles_intersect",
    "candidate_pairs",
]

_CHUNK = 200_000


# ----------------------------------------------------------------------------- predicates
def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.stack([u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1],
                     u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
                     u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]], axis=1)


def _orient3d(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(k,) sign-carrying determinant (b-a)·((c-a)×(d-a)); > 0 when d is above abc (ccw)."""
    u = b - a
    v = c - a
    w = d - a
    return (u[:, 0] * (v[:, 1] * w[:, 2] - v[:, 2] * w[:, 1])
            + u[:, 1] * (v[:, 2] * w[:, 0] - v[:, 0] * w[:, 2])
            + u[:, 2] * (v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0]))


def _orient2d(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _drop_axis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the two kept coordinates per row (drop the dominant normal axis)."""
    ax = np.argmax(np.abs(normal), axis=1)
    keep0 = np.where(ax == 0, 1, 0)
    keep1 = np.where(ax == 2, 1, 2)
    return keep0, keep1


def _proj(x: np.ndarray, k0: np.ndarray, k1: np.ndarray) -> np.ndarray:
    r = np.arange(len(x))
    return np.stack([x[r, k0], x[r, k1]], axis=1)


def _seg_seg_2d(p, q, a, b) -> np.ndarray:
    """Closed 2D segments pq and ab intersect (collinear overlap included)."""
    o1 = np.sign(_orient2d(p, q, a))
    o2 = np.sign(_orient2d(p, q, b))
    o3 = np.sign(_orient2d(a, b, p))
    o4 = np.sign(_orient2d(a, b, q))
    general = (o1 * o2 <= 0) & (o3 * o4 <= 0)
    collinear = (o1 == 0) & (o2 == 0)
    lo1 = np.minimum(p, q)
    hi1 = np.maximum(p, q)
    lo2 = np.minimum(a, b)
    hi2 = np.maximum(a, b)
    overlap = np.all((lo1 <= hi2) & (lo2 <= hi1), axis=1)
    return np.where(collinear, overlap, general)


def _point_in_tri_2d(p, a, b, c) -> np.ndarray:
    d1 = np.sign(_orient2d(a, b, p))
    d2 = np.sign(_orient2d(b, c, p))
    d3 = np.sign(_orient2d(c, a, p))
    area = _orient2d(a, b, c)
    pos = (d1 >= 0) & (d2 >= 0) & (d3 >= 0)
    neg = (d1 <= 0) & (d2 <= 0) & (d3 <= 0)
    return (pos | neg) & (area != 0)


def _seg_tri_2d(p, q, a, b, c) -> np.ndarray:
    """Segment pq meets triangle abc, all in the plane of abc (projected to 2D)."""
    n = _cross(b - a, c - a)
    k0, k1 = _drop_axis(n)
    P, Q, A, B, C = (_proj(x, k0, k1) for x in (p, q, a, b, c))
    hit = _point_in_tri_2d(P, A, B, C) | _point_in_tri_2d(Q, A, B, C)
    hit |= _seg_seg_2d(P, Q, A, B) | _seg_seg_2d(P, Q, B, C) | _seg_seg_2d(P, Q, C, A)
    degenerate = ~np.any(n != 0, axis=1)
    return hit & ~degenerate


def _seg_tri(p, q, a, b, c) -> np.ndarray:
    """(k,) bool: closed segment pq meets closed triangle abc (3D, non-strict)."""
    sp = np.sign(_orient3d(a, b, c, p))
    sq = np.sign(_orient3d(a, b, c, q))
    in_plane = (sp == 0) & (sq == 0)
    crosses = (sp * sq <= 0) & ~in_plane
    out = np.zeros(len(p), dtype=bool)
    idx = np.flatnonzero(crosses)
    if idx.size:
        pp, qq, aa, bb, cc = p[idx], q[idx], a[idx], b[idx], c[idx]
        s1 = np.sign(_orient3d(pp, qq, aa, bb))
        s2 = np.sign(_orient3d(pp, qq, bb, cc))
        s3 = np.sign(_orient3d(pp, qq, cc, aa))
        ok = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
        out[idx] = ok
    idx = np.flatnonzero(in_plane)
    if idx.size:
        out[idx] = _seg_tri_2d(p[idx], q[idx], a[idx], b[idx], c[idx])
    return out


def triangles_intersect(tri_a: np.ndarray, tri_b: np.ndarray) -> np.ndarray:
    """Test triangle pairs for intersection (touching included).

    Parameters
    ----------
    tri_a, tri_b : (k, 3, 3) float
        Corner coordinates of the two triangles of each pair.

    Returns
    -------
    (k,) bool
    """
    A = np.asarray(tri_a, dtype=np.float64)
    B = np.asarray(tri_b, dtype=np.float64)
    hit = np.zeros(len(A), dtype=bool)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        todo = np.flatnonzero(~hit)
        if not todo.size:
            break
        hit[todo] = _seg_tri(A[todo, i], A[todo, j], B[todo, 0], B[todo, 1], B[todo, 2])
    for i, j in ((0, 1), (1, 2), (2, 0)):
        todo = np.flatnonzero(~hit)
        if not todo.size:
            break
        hit[todo] = _seg_tri(B[todo, i], B[todo, j], A[todo, 0], A[todo, 1], A[todo, 2])
    return hit


# ----------------------------------------------------------------------------- shared vertices
def _rotate_to_first(faces: np.ndarray, vertex: np.ndarray) -> np.ndarray:
    """Cyclically rotate each face so that ``vertex`` comes first (orientation kept)."""
    k = np.argmax(faces == vertex[:, None], axis=1)
    r = np.arange(len(faces))[:, None]
    return faces[r, (k[:, None] + np.arange(3)) % 3]


def _shared_vertex_hit(points: np.ndarray, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """Pairs sharing exactly one vertex: contact beyond that vertex."""
    in_b = (fa[:, :, None] == fb[:, None, :]).any(2)
    shared = fa[np.arange(len(fa)), np.argmax(in_b, axis=1)]
    ra = _rotate_to_first(fa, shared)
    rb = _rotate_to_first(fb, shared)
    v = points[ra[:, 0]]
    a, b = points[ra[:, 1]], points[ra[:, 2]]
    c, d = points[rb[:, 1]], points[rb[:, 2]]
    hit = _seg_tri(a, b, v, c, d) | _seg_tri(c, d, v, a, b)
    # coplanar fans: sectors overlapping around the shared vertex
    cop = (_orient3d(v, c, d, a) == 0) & (_orient3d(v, c, d, b) == 0)
    idx = np.flatnonzero(cop & ~hit)
    if idx.size:
        n = _cross(c[idx] - v[idx], d[idx] - v[idx])
        k0, k1 = _drop_axis(n)
        V, A, B, C, D = (_proj(x[idx], k0, k1) for x in (v, a, b, c, d))

        def inside(x, lo, hi):
            s = np.sign(_orient2d(V, lo, hi))
            return (np.sign(_orient2d(V, lo, x)) * s > 0) & (np.sign(_orient2d(V, x, hi)) * s > 0)

        ov = inside(A, C, D) | inside(B, C, D) | inside(C, A, B) | inside(D, A, B)
        hit[idx] = ov
    return hit


def _shared_edge_hit(points: np.ndarray, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """Pairs sharing an edge: folded onto each other (coplanar, same side of the edge)."""
    in_b = (fa[:, :, None] == fb[:, None, :]).any(2)  # (k,3) which vertices of a are in b
    ia = np.argmin(in_b, axis=1)  # the vertex of a not in b
    in_a = (fb[:, :, None] == fa[:, None, :]).any(2)
    ib = np.argmin(in_a, axis=1)
    r = np.arange(len(fa))
    xa = points[fa[r, ia]]
    xb = points[fb[r, ib]]
    u = points[fa[r, (ia + 1) % 3]]
    v = points[fa[r, (ia + 2) % 3]]
    cop = _orient3d(u, v, xa, xb) == 0
    e = v - u
    na = _cross(e, xa - u)
    nb = _cross(e, xb - u)
    same = np.einsum("ij,ij->i", na, nb) > 0
    return cop & same


# ----------------------------------------------------------------------------- broad phase
def _boxes(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tri = points[faces]
    return tri.min(axis=1), tri.max(axis=1)


def _split_cut(r: np.ndarray) -> float:
    """Radius separating the bulk of the faces (KD-tree pairs) from the few large ones."""
    if not len(r):
        return 0.0
    return float(np.percentile(r, 99))


def _ball_pairs(tree: cKDTree, centers: np.ndarray, radii: np.ndarray,
                ids: np.ndarray) -> np.ndarray:
    """Pairs (ids[i], j) for tree points j within radii[i] of centers[i]."""
    if not len(ids):
        return np.zeros((0, 2), dtype=np.int64)
    hits = tree.query_ball_point(centers, radii)
    lens = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
    if lens.sum() == 0:
        return np.zeros((0, 2), dtype=np.int64)
    js = np.concatenate([np.asarray(h, dtype=np.int64) for h in hits if len(h)])
    return np.stack([np.repeat(ids, lens), js], axis=1)


def _aabb_filter(pairs: np.ndarray, lo_a, hi_a, lo_b, hi_b) -> np.ndarray:
    """Keep the pairs whose boxes overlap (exact comparisons, one axis at a time)."""
    i, j = pairs[:, 0], pairs[:, 1]
    for ax in range(3):
        la, ha = np.ascontiguousarray(lo_a[:, ax]), np.ascontiguousarray(hi_a[:, ax])
        lb, hb = np.ascontiguousarray(lo_b[:, ax]), np.ascontiguousarray(hi_b[:, ax])
        m = (la[i] <= hb[j]) & (lb[j] <= ha[i])
        i, j = i[m], j[m]
    return np.stack([i, j], axis=1)


def candidate_pairs(points_a: np.ndarray, faces_a: np.ndarray,
                    points_b: np.ndarray | None = None,
                    faces_b: np.ndarray | None = None, *,
                    only: np.ndarray | None = None) -> np.ndarray:
    """Face pairs whose axis-aligned bounding boxes overlap.

    Self mode (``points_b is None``) returns each unordered pair once with ``i < j``;
    ``only`` (self mode) restricts the result to pairs involving those faces.

    Returns
    -------
    (k, 2) int
        Rows ``(face of a, face of b)``, sorted.
    """
    lo_a, hi_a = _boxes(points_a, faces_a)
    c_a = 0.5 * (lo_a + hi_a)
    r_a = 0.5 * np.linalg.norm(hi_a - lo_a, axis=1)
    self_mode = points_b is None
    if self_mode:
        lo_b, hi_b, c_b, r_b = lo_a, hi_a, c_a, r_a
    else:
        assert points_b is not None and faces_b is not None
        lo_b, hi_b = _boxes(points_b, faces_b)
        c_b = 0.5 * (lo_b + hi_b)
        r_b = 0.5 * np.linalg.norm(hi_b - lo_b, axis=1)
    empty = np.zeros((0, 2), dtype=np.int64)
    if not len(c_a) or not len(c_b):
        return empty
    parts = []
    if self_mode and only is not None:
        ids = np.unique(np.asarray(only, dtype=np.int64))
        if not len(ids):
            return empty
        bp = _ball_pairs(cKDTree(c_a), c_a[ids], r_a[ids] + r_a.max(), ids)
        parts.append(bp[bp[:, 0] != bp[:, 1]])
    elif self_mode:
        cut = _split_cut(r_a)
        small = np.flatnonzero(r_a <= cut)
        big = np.flatnonzero(r_a > cut)
        tree_s = cKDTree(c_a[small])
        pp = tree_s.query_pairs(2.0 * cut, output_type="ndarray").astype(np.int64)
        parts.append(small[pp])
        bp = _ball_pairs(cKDTree(c_a), c_a[big], r_a[big] + r_a.max(), big)
        parts.append(bp[bp[:, 0] != bp[:, 1]])
    else:
        cut_a, cut_b = _split_cut(r_a), _split_cut(r_b)
        small_a = np.flatnonzero(r_a <= cut_a)
        big_a = np.flatnonzero(r_a > cut_a)
        small_b = np.flatnonzero(r_b <= cut_b)
        big_b = np.flatnonzero(r_b > cut_b)
        tree_sa = cKDTree(c_a[small_a])
        tree_sb = cKDTree(c_b[small_b])
        sd = tree_sa.sparse_distance_matrix(tree_sb, cut_a + cut_b, output_type="ndarray")
        parts.append(np.stack([small_a[sd["i"]], small_b[sd["j"]]], axis=1).astype(np.int64))
        parts.append(_ball_pairs(cKDTree(c_b), c_a[big_a], r_a[big_a] + r_b.max(), big_a))
        rev = _ball_pairs(tree_sa, c_b[big_b], r_b[big_b] + cut_a, big_b)
        if len(rev):
            parts.append(np.stack([small_a[rev[:, 1]], rev[:, 0]], axis=1))
    pairs = np.concatenate(parts) if parts else empty
    if not len(pairs):
        return empty
    pairs = _aabb_filter(pairs, lo_a, hi_a, lo_b, hi_b)
    if self_mode:
        pairs = np.sort(pairs, axis=1)
    key = pairs[:, 0] * np.int64(len(c_b)) + pairs[:, 1]
    # duplicates only where both faces are "big" (or both in ``only``): drop them
    _, first = np.unique(key, return_index=True)
    return pairs[first]


# ----------------------------------------------------------------------------- public API
def intersecting_pairs(points_a: np.ndarray, faces_a: np.ndarray,
                       points_b: np.ndarray | None = None, faces_b: np.ndarray | None = None,
                       *, exclude_shared: bool = True,
                       only: np.ndarray | None = None) -> np.ndarray:
    """Pairs of intersecting (or touching) triangles.

    Parameters
    ----------
    points_a : (n, 3) float
    faces_a : (m, 3) int
    points_b : (n2, 3) float, optional
        Second mesh; when omitted, self-intersections of mesh a are returned.
    faces_b : (m2, 3) int, optional
    exclude_shared : bool
        Self mode only: skip pairs that share a vertex (their contact is trivial). When False,
        such pairs are reported only if they overlap beyond the shared vertex or edge.
    only : (s,) int, optional
        Self mode only: test just the pairs involving these faces of a (a local re-check
        after an edit).

    Returns
    -------
    (k, 2) int
        Rows ``(face of a, face of b)``, sorted; in self mode each pair once with ``i < j``.
    """
    pa = check_points(points_a, "points_a")
    fa = check_faces(faces_a, len(pa), "faces_a")
    self_mode = points_b is None
    if self_mode:
        if faces_b is not None:
            raise ValueError("faces_b given without points_b")
        pb, fb = pa, fa
    else:
        if faces_b is None:
            raise ValueError("points_b given without faces_b")
        assert points_b is not None
        pb = check_points(points_b, "points_b")
        fb = check_faces(faces_b, len(pb), "faces_b")
    if only is not None and not self_mode:
        raise ValueError("only= is for self mode (points_b omitted)")
    pairs = candidate_pairs(pa, fa, None if self_mode else pb, None if self_mode else fb,
                            only=only)
    if not len(pairs):
        return np.zeros((0, 2), dtype=np.int64)
    keep = np.zeros(len(pairs), dtype=bool)
    for s in range(0, len(pairs), _CHUNK):
        pr = pairs[s:s + _CHUNK]
        ta = fa[pr[:, 0]]
        tb = fb[pr[:, 1]]
        if self_mode:
            n_shared = (ta[:, :, None] == tb[:, None, :]).any(2).sum(1)
        else:
            n_shared = np.zeros(len(pr), dtype=np.int64)
        res = np.zeros(len(pr), dtype=bool)
        free = np.flatnonzero(n_shared == 0)
        if free.size:
            res[free] = triangles_intersect(pa[ta[free]], pb[tb[free]])
        if self_mode and not exclude_shared:
            one = np.flatnonzero(n_shared == 1)
            if one.size:
                res[one] = _shared_vertex_hit(pa, ta[one], tb[one])
            two = np.flatnonzero(n_shared == 2)
            if two.size:
                res[two] = _shared_edge_hit(pa, ta[two], tb[two])
            res[n_shared == 3] = True  # duplicated faces
        keep[s:s + _CHUNK] = res
    return pairs[keep]


def self_intersections(surface: Surface, *, exclude_shared: bool = True) -> np.ndarray:
    """(k, 2) int: pairs of faces of ``surface`` that intersect each other.

    See :func:`intersecting_pairs` for ``exclude_shared``.

    Examples
    --------
    >>> import numpy as np
    >>> from cargen_fe.surface import Surface
    >>> s = Surface(np.eye(3), np.array([[0, 1, 2]]))
    >>> self_intersections(s).shape
    (0, 2)
    """
    return intersecting_pairs(surface.points, surface.faces, exclude_shared=exclude_shared)
