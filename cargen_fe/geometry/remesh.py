"""Isotropic remeshing of a closed surface to a size field, in bulk numpy passes.

:func:`remesh` rebuilds a closed, edge-manifold triangle surface so that its edges follow a
target length per point (mm) -- finer than the input or coarser -- while every vertex stays
on the input surface. Each iteration (after Botsch & Kobbelt, *A remeshing approach to
multiresolution modeling*, 2004, with an adaptive size) runs

1. **split** every edge longer than 4/3 of its target at its midpoint,
2. **collapse** every edge shorter than 4/5 of its target into its projected midpoint,
3. **flip** edges towards valence 6,
4. **tangential relaxation**: each vertex moves in its tangent plane to the size-weighted
   centroid of its faces, then back onto the input surface (closest point),

and a final pass collapses the short edge of triangles with an angle below 20 degrees and
flips edges that raise the smaller angle of their two triangles. No loop runs over faces:
each pass takes, in one go, a set of operations no two of which touch the same face (or
vertex, for flips) -- the best by priority, ties broken by index -- and applies them with
array operations.

Guarantees kept by every operation: the mesh stays closed and edge-manifold with consistent
orientation (splits and flips by construction, collapses by the link condition and valence
checks); a collapse is refused when a non-degenerate face would turn by more than 90
degrees, get an angle below 15 degrees worse than before, or an edge longer than 4/3 of its
target; a projection onto an input face facing the other way (the far side of a thin wall)
is refused. The result is not checked for self-intersections here (see
:mod:`cargen_fe.bones.adapt`, which repairs them).

Examples
--------
>>> import numpy as np
>>> from cargen_fe.phantom import sphere
>>> ball = sphere(10.0, 1.0)
>>> out, size, rep = remesh(ball, np.full(ball.n_points, 3.0))
>>> out.is_closed, 2.0 < float(np.median(out.edge_lengths)) < 4.0
(True, True)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..records import Record
from ..surface import Surface
from ..topology import edge_adjacency, edge_keys, half_edges
from .triangles import corner_min_angles, corner_normals

__all__ = ["Projector", "RemeshReport", "remesh", "surface_deviation"]

_SPLIT = 4.0 / 3.0
_COLLAPSE = 4.0 / 5.0


# ----------------------------------------------------------------------------- helpers
@dataclass(frozen=True, eq=False)
class _Edges:
    """Edges of a closed edge-manifold mesh: ``a -> b`` runs in face ``f1`` (opposite
    corner ``c``), ``b -> a`` in face ``f2`` (opposite corner ``d``)."""

    a: np.ndarray
    b: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    c: np.ndarray
    d: np.ndarray


def _edges(faces: np.ndarray, n: int) -> _Edges:
    m = len(faces)
    he = half_edges(faces)
    key = edge_keys(he, n)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    if len(ks) % 2 or not np.array_equal(ks[0::2], ks[1::2]):
        _, cnt = np.unique(ks, return_counts=True)
        raise GeometryError(f"remesh: the surface is not closed and edge-manifold "
                            f"({int((cnt != 2).sum())} edges with other than two faces)")
    h0, h1 = order[0::2], order[1::2]
    f1, k1 = h0 % m, h0 // m
    f2, k2 = h1 % m, h1 // m
    return _Edges(he[h0, 0], he[h0, 1], f1, f2, faces[f1, (k1 + 2) % 3],
                  faces[f2, (k2 + 2) % 3])


def _vertex_faces(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR of vertex -> incident faces: ``(starts (n+1,), face ids)``."""
    flat = faces.reshape(-1)
    order = np.argsort(flat, kind="stable")
    return np.searchsorted(flat[order], np.arange(n + 1)), order // 3


def _gather(starts: np.ndarray, fids: np.ndarray, verts: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Faces around each of ``verts``: ``(index into verts, face id)`` pairs."""
    cnt = starts[verts + 1] - starts[verts]
    owner = np.repeat(np.arange(len(verts)), cnt)
    off = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    return owner, fids[np.repeat(starts[verts], cnt) + off]


def _cos(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", u, v) / np.maximum(
        np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-300)


def _independent(priority: np.ndarray, keys: np.ndarray, owners: np.ndarray,
                 n_keys: int) -> np.ndarray:
    """(k,) bool: candidates that come first (lowest priority) on every key they touch.

    ``keys[i]`` is touched by candidate ``owners[i]``; infinite priority never wins. Ties
    are broken by index, so no two chosen candidates share a key.
    """
    rank = np.full(len(priority), np.inf)
    finite = np.isfinite(priority)
    order = np.argsort(np.where(finite, priority, np.inf), kind="stable")
    rank[order] = np.arange(len(priority), dtype=np.float64)
    rank[~finite] = np.inf
    best = np.full(n_keys, np.inf)
    np.minimum.at(best, keys, rank[owners])
    ok = finite.copy()
    ok[owners[best[keys] < rank[owners]]] = False
    return ok


# ----------------------------------------------------------------------------- reference
class Projector:
    """The input surface: closest points on it, with the target size there.

    Parameters
    ----------
    surface : Surface
        The surface the remeshed vertices must lie on.
    size : (n,) float
        Target edge length at its vertices (mm), interpolated linearly inside its faces.
    """

    def __init__(self, surface: Surface, size: np.ndarray) -> None:
        import igl

        self.surface = surface
        self.size = np.asarray(size, dtype=np.float64)
        if self.size.shape != (surface.n_points,):
            raise GeometryError(f"remesh: {len(self.size)} sizes for {surface.n_points} "
                                "points")
        if not np.all(self.size > 0):
            raise GeometryError("remesh: target sizes must be positive")
        self._v = np.ascontiguousarray(surface.points)
        self._f = np.ascontiguousarray(surface.faces)
        self._tree = igl.AABB()
        self._tree.init(self._v, self._f)
        self._fn = surface.face_normals

    def project(self, query: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closest points, the size there, and the face they lie on.

        Returns
        -------
        closest : (q, 3) float
        size : (q,) float
        face : (q,) int
        """
        q = np.ascontiguousarray(query, dtype=np.float64).reshape(-1, 3)
        if not len(q):
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.int64)
        _, idx, c = self._tree.squared_distance(self._v, self._f, q)
        face = np.asarray(idx, dtype=np.int64)
        tri = self._v[self._f[face]]
        e0, e1, ep = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], c - tri[:, 0]
        d00 = np.einsum("ij,ij->i", e0, e0)
        d01 = np.einsum("ij,ij->i", e0, e1)
        d11 = np.einsum("ij,ij->i", e1, e1)
        d20 = np.einsum("ij,ij->i", ep, e0)
        d21 = np.einsum("ij,ij->i", ep, e1)
        den = d00 * d11 - d01 * d01
        den = np.where(np.abs(den) > 1e-300, den, 1.0)
        w1 = np.clip((d11 * d20 - d01 * d21) / den, 0.0, 1.0)
        w2 = np.clip((d00 * d21 - d01 * d20) / den, 0.0, 1.0)
        w0 = np.clip(1.0 - w1 - w2, 0.0, 1.0)
        hs = self.size[self._f[face]]
        size = (w0 * hs[:, 0] + w1 * hs[:, 1] + w2 * hs[:, 2]) / np.maximum(w0 + w1 + w2,
                                                                            1e-300)
        return np.asarray(c), size, face

    def agrees(self, face: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """(q,) bool: the input face points the same way as ``normals`` (not the far side
        of a thin wall)."""
        return np.einsum("ij,ij->i", self._fn[face], normals) > 0.0


# ----------------------------------------------------------------------------- passes
class _State:
    """The mesh being remeshed: points, faces and the target size at each point."""

    def __init__(self, points: np.ndarray, faces: np.ndarray, size: np.ndarray) -> None:
        self.p = np.array(points, dtype=np.float64)
        self.f = np.array(faces, dtype=np.int64)
        self.h = np.array(size, dtype=np.float64)
        self.counts = {"splits": 0, "collapses": 0, "flips": 0}

    def face_normals(self, faces: np.ndarray) -> np.ndarray:
        return corner_normals(self.p[faces])


def _split(st: _State, proj: Projector) -> int:
    """Split the edges longer than 4/3 of their target (at most one per face)."""
    n = len(st.p)
    e = _edges(st.f, n)
    r = np.linalg.norm(st.p[e.a] - st.p[e.b], axis=1) / (0.5 * (st.h[e.a] + st.h[e.b]))
    cand = np.flatnonzero(r > _SPLIT)
    if not len(cand):
        return 0
    k = len(cand)
    ok = _independent(-r[cand], np.r_[e.f1[cand], e.f2[cand]], np.tile(np.arange(k), 2),
                      len(st.f))
    s = cand[ok]
    mid = 0.5 * (st.p[e.a[s]] + st.p[e.b[s]])
    c, hh, face = proj.project(mid)
    away = ~proj.agrees(face, st.face_normals(st.f[e.f1[s]]) + st.face_normals(st.f[e.f2[s]]))
    c[away] = mid[away]
    m = n + np.arange(len(s))
    a, b, cc, d = e.a[s], e.b[s], e.c[s], e.d[s]
    st.p = np.vstack([st.p, c])
    st.h = np.r_[st.h, hh]
    st.f[e.f1[s]] = np.c_[a, m, cc]
    st.f[e.f2[s]] = np.c_[b, m, d]
    st.f = np.vstack([st.f, np.c_[m, b, cc], np.c_[m, a, d]])
    st.counts["splits"] += len(s)
    return len(s)


def _collapse_ok(st: _State, ea: np.ndarray, eb: np.ndarray, f1: np.ndarray, f2: np.ndarray,
                 target: np.ndarray, h_target: np.ndarray, starts: np.ndarray,
                 fids: np.ndarray, min_angle: float, long_edge: float) -> np.ndarray:
    """(k,) bool: merging ``ea`` and ``eb`` at ``target`` leaves a valid star."""
    own_a, fa = _gather(starts, fids, ea)
    own_b, fb = _gather(starts, fids, eb)
    own = np.r_[own_a, own_b]
    fac = np.r_[fa, fb]
    keep = (fac != f1[own]) & (fac != f2[own])
    own, fac = own[keep], fac[keep]
    old = st.f[fac]
    moved = (old == ea[own, None]) | (old == eb[own, None])
    x_old = st.p[old]
    x_new = x_old.copy()
    x_new[moved] = np.repeat(target[own], 3, axis=0).reshape(-1, 3, 3)[moved]
    n_old, n_new = corner_normals(x_old), corner_normals(x_new)
    ang_old, ang_new = corner_min_angles(x_old), corner_min_angles(x_new)
    worst_old = np.minimum(corner_min_angles(st.p[st.f[f1]]), corner_min_angles(st.p[st.f[f2]]))
    np.minimum.at(worst_old, own, ang_old)
    h_new = np.where(moved, h_target[own, None], st.h[old])
    too_long = np.zeros(len(old), dtype=bool)
    for k in range(3):
        k2 = (k + 1) % 3
        ln = np.linalg.norm(x_new[:, k2] - x_new[:, k], axis=1)
        too_long |= (moved[:, k] | moved[:, k2]) & (
            ln > long_edge * 0.5 * (h_new[:, k] + h_new[:, k2]))
    bad = ((np.linalg.norm(n_new, axis=1) <= 0)
           | ((_cos(n_old, n_new) < 0.0) & (ang_old > 3.0))  # degenerate faces may turn
           | too_long
           | ((ang_new < min_angle) & (ang_new < worst_old[own] - 1e-3)))
    out = np.ones(len(ea), dtype=bool)
    out[own[bad]] = False
    return out


def _collapse(st: _State, proj: Projector, slivers: float | None = None,
              rounds: int = 4) -> int:
    """Collapse the edges shorter than 4/5 of their target (or, with ``slivers``, the
    shortest edge of every triangle with an angle below ``slivers`` degrees)."""
    n = len(st.p)
    e = _edges(st.f, n)
    ln = np.linalg.norm(st.p[e.a] - st.p[e.b], axis=1)
    r = ln / (0.5 * (st.h[e.a] + st.h[e.b]))
    long_edge = _SPLIT
    if slivers is None:
        cand = np.flatnonzero(r < _COLLAPSE)
    else:
        x = st.p[st.f]
        bad = np.flatnonzero(corner_min_angles(x) < slivers)
        if not len(bad):
            return 0
        el = np.linalg.norm(x[bad][:, [1, 2, 0]] - x[bad], axis=2)
        k = el.argmin(axis=1)
        short = np.c_[st.f[bad, k], st.f[bad, (k + 1) % 3]]
        ekey = edge_keys(np.c_[e.a, e.b], n)
        order = np.argsort(ekey)
        cand = np.unique(order[np.searchsorted(ekey[order], edge_keys(short, n))])
        long_edge = 1.6
    if not len(cand):
        return 0
    val = np.bincount(np.r_[e.a, e.b], minlength=n)
    cand = cand[(val[e.c[cand]] > 3) & (val[e.d[cand]] > 3)
                & (val[e.a[cand]] + val[e.b[cand]] > 6)]
    adj = edge_adjacency(np.c_[e.a, e.b], n)
    common = np.asarray(adj[e.a[cand]].multiply(adj[e.b[cand]]).sum(axis=1)).ravel()
    cand = cand[common == 2]  # the link condition
    if not len(cand):
        return 0
    ea, eb, f1, f2 = e.a[cand], e.b[cand], e.f1[cand], e.f2[cand]
    starts, fids = _vertex_faces(st.f, n)
    own_a, fa = _gather(starts, fids, ea)
    own_b, fb = _gather(starts, fids, eb)
    own = np.r_[own_a, own_b]
    fac = np.r_[fa, fb]
    prio = r[cand]
    alive = np.ones(len(cand), dtype=bool)
    blocked = np.zeros(len(st.f), dtype=bool)
    target = np.zeros((len(cand), 3))
    h_target = np.zeros(len(cand))
    accepted = np.zeros(len(cand), dtype=bool)
    for _ in range(rounds):
        hit = np.zeros(len(cand), dtype=bool)
        hit[own[blocked[fac]]] = True
        alive &= ~hit
        if not alive.any():
            break
        pick = alive[own]
        sel = np.flatnonzero(_independent(np.where(alive, prio, np.inf), fac[pick], own[pick],
                                          len(st.f)) & alive)
        if not len(sel):
            break
        mid = 0.5 * (st.p[ea[sel]] + st.p[eb[sel]])
        c, hh, face = proj.project(mid)
        agree = proj.agrees(face, st.face_normals(st.f[f1[sel]])
                            + st.face_normals(st.f[f2[sel]]))
        good = agree & _collapse_ok(st, ea[sel], eb[sel], f1[sel], f2[sel], c, hh, starts,
                                    fids, 15.0, long_edge)
        alive[sel] = False
        g = sel[good]
        target[g] = c[good]
        h_target[g] = hh[good]
        accepted[g] = True
        blocked[fac[accepted[own]]] = True
    sel = np.flatnonzero(accepted)
    if not len(sel):
        return 0
    st.p[ea[sel]] = target[sel]
    st.h[ea[sel]] = h_target[sel]
    vmap = np.arange(n)
    vmap[eb[sel]] = ea[sel]
    dead = np.zeros(len(st.f), dtype=bool)
    dead[f1[sel]] = True
    dead[f2[sel]] = True
    faces = vmap[st.f[~dead]]
    used = np.zeros(n, dtype=bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used) - 1
    st.p, st.h, st.f = st.p[used], st.h[used], remap[faces]
    st.counts["collapses"] += len(sel)
    return len(sel)


def _flip(st: _State, by_angle: bool = False) -> int:
    """Flip edges that bring the valences of their four vertices closer to 6 (or, with
    ``by_angle``, that raise the smaller angle of the two triangles by a degree)."""
    n = len(st.p)
    e = _edges(st.f, n)
    val = np.bincount(np.r_[e.a, e.b], minlength=n)
    ok = (val[e.a] > 3) & (val[e.b] > 3) & (e.c != e.d)
    gain = np.zeros(len(e.a))
    if not by_angle:
        gain = (np.abs(val[e.a] - 6) + np.abs(val[e.b] - 6) + np.abs(val[e.c] - 6)
                + np.abs(val[e.d] - 6)) - (np.abs(val[e.a] - 7) + np.abs(val[e.b] - 7)
                                           + np.abs(val[e.c] - 5) + np.abs(val[e.d] - 5))
        ok &= gain > 0
    cand = np.flatnonzero(ok)
    if not len(cand):
        return 0
    adj = edge_adjacency(np.c_[e.a, e.b], n)
    cand = cand[np.asarray(adj[e.c[cand], e.d[cand]]).ravel() == 0]
    a, b, c, d = e.a[cand], e.b[cand], e.c[cand], e.d[cand]
    o1, o2 = st.p[np.c_[a, b, c]], st.p[np.c_[b, a, d]]
    t1, t2 = np.c_[c, a, d], np.c_[c, d, b]
    n1, n2 = corner_normals(o1), corner_normals(o2)
    m1, m2 = corner_normals(st.p[t1]), corner_normals(st.p[t2])
    ang_old = np.minimum(corner_min_angles(o1), corner_min_angles(o2))
    ang_new = np.minimum(corner_min_angles(st.p[t1]), corner_min_angles(st.p[t2]))
    flat = (_cos(m1, n1 + n2) > 0.5) & (_cos(m2, n1 + n2) > 0.5) & (_cos(m1, m2) > 0.7) & (
        _cos(n1, n2) > 0.7)
    if by_angle:
        good = flat & (ang_new > ang_old + 1.0)
        prio = -(ang_new - ang_old)
    else:
        good = flat & (ang_new >= 0.6 * ang_old)
        prio = -gain[cand] - 1e-3 * (ang_new - ang_old)
    idx = np.flatnonzero(good)
    if not len(idx):
        return 0
    k = len(idx)
    ok = _independent(prio[idx], np.r_[a[idx], b[idx], c[idx], d[idx]],
                      np.tile(np.arange(k), 4), n)
    s = idx[ok]
    st.f[e.f1[cand[s]]] = t1[s]
    st.f[e.f2[cand[s]]] = t2[s]
    st.counts["flips"] += len(s)
    return len(s)


def _vertex_normals(st: _State) -> np.ndarray:
    nf = st.face_normals(st.f)
    acc = np.zeros_like(st.p)
    for k in range(3):
        np.add.at(acc, st.f[:, k], nf)
    return acc / np.maximum(np.linalg.norm(acc, axis=1, keepdims=True), 1e-300)


def _relax(st: _State, proj: Projector, step: float = 0.5) -> None:
    """Tangential relaxation towards the size-weighted centroid of each vertex's faces,
    then projection onto the input; moves that turn a face by more than 60 degrees, or land
    on the far side of a thin wall, are undone."""
    nf = st.face_normals(st.f)
    w = 0.5 * np.linalg.norm(nf, axis=1) / st.h[st.f].mean(axis=1) ** 2
    cen = st.p[st.f].mean(axis=1)
    acc = np.zeros_like(st.p)
    wsum = np.zeros(len(st.p))
    for k in range(3):
        np.add.at(acc, st.f[:, k], w[:, None] * cen)
        np.add.at(wsum, st.f[:, k], w)
    target = acc / np.maximum(wsum, 1e-300)[:, None]
    vn = _vertex_normals(st)
    delta = target - st.p
    delta -= np.einsum("ij,ij->i", delta, vn)[:, None] * vn
    c, hh, face = proj.project(st.p + step * delta)
    back = ~proj.agrees(face, vn)
    c[back] = st.p[back]
    hh[back] = st.h[back]
    for _ in range(4):
        bad = _cos(corner_normals(c[st.f]), nf) < 0.5
        if not bad.any():
            break
        v = np.unique(st.f[bad])
        c[v] = st.p[v]
        hh[v] = st.h[v]
    st.p, st.h = c, hh


# ----------------------------------------------------------------------------- entry points
@dataclass(frozen=True)
class RemeshReport(Record):
    """What :func:`remesh` did."""

    faces_in: int
    faces_out: int
    iterations: int
    splits: int
    collapses: int
    flips: int
    min_angle: float  # degrees, smallest angle of the result
    seconds: float


def remesh(surface: Surface, size: np.ndarray, *, iterations: int = 8,
           start: Surface | None = None, projector: Projector | None = None
           ) -> tuple[Surface, np.ndarray, RemeshReport]:
    """Remesh a closed surface so its edges follow ``size``; see the module docstring.

    Parameters
    ----------
    surface : Surface
        Closed, edge-manifold, consistently oriented input (mm). The result lies on it.
    size : (n,) float
        Target edge length at each input vertex (mm).
    iterations : int
        Split/collapse/flip/relax rounds (5-8 reach a stable mesh).
    start : Surface, optional
        Continue from this mesh (its vertices on ``surface``) instead of the input itself.
    projector : Projector, optional
        Reuse a projector built for ``surface`` and ``size``.

    Returns
    -------
    surface : Surface
        The remeshed surface (named like the input).
    size : (k,) float
        The target size at its vertices.
    report : RemeshReport
    """
    t0 = time.perf_counter()
    proj = projector or Projector(surface, size)
    if start is None:
        st = _State(surface.points, surface.faces, proj.size)
    else:
        c, hh, _ = proj.project(start.points)
        st = _State(start.points, start.faces, hh)
    n_iter = 0
    for n_iter in range(1, iterations + 1):  # noqa: B007 - reported
        for _ in range(4):
            if _split(st, proj) < 0.002 * len(st.f):
                break
        for _ in range(6):
            if _collapse(st, proj) < 0.002 * len(st.f):
                break
        for _ in range(3):
            if _flip(st) < 0.002 * len(st.f):
                break
        _relax(st, proj)
    for _ in range(4):
        changed = _collapse(st, proj, slivers=20.0) + _flip(st, by_angle=True)
        _relax(st, proj)
        if not changed:
            break
    out = Surface(st.p, st.f, surface.name)
    report = RemeshReport(surface.n_faces, out.n_faces, n_iter, st.counts["splits"],
                          st.counts["collapses"], st.counts["flips"],
                          float(corner_min_angles(st.p[st.f]).min()), time.perf_counter() - t0)
    return out, st.h, report


def surface_deviation(reference: Surface, other: Surface
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances between two surfaces, sampled both ways.

    Returns
    -------
    to_other : (n_ref,) float
        Distance from each vertex of ``reference`` to ``other`` (mm).
    to_reference : (m_other,) float
        Distance from each face centroid of ``other`` to ``reference`` (mm).
    nearest : (m_other,) int
        The ``reference`` face nearest each of those centroids.
    """
    import igl

    sq1, _, _ = igl.point_mesh_squared_distance(
        np.ascontiguousarray(reference.points), np.ascontiguousarray(other.points),
        np.ascontiguousarray(other.faces))
    sq2, i2, _ = igl.point_mesh_squared_distance(
        np.ascontiguousarray(other.face_centroids), np.ascontiguousarray(reference.points),
        np.ascontiguousarray(reference.faces))
    return (np.sqrt(np.maximum(sq1, 0.0)), np.sqrt(np.maximum(sq2, 0.0)),
            np.asarray(i2, dtype=np.int64))
