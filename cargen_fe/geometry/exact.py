"""Exact (rational) confirmation of the triangle contacts the float test flags.

:mod:`cargen_fe.geometry.intersect` decides with float64 orientation determinants, which are
not exact: on exactly coplanar triangles (a planar wall strip, mirror-symmetric vertex
pairs) a determinant that is 0 in exact arithmetic can round to a tiny non-zero value, and a
pair that does not touch is then reported. :func:`confirm_pairs` re-decides the flagged pairs
with the same case analysis in exact rational arithmetic (``fractions.Fraction`` of the
float64 coordinates), so a check can say "0 intersections" and mean it. It is slow per pair
(about 0.2 ms) and meant for the few pairs a float test flags, not for a broad phase.

Examples
--------
>>> import numpy as np
>>> pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -1], [0.2, 0.2, 1], [1, 1, 1.]])
>>> confirm_pairs(pts, np.array([[0, 1, 2], [3, 4, 5]]), np.array([[0, 1]])).tolist()
[True]
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import numpy as np

__all__ = ["confirm_pairs"]

_P = tuple[Fraction, Fraction, Fraction]


def _f(p: np.ndarray) -> _P:
    return (Fraction(float(p[0])), Fraction(float(p[1])), Fraction(float(p[2])))


def _sign(x: Fraction) -> int:
    return (x > 0) - (x < 0)


def _cross(u: Sequence[Fraction], v: Sequence[Fraction]) -> list[Fraction]:
    return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]


def _sub(a: Sequence[Fraction], b: Sequence[Fraction]) -> list[Fraction]:
    return [a[i] - b[i] for i in range(len(a))]


def _o3(a: _P, b: _P, c: _P, d: _P) -> int:
    """Sign of (b-a)·((c-a)×(d-a))."""
    n = _cross(_sub(c, a), _sub(d, a))
    u = _sub(b, a)
    return _sign(u[0] * n[0] + u[1] * n[1] + u[2] * n[2])


def _o2(a: Sequence[Fraction], b: Sequence[Fraction], c: Sequence[Fraction]) -> int:
    return _sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _plane_axes(a: _P, b: _P, c: _P) -> tuple[int, int] | None:
    """The two coordinates kept when projecting onto triangle abc's plane (None: degenerate)."""
    n = _cross(_sub(b, a), _sub(c, a))
    if not any(n):
        return None
    ax = max(range(3), key=lambda i: abs(n[i]))
    k0, k1 = (i for i in range(3) if i != ax)
    return k0, k1


def _seg_seg_2d(p, q, a, b) -> bool:
    o1, o2, o3, o4 = _o2(p, q, a), _o2(p, q, b), _o2(a, b, p), _o2(a, b, q)
    if o1 == 0 and o2 == 0:
        return all(min(p[k], q[k]) <= max(a[k], b[k]) and min(a[k], b[k]) <= max(p[k], q[k])
                   for k in range(2))
    return o1 * o2 <= 0 and o3 * o4 <= 0


def _point_in_tri_2d(p, a, b, c) -> bool:
    if _o2(a, b, c) == 0:
        return False
    s = (_o2(a, b, p), _o2(b, c, p), _o2(c, a, p))
    return all(x >= 0 for x in s) or all(x <= 0 for x in s)


def _seg_tri(p: _P, q: _P, a: _P, b: _P, c: _P) -> bool:
    """Closed segment pq meets closed triangle abc."""
    sp, sq = _o3(a, b, c, p), _o3(a, b, c, q)
    if sp == 0 and sq == 0:
        axes = _plane_axes(a, b, c)
        if axes is None:
            return False
        P, Q, A, B, C = ([x[k] for k in axes] for x in (p, q, a, b, c))
        return (_point_in_tri_2d(P, A, B, C) or _point_in_tri_2d(Q, A, B, C)
                or _seg_seg_2d(P, Q, A, B) or _seg_seg_2d(P, Q, B, C)
                or _seg_seg_2d(P, Q, C, A))
    if sp * sq > 0:
        return False
    s = (_o3(p, q, a, b), _o3(p, q, b, c), _o3(p, q, c, a))
    return all(x >= 0 for x in s) or all(x <= 0 for x in s)


def _tri_tri(A: list[_P], B: list[_P]) -> bool:
    return any(_seg_tri(A[i], A[j], *B) or _seg_tri(B[i], B[j], *A)
               for i, j in ((0, 1), (1, 2), (2, 0)))


def _sector_overlap(v: _P, a: _P, b: _P, c: _P, d: _P) -> bool:
    """Coplanar fans (v, a, b) and (v, c, d) overlap around their shared vertex v."""
    axes = _plane_axes(v, c, d)
    if axes is None:
        return False
    V, A, B, C, D = ([x[k] for k in axes] for x in (v, a, b, c, d))

    def inside(x, lo, hi) -> bool:
        s = _o2(V, lo, hi)
        return _o2(V, lo, x) * s > 0 and _o2(V, x, hi) * s > 0

    return inside(A, C, D) or inside(B, C, D) or inside(C, A, B) or inside(D, A, B)


def _pair(points: np.ndarray, fa: list[int], fb: list[int]) -> bool:
    shared = [v for v in fa if v in fb]
    if not shared:
        return _tri_tri([_f(points[v]) for v in fa], [_f(points[v]) for v in fb])
    if len(shared) == 1:
        s = shared[0]
        ra = fa[fa.index(s):] + fa[:fa.index(s)]
        rb = fb[fb.index(s):] + fb[:fb.index(s)]
        v, a, b = (_f(points[x]) for x in ra)
        c, d = (_f(points[x]) for x in rb[1:])
        if _seg_tri(a, b, v, c, d) or _seg_tri(c, d, v, a, b):
            return True
        return _o3(v, c, d, a) == 0 and _o3(v, c, d, b) == 0 and _sector_overlap(v, a, b, c, d)
    if len(shared) == 2:
        xa = _f(points[next(x for x in fa if x not in shared)])
        xb = _f(points[next(x for x in fb if x not in shared)])
        u, w = _f(points[shared[0]]), _f(points[shared[1]])
        if _o3(u, w, xa, xb) != 0:
            return False
        e = _sub(w, u)
        na, nb = _cross(e, _sub(xa, u)), _cross(e, _sub(xb, u))
        return na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2] > 0  # folded onto each other
    return True  # the same triangle twice


def confirm_pairs(points: np.ndarray, faces: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Decide flagged triangle pairs exactly.

    Parameters
    ----------
    points : (n, 3) float
    faces : (m, 3) int
    pairs : (k, 2) int
        Face index pairs (as :func:`~cargen_fe.geometry.intersect.intersecting_pairs` returns
        in self mode with ``exclude_shared=False``).

    Returns
    -------
    (k,) bool
        True where the two triangles really touch: anywhere when they share no vertex,
        beyond the shared vertex, or folded onto each other across the shared edge.
    """
    pts = np.asarray(points, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    pr = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return np.array([_pair(pts, f[i].tolist(), f[j].tolist()) for i, j in pr], dtype=bool)
