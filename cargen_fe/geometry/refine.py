"""Local, conforming refinement of a closed surface by longest-edge bisection.

:func:`split_long_edges` splits the edges of some faces of a closed, edge-manifold surface
at their midpoints until every edge there is at most 4/3 of a target length (as the
remesher's split rule, :mod:`cargen_fe.geometry.remesh`). It bisects the longest edge of a
face only, and when that edge is not also the longest of the face on its other side, that
face is refined first (the longest-edge propagation path of Rivara, *Mesh refinement
processes based on the generalized bisection of simplices*, SIAM J. Numer. Anal. 21, 1984):
the smallest angle of a bisected triangle is then at least half of its parent's, and the
mesh stays conforming - no hanging vertex, closed and consistently oriented.

Nothing moves: a midpoint lies on its edge, so on the input surface. Faces outside
``allowed`` are never split (their ids and vertices stay as they are); a face whose
refinement would have to split one of them is left as it is. Face ``i`` of the result for
``i < m`` is the first piece of input face ``i`` and vertex ``i < n`` is input vertex ``i``
(TetGen's ``-Y`` keeps the input points first, so a mesh of the result keeps them too).

Examples
--------
>>> import numpy as np
>>> from cargen_fe.phantom import sphere
>>> s = sphere(10.0, 2.0)
>>> r = split_long_edges(s, np.full(s.n_points, 1.0), s.face_centroids[:, 2] > 5)
>>> r.surface.is_closed, r.surface.n_faces > s.n_faces
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..surface import Surface
from ..topology import edge_keys, half_edges

__all__ = ["Refined", "split_long_edges"]

#: An edge longer than this multiple of its target is split.
SPLIT = 4.0 / 3.0


@dataclass(frozen=True, eq=False)
class Refined:
    """A surface refined by :func:`split_long_edges`.

    Attributes
    ----------
    surface : Surface
        The input's vertices first, then the midpoints made.
    parent : (m2,) int
        The input face each face lies in (``parent[i] == i`` for ``i < m``).
    splits : int
        Edges split.
    """

    surface: Surface
    parent: np.ndarray
    splits: int


def _edge_table(faces: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
    """Of every edge of a closed edge-manifold mesh: ends ``a -> b`` as they run in face
    ``f1`` (opposite corner ``c``), face ``f2`` (where ``b -> a`` runs, opposite ``d``), and
    the edge of each face corner ``(m, 3)``: edge ``k`` of face ``i`` is ``face_edge[i, k]``."""
    m = len(faces)
    he = half_edges(faces)  # row k * m + i: edge k of face i
    key = edge_keys(he, n)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    if len(ks) % 2 or not np.array_equal(ks[0::2], ks[1::2]):
        raise GeometryError("split_long_edges: the surface is not closed and edge-manifold")
    h0, h1 = order[0::2], order[1::2]
    f1, k1 = h0 % m, h0 // m
    f2, k2 = h1 % m, h1 // m
    edge_of = np.empty(3 * m, dtype=np.int64)
    edge_of[h0] = np.arange(len(h0))
    edge_of[h1] = np.arange(len(h0))
    return (he[h0, 0], he[h0, 1], f1, f2, faces[f1, (k1 + 2) % 3], faces[f2, (k2 + 2) % 3],
            edge_of.reshape(3, m).T)


def _first_per_face(priority: np.ndarray, f1: np.ndarray, f2: np.ndarray, m: int
                    ) -> np.ndarray:
    """(k,) bool: candidate edges that come first (highest priority, ties by index) in both
    of their faces, so that no two chosen edges share a face."""
    k = len(priority)
    rank = np.empty(k, dtype=np.int64)
    rank[np.lexsort((np.arange(k), -priority))] = np.arange(k)
    best = np.full(m, k, dtype=np.int64)
    np.minimum.at(best, f1, rank)
    np.minimum.at(best, f2, rank)
    return (best[f1] == rank) & (best[f2] == rank)


def split_long_edges(surface: Surface, size: np.ndarray, allowed: np.ndarray | None = None,
                     *, max_passes: int = 200) -> Refined:
    """Bisect the edges of the ``allowed`` faces until none is longer than 4/3 of its
    target (see the module docstring).

    Parameters
    ----------
    surface : Surface
        Closed, edge-manifold, consistently oriented (mm).
    size : (n,) float
        Target edge length at each vertex (mm; an edge's target is the mean of its ends',
        a midpoint's target the same; ``inf`` asks for nothing).
    allowed : (m,) bool, optional
        The faces that may be split (default all).
    max_passes : int
        Passes of independent splits (each pass splits at most one edge per face).

    Returns
    -------
    Refined

    Raises
    ------
    GeometryError
        The surface is not closed and edge-manifold, or ``size`` has the wrong length.
    """
    h = np.asarray(size, dtype=np.float64).ravel()
    if h.shape != (surface.n_points,):
        raise GeometryError(f"split_long_edges: size has {h.size} values for "
                            f"{surface.n_points} vertices")
    p = surface.points.copy()
    f = surface.faces.copy()
    ok = (np.ones(surface.n_faces, dtype=bool) if allowed is None
          else np.asarray(allowed, dtype=bool).copy())
    parent = np.arange(surface.n_faces)
    need = np.zeros(surface.n_faces, dtype=bool)
    splits = 0
    for _ in range(max_passes):
        n, m = len(p), len(f)
        a, b, f1, f2, c, d, face_edge = _edge_table(f, n)
        length = np.linalg.norm(p[a] - p[b], axis=1)
        target = 0.5 * (h[a] + h[b])
        # the longest edge of each face (ties by edge index, the same in both faces)
        lf = length[face_edge] + 1e-9 * length[face_edge].max(initial=1.0) * (
            face_edge / max(len(length), 1))
        longest = face_edge[np.arange(m), np.argmax(lf, axis=1)]
        need |= ok & (length[longest] > SPLIT * target[longest])
        if not need.any():
            break
        other = np.where(f1[longest] == np.arange(m), f2[longest], f1[longest])
        free = need & ok[other]
        need &= free  # refining these would split a face that may not be split
        terminal = free & (longest[other] == longest)
        ahead = np.flatnonzero(free & ~terminal)  # refine the face across first
        cand = np.unique(longest[terminal])
        grew = bool(len(ahead)) and not need[other[ahead]].all()
        need[other[ahead]] = True
        if not len(cand):
            if not grew:
                break
            continue
        s = cand[_first_per_face(length[cand], f1[cand], f2[cand], m)]
        mid = n + np.arange(len(s))
        e1, e2 = f1[s], f2[s]
        p = np.vstack([p, 0.5 * (p[a[s]] + p[b[s]])])
        h = np.r_[h, target[s]]
        f[e1] = np.c_[a[s], mid, c[s]]
        f[e2] = np.c_[b[s], mid, d[s]]
        f = np.vstack([f, np.c_[mid, b[s], c[s]], np.c_[mid, a[s], d[s]]])
        ok = np.r_[ok, ok[e1], ok[e2]]
        parent = np.r_[parent, parent[e1], parent[e2]]
        need[e1] = need[e2] = False
        need = np.r_[need, np.zeros(2 * len(s), dtype=bool)]
        splits += len(s)
    return Refined(Surface(p, f, surface.name), parent, splits)
