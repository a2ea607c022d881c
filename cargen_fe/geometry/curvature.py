"""Principal curvatures by local quadric fitting over a neighbourhood given in millimetres.

The research code uses libigl's ``principal_curvature`` with a neighbourhood of N rings,
whose width in mm depends on the mesh resolution. Here the neighbourhood is a ball of
``radius`` mm: the surface is sampled on a grid of spacing ``radius / samples_per_radius``
(so the cost does not grow with the neighbourhood), and for every vertex a quadric
``w = a u^2 + b uv + c v^2 + d u + e v + f`` is fitted by least squares to the nearest
samples within the ball whose normals agree with the vertex normal (so the far side of a
thin neck is not mixed in). Sign convention: a sphere with outward normals has positive
curvature ``1/R``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..surface import Surface

__all__ = ["principal_curvatures", "curvature_measure", "CURVATURE_MEASURES"]

CURVATURE_MEASURES = ("mean", "gaussian", "max", "min")


def _grid_sample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of one point per grid cell of size ``spacing`` (the one nearest the centre)."""
    key = np.floor(points / spacing).astype(np.int64)
    key -= key.min(axis=0)
    dims = key.max(axis=0) + 1
    flat = (key[:, 0] * dims[1] + key[:, 1]) * dims[2] + key[:, 2]
    centre = (key + 0.5) * spacing + np.floor(points.min(axis=0) / spacing) * spacing
    d = np.linalg.norm(points - centre, axis=1)
    order = np.lexsort((d, flat))
    first = np.r_[True, flat[order][1:] != flat[order][:-1]]
    return np.sort(order[first])


def _smooth_normals(surface: Surface, iterations: int = 2) -> np.ndarray:
    n = surface.vertex_normals.copy()
    adj = surface.vertex_adjacency.copy()
    adj.data[:] = 1.0
    for _ in range(iterations):
        n = n + adj @ n
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return n


def principal_curvatures(surface: Surface, radius: float, *, vertices: np.ndarray | None = None,
                         samples_per_radius: float = 6.0, max_neighbours: int = 96,
                         chunk: int = 8192, at_samples: bool = True,
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Principal curvatures (1/mm) at vertices.

    Parameters
    ----------
    surface : Surface
        Closed, outward-oriented surface in mm.
    radius : float
        Neighbourhood radius in mm.
    vertices : (q,) int, optional
        Vertices to evaluate (default: all).
    samples_per_radius : float
        Sampling density of the fit: the sample spacing is ``radius / samples_per_radius``
        (never finer than the mesh itself).
    max_neighbours : int
        Samples used per fit at most (the nearest ones within the ball).
    at_samples : bool
        Fit at the sample points only and interpolate to the vertices (inverse-distance
        weights of the 4 nearest samples). The fit is smooth at the scale of ``radius``, so
        this loses little and is an order of magnitude faster on fine meshes.

    Returns
    -------
    k1, k2 : (q,) float
        Largest and smallest principal curvature, ``k1 >= k2``.
    """
    pts = surface.points
    nrm = _smooth_normals(surface)
    q_all = np.arange(surface.n_points) if vertices is None else np.asarray(vertices)
    spacing = max(radius / samples_per_radius, 0.5 * surface.mean_edge_length)
    samp = _grid_sample(pts, spacing)
    sp_pts = pts[samp]
    sp_nrm = nrm[samp]
    tree = cKDTree(sp_pts)
    if at_samples:
        # fit at the samples near the requested vertices, then interpolate
        dq, _ = tree.query(pts[q_all], k=1)
        near_s = np.unique(tree.query(pts[q_all], k=4)[1].ravel())
        k1s, k2s = _fit(pts, nrm, samp[near_s], sp_pts, sp_nrm, tree, radius,
                        max_neighbours, chunk)
        st = cKDTree(sp_pts[near_s])
        d, j = st.query(pts[q_all], k=min(4, len(near_s)))
        if d.ndim == 1:
            d, j = d[:, None], j[:, None]
        w = 1.0 / np.maximum(d, 1e-6) ** 2
        w /= w.sum(axis=1, keepdims=True)
        return (w * k1s[j]).sum(axis=1), (w * k2s[j]).sum(axis=1)
    return _fit(pts, nrm, q_all, sp_pts, sp_nrm, tree, radius, max_neighbours, chunk)


def _fit(pts: np.ndarray, nrm: np.ndarray, q_idx: np.ndarray, sp_pts: np.ndarray,
         sp_nrm: np.ndarray, tree: cKDTree, radius: float, max_neighbours: int, chunk: int,
         ) -> tuple[np.ndarray, np.ndarray]:
    samp_n = len(sp_pts)
    k = int(min(max_neighbours, samp_n))
    k1 = np.zeros(len(q_idx))
    k2 = np.zeros(len(q_idx))
    for s in range(0, len(q_idx), chunk):
        qi = q_idx[s:s + chunk]
        x = pts[qi]
        nx = nrm[qi]
        dist, nb = tree.query(x, k=k, distance_upper_bound=radius)
        if k == 1:
            dist, nb = dist[:, None], nb[:, None]
        valid = np.isfinite(dist)
        nb = np.where(valid, nb, 0)
        valid &= np.einsum("qkj,qj->qk", sp_nrm[nb], nx) > 0.3
        # local frame
        helper = np.where(np.abs(nx[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
        t1 = np.cross(nx, helper)
        t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
        t2 = np.cross(nx, t1)
        r = sp_pts[nb] - x[:, None, :]
        u = np.einsum("qkj,qj->qk", r, t1)
        v = np.einsum("qkj,qj->qk", r, t2)
        w = np.einsum("qkj,qj->qk", r, nx)
        a = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=-1)
        wt = valid.astype(np.float64)
        ata = np.einsum("qki,qkj,qk->qij", a, a, wt)
        atb = np.einsum("qki,qk,qk->qi", a, w, wt)
        ata += np.eye(6)[None] * 1e-9 * (radius ** 4)
        coef = np.linalg.solve(ata, atb[..., None])[..., 0]
        ca, cb, cc, cd, ce = (coef[:, i] for i in range(5))
        e_ = 1 + cd * cd
        f_ = cd * ce
        g_ = 1 + ce * ce
        root = np.sqrt(1 + cd * cd + ce * ce)
        l_ = 2 * ca / root
        m_ = cb / root
        n_ = 2 * cc / root
        den = e_ * g_ - f_ * f_
        h = -(e_ * n_ - 2 * f_ * m_ + g_ * l_) / (2 * den)  # sphere, outward normal: +1/R
        kg = (l_ * n_ - m_ * m_) / den
        disc = np.sqrt(np.maximum(h * h - kg, 0.0))
        few = valid.sum(axis=1) < 8
        h[few] = 0.0
        disc[few] = 0.0
        k1[s:s + chunk] = h + disc
        k2[s:s + chunk] = h - disc
    return k1, k2


def curvature_measure(k1: np.ndarray, k2: np.ndarray, measure: str = "mean") -> np.ndarray:
    """Combine principal curvatures: ``mean`` (k1+k2)/2, ``gaussian`` k1*k2, ``max``, ``min``."""
    if measure == "mean":
        return 0.5 * (k1 + k2)
    if measure == "gaussian":
        return k1 * k2
    if measure == "max":
        return k1
    if measure == "min":
        return k2
    raise ValueError(f"unknown curvature measure {measure!r}; use one of {CURVATURE_MEASURES}")
