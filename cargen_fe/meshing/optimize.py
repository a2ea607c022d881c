"""Local improvement of a tetrahedral mesh after TetGen or fTetWild.

TetGen's quality switch bounds the radius-edge ratio, which does not exclude slivers, and
with ``-Y`` (surface kept) it cannot touch tets next to the boundary, so a few of a real
bone's tets fail the default gate (scaled Jacobian < 0.1 or a dihedral angle below 5
degrees). :func:`improve_tets` repairs them locally, only around failing tets:

* **vertex smoothing**: a free (interior) vertex of a bad tet moves to the best of a few
  candidate positions (towards the centroid of its neighbours, small steps along the axes
  and away from the worst tet's opposite face), if that raises the worst quality of its star;
* **edge removal** (Shewchuk): an interior edge of a bad tet with 3 to 7 tets around it is
  removed; the ring polygon is re-triangulated by dynamic programming for the best worst
  quality (3-2 flip, 4-4 flip, ...);
* **2-3 flips** across the interior faces of a bad tet;
* **boundary slivers**: a bad tet with two (three) boundary faces is deleted, which flips a
  surface edge (removes a valence-3 surface vertex); never on locked faces (the cartilage
  footprint) and never when it would make the surface non-manifold. The volume removed is
  reported (a flat sliver's volume is tiny).

Every operation is accepted only if it raises the minimum quality of the tets it replaces
without adding to the number of them below the work threshold (or lowers that number
without lowering the minimum), so the mesh never gets worse, stays conforming and keeps
positive orientation (raising the minimum alone lets a vertex move or an edge split push
several neighbours below the gate; measured in the docs, explanation/meshing). Surface
vertices never move. The quality driving the choices is ``q = min(scaled Jacobian,
min sine of the dihedral angles / sin(70.53 deg))`` (1 for the regular tet, <= 0 inverted).
"""

from __future__ import annotations

import logging
from collections import defaultdict
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..records import Record
from ..topology import boundary_faces, cell_edges

__all__ = ["tet_q", "ImproveReport", "improve_tets"]

log = logging.getLogger(__name__)

_SIN_REG = np.sqrt(8.0) / 3.0  # sin(70.53 deg)
_EDGES = cell_edges("tet4")
# the two faces (by opposite vertex) that share each edge: faces opposite the other vertices
_EDGE_OPP = ((2, 3), (1, 3), (1, 2), (0, 3), (0, 2), (0, 1))


def tet_q(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(k,) float: ``min(scaled Jacobian, min dihedral sine / sin(70.53°))``; <= 0 inverted."""
    x = points[tets]
    return _q_from_coords(x)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.empty_like(u)
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return out


def _norm(u: np.ndarray) -> np.ndarray:
    return np.sqrt((u * u).sum(axis=-1))


def _q_from_coords(x: np.ndarray) -> np.ndarray:
    a, b, c, d = x[:, 0], x[:, 1], x[:, 2], x[:, 3]
    e = [b - a, c - a, d - a, c - b, d - b, d - c]
    det = (e[0] * _cross(e[1], e[2])).sum(axis=-1)
    ln = [_norm(v) for v in e]
    corner = np.maximum.reduce([ln[0] * ln[1] * ln[2], ln[0] * ln[3] * ln[4],
                                ln[1] * ln[3] * ln[5], ln[2] * ln[4] * ln[5]])
    sj = np.sqrt(2.0) * det / np.maximum(corner, 1e-300)
    # twice the face areas, face k opposite vertex k
    area = [_norm(_cross(e[3], e[4])), _norm(_cross(e[1], e[2])),
            _norm(_cross(e[0], e[2])), _norm(_cross(e[0], e[1]))]
    smin = None
    for k, (i, j) in enumerate(_EDGE_OPP):
        # sin(theta_e) = 3 V l_e / (2 A_i A_j) = det * l_e / (|n_i| |n_j|), |n| = 2 A
        s = det * ln[k] / np.maximum(area[i] * area[j], 1e-300)
        smin = s if smin is None else np.minimum(smin, s)
    return np.minimum(sj, smin / _SIN_REG)


@dataclass(frozen=True)
class ImproveReport(Record):
    """What :func:`improve_tets` did."""

    bad_before: int
    bad_after: int
    q_min_before: float
    q_min_after: float
    smoothed: int
    edge_removals: int
    flips23: int
    boundary_removed: int
    volume_removed: float
    passes: int
    edge_splits: int = 0


    def summary(self) -> str:
        return (f"bad tets {self.bad_before} -> {self.bad_after} (q {self.q_min_before:.3f} -> "
                f"{self.q_min_after:.3f}); {self.smoothed} vertex moves, {self.edge_removals} "
                f"edge removals, {self.flips23} 2-3 flips, {self.edge_splits} edge splits, "
                f"{self.boundary_removed} boundary "
                f"slivers removed ({self.volume_removed:.2e} mm^3)")


@lru_cache(maxsize=16)
def _triangles_of_polygon(n: int) -> np.ndarray:
    return np.array([(i, j, k) for i in range(n) for j in range(i + 1, n)
                     for k in range(j + 1, n)], dtype=np.int64)


def _sorted_key(a: int, b: int, c: int) -> tuple[int, int, int]:
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return (a, b, c)


class _Work:
    def __init__(self, points, tets, fixed, footprint, bf):
        self.p = np.array(points, dtype=np.float64)
        self.tets = np.array(tets, dtype=np.int64)
        self.alive = np.ones(len(self.tets), dtype=bool)
        self.new: list[tuple[int, int, int, int]] = []
        self.fixed = np.asarray(fixed, dtype=bool).copy()
        self.locked = {_sorted_key(*map(int, f)) for f in np.asarray(footprint).reshape(-1, 3)}
        self.bface = {_sorted_key(*map(int, f)) for f in bf}
        self.bedge: dict[tuple[int, int], int] = defaultdict(int)
        for a, b, c in self.bface:
            for e in ((a, b), (a, c), (b, c)):
                self.bedge[e] += 1
        self.q_good = 1.0
        self.q_bad = 0.0
        self.counts = dict(smoothed=0, edge_removals=0, flips23=0, boundary_removed=0,
                           edge_splits=0)
        self.volume_removed = 0.0

    # ---- tet storage with appends
    def get(self, ti: int) -> tuple[int, int, int, int]:
        if ti < len(self.tets):
            r = self.tets[ti]
            return (int(r[0]), int(r[1]), int(r[2]), int(r[3]))
        return self.new[ti - len(self.tets)]

    def is_alive(self, ti: int) -> bool:
        if ti < len(self.tets):
            return bool(self.alive[ti])
        return self.new_alive[ti - len(self.tets)]

    def all_tets(self) -> np.ndarray:
        old = self.tets[self.alive]
        if self.new:
            nw = np.array(self.new, dtype=np.int64)[np.array(self.new_alive, dtype=bool)]
            return np.concatenate([old, nw]) if len(nw) else old
        return old

    # ---- region
    def build_region(self, bad_ids: np.ndarray, all_t: np.ndarray):
        core = np.zeros(len(self.p), dtype=bool)
        core[all_t[bad_ids].ravel()] = True
        in_region = np.flatnonzero(core[all_t].any(axis=1))
        # restart storage from the compacted array
        self.tets = all_t
        self.alive = np.ones(len(all_t), dtype=bool)
        self.new = []
        self.new_alive: list[bool] = []
        self.core = core
        self.vt: dict[int, set[int]] = defaultdict(set)
        self.face: dict[tuple[int, int, int], set[int]] = defaultdict(set)
        for ti in in_region.tolist():
            self._register(ti, self.get(ti))

    def _register(self, ti, tet):
        a, b, c, d = tet
        for v in tet:
            self.vt[v].add(ti)
        for f in ((b, c, d), (a, c, d), (a, b, d), (a, b, c)):
            self.face[_sorted_key(*f)].add(ti)

    def _unregister(self, ti, tet):
        a, b, c, d = tet
        for v in tet:
            self.vt[v].discard(ti)
        for f in ((b, c, d), (a, c, d), (a, b, d), (a, b, c)):
            s = self.face.get(_sorted_key(*f))
            if s is not None:
                s.discard(ti)

    def replace(self, old_ids: list[int], new_tets: list[tuple[int, int, int, int]]) -> list[int]:
        for ti in old_ids:
            self._unregister(ti, self.get(ti))
            if ti < len(self.tets):
                self.alive[ti] = False
            else:
                self.new_alive[ti - len(self.tets)] = False
        ids = []
        for tet in new_tets:
            ti = len(self.tets) + len(self.new)
            self.new.append(tet)
            self.new_alive.append(True)
            self._register(ti, tet)
            ids.append(ti)
        return ids

    def q_of(self, tets: list[tuple[int, int, int, int]]) -> np.ndarray:
        return tet_q(self.p, np.array(tets, dtype=np.int64).reshape(-1, 4))

    # ---- operations
    def smooth_vertex(self, v: int, iterations: int = 8) -> bool:
        """Move free vertex v to raise the worst quality of its star (pattern search)."""
        if self.fixed[v] or not self.core[v]:
            return False
        star = [ti for ti in self.vt[v] if self.is_alive(ti)]
        if not star:
            return False
        st = np.array([self.get(ti) for ti in star], dtype=np.int64)
        pos = st == v
        coords = self.p[st]
        x0 = self.p[v].copy()
        qs = _q_from_coords(coords)
        best_x, best_q = x0, float(qs.min())
        best_n = int((qs < self.q_bad).sum())
        nbrs = np.unique(st[~pos])
        lap = self.p[nbrs].mean(axis=0)
        h = 0.15 * np.min(np.linalg.norm(self.p[nbrs] - x0, axis=1))
        improved = False
        rng = np.random.default_rng(v)
        steps = np.array([0.1, 0.25, 0.5, 1.0])[:, None]
        for _ in range(iterations):
            # the two worst tets: step away from their opposite faces, or to the apex that
            # would make the worst one regular
            cand = [best_x + steps * (lap - best_x)]
            dirs = [np.eye(3), -np.eye(3), rng.normal(size=(6, 3))]
            for w in np.argsort(qs)[:2].tolist():
                fa, fb, fc = self.p[st[w][~pos[w]]]
                n = np.cross(fb - fa, fc - fa)
                n /= max(np.linalg.norm(n), 1e-300)
                if np.dot(best_x - fa, n) < 0:
                    n = -n
                dirs.append(n[None])
                size = (np.linalg.norm(fb - fa) + np.linalg.norm(fc - fb)
                        + np.linalg.norm(fa - fc)) / 3.0
                apex = (fa + fb + fc) / 3.0 + n * size * np.sqrt(2.0 / 3.0)
                cand.append(best_x + steps * (apex - best_x))
            d = np.vstack(dirs)
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            cand = np.vstack(cand + [best_x + h * d, best_x + 0.4 * h * d])  # type: ignore[assignment]
            many = np.repeat(coords[None], len(cand), axis=0)
            many[:, pos] = np.repeat(cand, pos.sum(), axis=0).reshape(len(cand), -1, 3)
            qall = _q_from_coords(many.reshape(-1, 4, 3)).reshape(len(cand), -1)
            qc = qall.min(axis=1)
            nc = (qall < self.q_bad).sum(axis=1)
            ok = ((nc <= best_n) & (qc > best_q + 1e-9)) | ((nc < best_n) & (qc >= best_q))
            # the best of those: fewest below q_bad, then the highest worst quality
            k = int(np.lexsort((-qc, nc + np.where(ok, 0, 10 ** 6)))[0])
            if ok[k]:
                best_q, best_x, qs = float(qc[k]), cand[k], qall[k]
                best_n = int(nc[k])
                improved = True
                if best_q >= self.q_good:
                    break
            else:
                h *= 0.5
        if improved:
            self.p[v] = best_x
            self.counts["smoothed"] += 1
        return improved

    def around(self, a: int, b: int) -> list[int]:
        """The live tets around edge ``a``-``b``."""
        return [ti for ti in (self.vt[a] & self.vt[b]) if self.is_alive(ti)]

    def remove_edge(self, a: int, b: int) -> bool:
        if not (self.core[a] or self.core[b]):
            return False
        around = self.around(a, b)
        n = len(around)
        if n < 3 or n > 7:
            return False
        # ring edges x-y from each tet (a, b, x, y)
        nxt: dict[int, int] = {}
        prv: dict[int, int] = {}
        for ti in around:
            tet = self.get(ti)
            x, y = [v for v in tet if v != a and v != b]
            s = _orient(self.p, a, b, x, y)
            if s < 0:
                x, y = y, x
            if x in nxt or y in prv:
                return False
            nxt[x] = y
            prv[y] = x
        start = next(iter(nxt))
        ring = [start]
        while len(ring) < n:
            nx = nxt.get(ring[-1])
            if nx is None or nx == start:
                return False
            ring.append(nx)
        if nxt.get(ring[-1]) != start:
            return False  # open ring: boundary edge or region border
        q_old = self.q_of([self.get(ti) for ti in around])
        old_q = q_old.min()
        tris = _triangles_of_polygon(n)
        r = np.array(ring)
        u, v_, w = r[tris[:, 0]], r[tris[:, 1]], r[tris[:, 2]]
        top = np.stack([u, v_, w, np.full(len(u), b)], axis=1)
        bot = np.stack([u, w, v_, np.full(len(u), a)], axis=1)
        qt = np.minimum(tet_q(self.p, top), tet_q(self.p, bot))
        qtri = {tuple(t): q for t, q in zip(tris.tolist(), qt.tolist(), strict=True)}
        best, choice = _best_triangulation(n, qtri)
        if best <= max(old_q, 0.0) + 1e-9:
            return False
        new = []
        for i, j, k in choice:
            new.append((ring[i], ring[j], ring[k], b))
            new.append((ring[i], ring[k], ring[j], a))
        if not _better(q_old, self.q_of(new), self.q_bad):
            return False
        self.replace(around, new)
        self.counts["edge_removals"] += 1
        return True

    def flip23(self, ti: int, face: tuple[int, int, int]) -> bool:
        key = _sorted_key(*face)
        owners = [t for t in self.face.get(key, ()) if self.is_alive(t)]
        if len(owners) != 2:
            return False
        t1, t2 = owners
        d = [v for v in self.get(t1) if v not in key][0]
        e = [v for v in self.get(t2) if v not in key][0]
        a, b, c = key
        cand = [(e, d, a, b), (e, d, b, c), (e, d, c, a)]
        q = self.q_of(cand)
        if np.all(q < 0):
            cand = [(d, e, a, b), (d, e, b, c), (d, e, c, a)]
            q = self.q_of(cand)
        if np.any(q <= 0):
            return False
        if not _better(self.q_of([self.get(t1), self.get(t2)]), q, self.q_bad):
            return False
        self.replace([t1, t2], cand)
        self.counts["flips23"] += 1
        return True

    def split_edge(self, a: int, b: int) -> bool:
        """Split an interior edge at a new free vertex and place it for the best star."""
        if not (self.core[a] and self.core[b]):
            return False
        around = self.around(a, b)
        if len(around) < 3:
            return False
        # the ring must close (interior edge)
        seen: dict[int, int] = defaultdict(int)
        for ti in around:
            for v in self.get(ti):
                if v != a and v != b:
                    seen[v] += 1
        if any(c != 2 for c in seen.values()):
            return False
        old = [self.get(ti) for ti in around]
        q_old = self.q_of(old)
        m = len(self.p)
        self.p = np.vstack([self.p, 0.5 * (self.p[a] + self.p[b])])
        self.fixed = np.append(self.fixed, False)
        self.core = np.append(self.core, True)
        new = []
        for tet in old:
            new.append(tuple(m if v == b else v for v in tet))
            new.append(tuple(m if v == a else v for v in tet))
        ids = self.replace(around, new)  # type: ignore[arg-type]
        self.smooth_vertex(m)
        if not _better(q_old, self.q_of([self.get(ti) for ti in ids]), self.q_bad):
            self.replace(ids, old)  # undo; the appended vertex stays unused
            return False
        self.counts["edge_splits"] += 1
        return True

    def remove_boundary_tet(self, ti: int) -> bool:
        tet = self.get(ti)
        a, b, c, d = tet
        faces = [_sorted_key(b, c, d), _sorted_key(a, c, d), _sorted_key(a, b, d),
                 _sorted_key(a, b, c)]
        on_b = [f in self.bface for f in faces]
        nb = sum(on_b)
        if nb < 2 or any(f in self.locked for f, ob in zip(faces, on_b, strict=True) if ob):
            return False
        if any(len(self.face.get(f, ())) != 1 for f, ob in zip(faces, on_b, strict=True) if ob):
            return False
        inner = [f for f, ob in zip(faces, on_b, strict=True) if not ob]
        # inner faces must be shared with a neighbour inside the region (else unknown)
        if any(len([t for t in self.face.get(f, ()) if self.is_alive(t)]) != 2 for f in inner):
            return False
        if nb == 2:
            # the new boundary edge (shared by the two inner faces) must not exist already
            e = tuple(sorted(set(inner[0]) & set(inner[1])))
            if self.bedge.get(e, 0) > 0:  # type: ignore[arg-type]
                return False
        elif nb == 3:
            apex = [v for k, v in enumerate(tet) if on_b[k] is False][0]
            if len([t for t in self.vt[apex] if self.is_alive(t)]) != 1:
                return False
        else:
            return False
        vol = abs(_orient(self.p, a, b, c, d)) / 6.0
        for f, ob in zip(faces, on_b, strict=True):
            fe = ((f[0], f[1]), (f[0], f[2]), (f[1], f[2]))
            if ob:
                self.bface.discard(f)
                for e in fe:
                    self.bedge[e] -= 1
            else:
                self.bface.add(f)
                for e in fe:
                    self.bedge[e] += 1
        self.replace([ti], [])
        self.counts["boundary_removed"] += 1
        self.volume_removed += vol
        return True


def _better(q_old: np.ndarray, q_new: np.ndarray, q_bad: float) -> bool:
    """Whether tets of quality ``q_new`` may replace ``q_old``: neither the worst quality
    nor the number below ``q_bad`` gets worse, and one of them gets better."""
    lo_old, lo_new = float(q_old.min()), float(q_new.min())
    n_old, n_new = int((q_old < q_bad).sum()), int((q_new < q_bad).sum())
    return (n_new <= n_old and lo_new > lo_old + 1e-9) or (n_new < n_old and lo_new >= lo_old)


def _orient(p, a, b, c, d) -> float:
    u, v, w = p[b] - p[a], p[c] - p[a], p[d] - p[a]
    return float(u @ np.cross(v, w))


def _best_triangulation(n: int, qtri: dict) -> tuple[float, list[tuple[int, int, int]]]:
    """Triangulation of polygon 0..n-1 maximising the worst triangle score (Klincsek DP)."""
    best: dict[tuple[int, int], tuple[float, list]] = {}
    for i in range(n - 1):
        best[(i, i + 1)] = (np.inf, [])
    for gap in range(2, n):
        for i in range(0, n - gap):
            j = i + gap
            cur: tuple[float, list] = (-np.inf, [])
            for k in range(i + 1, j):
                q = min(qtri[(i, k, j)], best[(i, k)][0], best[(k, j)][0])
                if q > cur[0]:
                    cur = (q, best[(i, k)][1] + best[(k, j)][1] + [(i, k, j)])
            best[(i, j)] = cur
    return best[(0, n - 1)]


def improve_tets(points: np.ndarray, tets: np.ndarray, *, fixed: np.ndarray | None = None,
                 footprint: np.ndarray | None = None, q_bad: float = 0.12,
                 max_passes: int = 6, remove_boundary: bool = True, max_work: int = 5000
                 ) -> tuple[np.ndarray, np.ndarray, ImproveReport]:
    """Improve the tets whose quality ``q`` (see :func:`tet_q`) is below ``q_bad``.

    Parameters
    ----------
    points : (n, 3) float
    tets : (k, 4) int
        Positively oriented.
    fixed : (n,) bool, optional
        Vertices that must not move; boundary vertices are always fixed.
    footprint : (f, 3) int, optional
        Boundary faces that must stay (for example the cartilage footprint).
    q_bad : float
        Work threshold; the default gate (scaled Jacobian >= 0.1, dihedral in [5, 175])
        corresponds to q >= about 0.1.
    max_passes : int
    remove_boundary : bool
        Allow deleting boundary slivers (changes the surface outside ``footprint``).
    max_work : int
        At most this many of the worst tets are worked on per pass (bounds the time when
        the threshold is unreachable for most of the mesh).

    Returns
    -------
    points : (n, 3) float
        Same vertices (interior ones possibly moved; unused ones are kept).
    tets : (k2, 4) int
    report : ImproveReport
    """
    pts = np.asarray(points, dtype=np.float64)
    t = np.asarray(tets, dtype=np.int64)
    fx = np.zeros(len(pts), dtype=bool) if fixed is None else np.asarray(fixed, bool).copy()
    bf, _ = boundary_faces(t, "tet4", len(pts))
    fx[bf.ravel()] = True
    w = _Work(pts, t, fx, np.zeros((0, 3), np.int64) if footprint is None else footprint,
              bf)
    w.q_good = 1.5 * q_bad
    w.q_bad = q_bad
    q = tet_q(w.p, t)
    bad_before = int((q < q_bad).sum())
    q_min_before = float(q.min()) if len(q) else 1.0
    all_t = t
    passes = 0
    for passes in range(1, max_passes + 1):  # noqa: B007 - reported
        q = tet_q(w.p, all_t)
        bad = np.flatnonzero(q < q_bad)
        if not len(bad):
            break
        before = dict(w.counts)
        order = bad[np.argsort(q[bad])][:max_work]
        w.build_region(order, all_t)
        for ti in order.tolist():
            if not w.is_alive(ti):
                continue
            tet = w.get(ti)
            if w.q_of([tet])[0] >= q_bad:
                continue
            done = False
            for v in tet:
                if w.smooth_vertex(v) and w.q_of([tet])[0] >= q_bad:
                    done = True
                    break
            if done:
                continue
            for i, j in _EDGES:
                if w.remove_edge(tet[i], tet[j]):
                    done = True
                    break
            if done:
                continue
            a, b, c, d = tet
            for f in ((b, c, d), (a, c, d), (a, b, d), (a, b, c)):
                if w.flip23(ti, f):
                    done = True
                    break
            if done:
                continue
            if remove_boundary and w.remove_boundary_tet(ti):
                continue
            lens = [np.linalg.norm(w.p[tet[i]] - w.p[tet[j]]) for i, j in _EDGES]
            for k in np.argsort(lens)[::-1].tolist():
                i, j = _EDGES[k]
                if w.split_edge(tet[i], tet[j]):
                    break
        all_t = w.all_tets()
        if w.counts == before:
            break
    q = tet_q(w.p, all_t)
    report = ImproveReport(
        bad_before=bad_before, bad_after=int((q < q_bad).sum()), q_min_before=q_min_before,
        q_min_after=float(q.min()) if len(q) else 1.0, smoothed=w.counts["smoothed"],
        edge_removals=w.counts["edge_removals"], flips23=w.counts["flips23"],
        boundary_removed=w.counts["boundary_removed"], volume_removed=w.volume_removed,
        passes=passes, edge_splits=w.counts["edge_splits"])
    log.debug("improve_tets: %s", report.summary())
    return w.p, all_t, report
