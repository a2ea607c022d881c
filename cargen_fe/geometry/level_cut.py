"""Cut a triangle surface along the zero set of a vertex field, keeping it conforming.

The field is linear on each triangle, so its zero set is one straight segment per crossed
triangle: together a polyline with its vertices on the surface's edges. :func:`level_cut`
makes that polyline a chain of mesh edges:

1. **Snapping.** A crossing closer to one end of its edge than ``snap`` times the edge
   would leave a sliver; instead, that end vertex moves along the edge onto the crossing
   (it stays on the surface: the edge lies on it) and its field value becomes 0. Vertices
   move in rounds, never two neighbours in one round, the nearest crossing first; a move
   that would turn a triangle around it by more than ``max_turn`` degrees or make its
   smallest angle smaller than both ``min_angle`` and its own is not made. Two zero
   vertices are neighbours only across an edge whose two triangles lie on opposite sides
   (the edge is then part of the cut), so no triangle has three zero vertices.
2. **Cutting.** Every edge whose ends have opposite signs gets a vertex at the crossing
   (shared by both triangles, so the surface stays closed and manifold). A triangle with
   two crossed edges is split into a triangle and a quad, the quad along the diagonal that
   keeps the larger smallest angle; a triangle with one crossed edge (and a zero vertex
   opposite) into two triangles.

Face ``i < m`` of the result is the first piece of input face ``i`` (the whole face when it
is not cut); the other pieces follow. Vertex ``i < n`` is input vertex ``i`` (moved when
snapped); the crossings follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..surface import Surface
from .triangles import corner_normals, triangle_min_angles

__all__ = ["LevelCut", "level_cut"]


@dataclass(frozen=True, eq=False)
class LevelCut:
    """A surface cut along the zero set of a vertex field (see the module notes).

    Attributes
    ----------
    surface : Surface
        The cut surface.
    inside : (m2,) bool
        Faces where the field is positive.
    parent : (m2,) int
        The input face each face lies in.
    field : (n2,) float
        The field on the cut surface's vertices (0 on the cut).
    crossing : (n2,) bool
        The vertices made on crossed edges (the last ones).
    moved : (k,) int
        Input vertices moved onto the zero set.
    displacement : (k,) float
        How far each of them moved (mm).
    """

    surface: Surface
    inside: np.ndarray
    parent: np.ndarray
    field: np.ndarray
    crossing: np.ndarray
    moved: np.ndarray
    displacement: np.ndarray

    @property
    def added_vertices(self) -> int:
        """Vertices made on the crossed edges."""
        return int(np.count_nonzero(self.crossing))


def _normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m, 3) float: unit normals of the faces (zero for degenerate ones)."""
    c = corner_normals(points[faces])
    n = np.linalg.norm(c, axis=1, keepdims=True)
    return np.divide(c, n, out=np.zeros_like(c), where=n > 0)


def _opposite(surface: Surface) -> np.ndarray:
    """(e, 2) int: for each unique edge the vertex opposite it in each of its two faces."""
    _, inv, cnt = surface._edge_map
    if np.any(cnt != 2):
        raise GeometryError(f"{surface.name}: level cut needs a closed, edge-manifold surface "
                            f"({int(np.count_nonzero(cnt != 2))} edges not in two faces)")
    m = surface.n_faces
    f = surface.faces
    order = np.argsort(inv, kind="stable")
    he = order.reshape(-1, 2)  # the two half-edges of each unique edge
    # half-edge k*m + i runs f[i, k] -> f[i, k+1]; its opposite vertex is f[i, k+2]
    return f[he % m, (he // m + 2) % 3]


def _snap_round(surface: Surface, pts: np.ndarray, phi: np.ndarray, frozen: np.ndarray,
                opp: np.ndarray, snap: float, min_angle: float, max_turn: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """One round of snapping: (vertices moved, their new positions)."""
    e = surface.edges
    a, b = e[:, 0], e[:, 1]
    pa, pb = phi[a], phi[b]
    crossed = np.flatnonzero(pa * pb < 0)
    t = pa[crossed] / (pa[crossed] - pb[crossed])
    # candidate moves: (vertex, fraction of its edge, the other end)
    vert = np.r_[a[crossed], b[crossed]]
    frac = np.r_[t, 1.0 - t]
    other = np.r_[b[crossed], a[crossed]]
    ok = (frac < snap) & ~frozen[vert]
    vert, frac, other = vert[ok], frac[ok], other[ok]
    if not len(vert):
        return np.zeros(0, np.int64), np.zeros((0, 3))
    # the nearest crossing of each vertex
    order = np.lexsort((frac, vert))
    first = np.r_[True, vert[order][1:] != vert[order][:-1]]
    sel = order[first]
    vert, frac, other = vert[sel], frac[sel], other[sel]
    # a zero neighbour only across an edge whose two faces lie on opposite sides (it becomes
    # a rim edge); a vertex that cannot move now never will
    good_edge = (phi[opp[:, 0]] * phi[opp[:, 1]]) < 0
    bad = np.zeros(len(phi), dtype=bool)
    bad[a[(phi[b] == 0) & ~good_edge]] = True
    bad[b[(phi[a] == 0) & ~good_edge]] = True
    frozen[vert[bad[vert]]] = True
    keep = ~bad[vert]
    vert, frac, other = vert[keep], frac[keep], other[keep]
    # no two neighbours in one round: a vertex moves when no neighbour has a nearer crossing
    best = np.full(len(phi), np.inf)
    best[vert] = frac + 1e-12 * vert / max(len(phi), 1)  # ties: the smaller id wins
    beaten = np.zeros(len(phi), dtype=bool)
    both = np.isfinite(best[a]) & np.isfinite(best[b])
    beaten[np.where(best[a] > best[b], a, b)[both]] = True
    keep = ~beaten[vert]
    vert, frac, other = vert[keep], frac[keep], other[keep]
    new = pts[vert] + frac[:, None] * (pts[other] - pts[vert])
    # the triangles around each moved vertex must stay well shaped
    f = surface.faces
    around = np.flatnonzero(np.isin(f, vert).any(axis=1))
    moved = pts.copy()
    moved[vert] = new
    fa = f[around]
    n0, n1 = _normals(pts, fa), _normals(moved, fa)
    ang0, ang1 = triangle_min_angles(pts, fa), triangle_min_angles(moved, fa)
    bad = ((np.einsum("ij,ij->i", n0, n1) < np.cos(np.radians(max_turn)))
           | (ang1 < np.minimum(ang0, min_angle)))
    refused = np.zeros(len(phi), dtype=bool)
    refused[fa[bad].ravel()] = True
    keep = ~refused[vert]
    frozen[vert[~keep]] = True
    return vert[keep], new[keep]


def _split(surface: Surface, pts: np.ndarray, phi: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split the crossed triangles: (points, faces, parent, sign of each face)."""
    f = surface.faces
    m, n = len(f), len(pts)
    e = surface.edges
    _, inv, _ = surface._edge_map
    s = np.sign(phi)
    crossed = s[e[:, 0]] * s[e[:, 1]] < 0
    cid = np.full(len(e), -1, dtype=np.int64)
    cid[crossed] = n + np.arange(int(crossed.sum()))
    ea, eb = e[crossed, 0], e[crossed, 1]
    t = phi[ea] / (phi[ea] - phi[eb])
    new_pts = np.vstack([pts, pts[ea] + t[:, None] * (pts[eb] - pts[ea])])
    # the crossing on edge k (corner k -> k+1) of each face
    x = cid[inv].reshape(3, m).T
    nx = (x >= 0).sum(axis=1)
    sf = s[f]
    faces: list[np.ndarray] = [f.copy()]
    parent: list[np.ndarray] = [np.arange(m)]
    sign: list[np.ndarray] = [np.where(sf.sum(axis=1) > 0, 1.0, -1.0)]
    # two crossed edges: the lone corner j has both its edges crossed (j and j - 1)
    two = np.flatnonzero(nx == 2)
    if len(two):
        xx = x[two] >= 0
        j = np.argmax(xx & np.roll(xx, 1, axis=1), axis=1)
        v, b, c = f[two, j], f[two, (j + 1) % 3], f[two, (j + 2) % 3]
        p, q = x[two, j], x[two, (j + 2) % 3]
        tri = np.c_[v, p, q]
        qa = (np.c_[p, b, c], np.c_[p, c, q])
        qb = (np.c_[p, b, q], np.c_[b, c, q])
        score_a = np.minimum(triangle_min_angles(new_pts, qa[0]),
                             triangle_min_angles(new_pts, qa[1]))
        score_b = np.minimum(triangle_min_angles(new_pts, qb[0]),
                             triangle_min_angles(new_pts, qb[1]))
        use_a = score_a >= score_b
        q1, q2 = qb[0].copy(), qb[1].copy()
        q1[use_a], q2[use_a] = qa[0][use_a], qa[1][use_a]
        faces[0][two] = tri
        sign[0][two] = s[v]
        faces += [q1, q2]
        parent += [two, two]
        sign += [s[b], s[b]]
    # one crossed edge k, the zero vertex opposite it (corner k + 2)
    one = np.flatnonzero(nx == 1)
    if len(one):
        k = np.argmax(x[one] >= 0, axis=1)
        a_, b_, z = f[one, k], f[one, (k + 1) % 3], f[one, (k + 2) % 3]
        p = x[one, k]
        faces[0][one] = np.c_[a_, p, z]
        sign[0][one] = s[a_]
        faces.append(np.c_[p, b_, z])
        parent.append(one)
        sign.append(s[b_])
    return new_pts, np.vstack(faces), np.concatenate(parent), np.concatenate(sign)


def level_cut(surface: Surface, field: np.ndarray, *, snap: float = 0.4,
              min_angle: float = 15.0, max_turn: float = 20.0, max_rounds: int = 20
              ) -> LevelCut:
    """Cut a closed surface along the zero set of a vertex field (see the module notes).

    Parameters
    ----------
    surface : Surface
        Closed and edge-manifold.
    field : (n,) float
        Values at the vertices; the cut is where the linear interpolation is 0.
    snap : float
        A crossing within this fraction of its edge from an end moves that end onto it.
    min_angle, max_turn : float
        Degrees: a move is refused when it makes a triangle's smallest angle smaller than
        ``min_angle`` (and than before), or turns its normal by more than ``max_turn``.
    max_rounds : int
        Rounds of snapping.

    Returns
    -------
    LevelCut

    Raises
    ------
    GeometryError
        The surface is not closed and edge-manifold, or the field's length does not match.

    Examples
    --------
    >>> import numpy as np
    >>> from cargen_fe.phantom import hip_phantom
    >>> s = hip_phantom(3.0).head
    >>> cut = level_cut(s, s.points[:, 2] - 10.3)
    >>> cut.surface.is_closed, bool(np.all(cut.surface.face_centroids[cut.inside, 2] > 10.3))
    (True, True)
    """
    phi = np.asarray(field, dtype=np.float64).copy()
    if phi.shape != (surface.n_points,):
        raise GeometryError(f"{surface.name}: level cut needs one value per vertex "
                            f"({surface.n_points}), got shape {phi.shape}")
    opp = _opposite(surface)
    scale = float(np.abs(phi).max(initial=0.0)) or 1.0
    phi[phi == 0] = 1e-12 * scale  # every vertex on one side until it is snapped
    pts = surface.points.copy()
    start = surface.points
    frozen = np.zeros(surface.n_points, dtype=bool)
    for _ in range(max_rounds):
        vert, new = _snap_round(surface, pts, phi, frozen, opp, snap, min_angle, max_turn)
        if not len(vert):
            break
        pts[vert] = new
        phi[vert] = 0.0
    moved = np.flatnonzero(phi == 0)
    new_pts, faces, parent, sign = _split(surface, pts, phi)
    n_new = len(new_pts) - surface.n_points
    cut = Surface(new_pts, faces, surface.name)
    return LevelCut(cut, sign > 0, parent, np.r_[phi, np.zeros(n_new)],
                    np.r_[np.zeros(surface.n_points, dtype=bool), np.ones(n_new, dtype=bool)],
                    moved, np.linalg.norm(pts[moved] - start[moved], axis=1))
