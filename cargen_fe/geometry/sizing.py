"""Size fields on a surface: target edge lengths (mm) per vertex for remeshing.

Three limits a surface mesh must respect to stay faithful, and the smoothing that keeps a
size field meshable:

* :func:`curvature_size` -- the chord error of an edge of length ``h`` on a surface of
  curvature ``k`` is about ``h^2 k / 6`` for a triangle, so ``h <= sqrt(6 chord / k)``
  (principal curvatures fitted over a ball in mm, so segmentation noise does not count);
* :func:`wall_thickness` -- thin walls (an iliac wing, a cortical shell) need triangles no
  larger than the wall is thick, or the two sides of the wall meet;
* :func:`limit_gradation` -- the size may grow by at most ``rate`` mm per mm along the
  surface (a multi-source Dijkstra), so neighbouring triangles differ little in size.

:func:`local_edge_length` is the size a mesh has now: the mean edge at each vertex.

Examples
--------
>>> import numpy as np
>>> from cargen_fe.phantom import revolve
>>> s = revolve(np.array([[0.0, 10], [10, 10], [10, -10], [0, -10]]), 2.0)
>>> h = np.full(s.n_points, 5.0)
>>> h[0] = 1.0
>>> g = limit_gradation(s, h, 0.25)
>>> bool(g[0] == 1.0 and g.max() <= 5.0 and g.min() == 1.0)
True
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from ..surface import Surface
from .curvature import principal_curvatures

__all__ = ["limit_gradation", "curvature_size", "wall_thickness", "local_edge_length"]


def local_edge_length(surface: Surface) -> np.ndarray:
    """(n,) float: the mean length of the edges at each vertex (mm)."""
    e, ln = surface.edges, surface.edge_lengths
    n = surface.n_points
    ends = np.r_[e[:, 0], e[:, 1]]
    tot = np.bincount(ends, weights=np.r_[ln, ln], minlength=n)
    cnt = np.bincount(ends, minlength=n)
    return tot / np.maximum(cnt, 1)


def limit_gradation(surface: Surface, size: np.ndarray, rate: float) -> np.ndarray:
    """The largest field ``<= size`` that grows by at most ``rate`` per mm along the edges.

    ``out[i] = min_j (size[j] + rate * d_ij)`` with ``d_ij`` the shortest path along the
    surface edges: one Dijkstra from a virtual source joined to every vertex ``j`` by an
    edge of length ``size[j]``.

    Parameters
    ----------
    surface : Surface
    size : (n,) float
        Target edge length per vertex (mm).
    rate : float
        Allowed growth (mm of size per mm of distance), > 0.

    Returns
    -------
    (n,) float
    """
    h = np.asarray(size, dtype=np.float64)
    n = surface.n_points
    e = surface.edges
    w = rate * surface.edge_lengths
    i = np.r_[e[:, 0], e[:, 1], np.full(n, n)]
    j = np.r_[e[:, 1], e[:, 0], np.arange(n)]
    g = sp.csr_matrix((np.r_[w, w, h], (i, j)), shape=(n + 1, n + 1))
    out = dijkstra(g, directed=True, indices=n)[:n]
    return np.minimum(np.asarray(out, dtype=np.float64), h)


def curvature_size(surface: Surface, chord: float, radius: float = 2.5) -> np.ndarray:
    """(n,) float: the edge length whose chord error is ``chord`` mm at each vertex.

    Parameters
    ----------
    surface : Surface
    chord : float
        Allowed distance between a triangle and the curved surface (mm).
    radius : float
        Neighbourhood of the curvature fit (mm); features smaller than this are noise.
    """
    k1, k2 = principal_curvatures(surface, radius)
    kappa = np.maximum(np.abs(k1), np.abs(k2))
    kappa = np.where(np.isfinite(kappa), kappa, 0.0)
    return np.sqrt(6.0 * chord / np.maximum(kappa, 1e-12))


def wall_thickness(surface: Surface, rays: int = 7, cone: float = 20.0,
                   max_distance: float = 100.0, vertices: np.ndarray | None = None
                   ) -> np.ndarray:
    """(n,) float: local wall thickness (mm) at each vertex, a shape-diameter estimate.

    From every vertex ``rays`` rays are cast into the solid (against the vertex normal, and
    around it in a cone of half-angle ``cone`` degrees); the thickness is the median
    distance to the first surface they hit (``max_distance`` when none hits). With
    ``vertices`` ((k,) int) only those are measured and (k,) values returned.
    """
    import igl

    v = np.ascontiguousarray(surface.points)
    f = np.ascontiguousarray(surface.faces)
    tree = igl.AABB()
    tree.init(v, f)
    idx = (np.arange(surface.n_points) if vertices is None
           else np.asarray(vertices, dtype=np.int64).ravel())
    q, nrm = v[idx], surface.vertex_normals[idx]
    helper = np.where(np.abs(nrm[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(nrm, helper)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    w = np.cross(nrm, u)
    c, s = np.cos(np.radians(cone)), np.sin(np.radians(cone))
    dirs = [-nrm] + [-(c * nrm + s * (np.cos(a) * u + np.sin(a) * w))
                     for a in np.linspace(0.0, 2 * np.pi, max(rays - 1, 0), endpoint=False)]
    lift = 1e-4 * float(np.median(surface.edge_lengths))
    hits = np.full((len(dirs), len(q)), np.nan)
    for k, d in enumerate(dirs):
        d = np.ascontiguousarray(d)
        face, t, _ = tree.intersect_ray_first(v, f, np.ascontiguousarray(q + lift * d), d,
                                              max_distance)
        hit = np.asarray(face) >= 0
        hits[k, hit] = np.asarray(t)[hit]
    any_hit = np.isfinite(hits).any(axis=0)
    out = np.full(len(q), float(max_distance))
    out[any_hit] = np.nanmedian(hits[:, any_hit], axis=0)
    return out
