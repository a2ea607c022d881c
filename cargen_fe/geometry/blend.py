"""Harmonic / biharmonic interpolation of a scalar over part of a surface, and harmonic
extension with free boundary values."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from ..errors import GeometryError
from ..surface import Surface

__all__ = ["blend", "harmonic_extension", "positive_laplacian"]


def blend(surface: Surface, mask: np.ndarray, known: np.ndarray, values: np.ndarray,
          k: int = 2) -> np.ndarray:
    """Fill a scalar over a region by minimising the k-harmonic energy.

    Parameters
    ----------
    surface : Surface
        The bone surface.
    mask : (m,) bool
        Region faces.
    known : (b,) int
        Vertex ids (into ``surface``) with fixed values; must lie in the region.
    values : (b,) float
        Their values.
    k : int
        1 harmonic, 2 biharmonic (the method's default).

    Returns
    -------
    field : (n,) float
        The interpolated value at every region vertex (``nan`` outside the region).
    """
    import igl

    sub, vid = surface.submesh(np.flatnonzero(mask))
    local = np.full(surface.n_points, -1, dtype=np.int64)
    local[vid] = np.arange(len(vid))
    b = local[np.asarray(known, dtype=np.int64)]
    if np.any(b < 0):
        raise GeometryError("blend: fixed vertices outside the region")
    out = np.full(surface.n_points, np.nan)
    if len(b) == len(vid):
        out[vid[b]] = values
        return out
    try:
        w = igl.harmonic(np.ascontiguousarray(sub.points), np.ascontiguousarray(sub.faces),
                         np.ascontiguousarray(b), np.ascontiguousarray(values, dtype=np.float64)
                         .reshape(-1, 1), int(k))
    except Exception as exc:  # libigl signals singular systems by raising
        raise GeometryError(f"blend: the {k}-harmonic solve failed ({exc})") from None
    w = np.asarray(w).ravel()
    if not np.all(np.isfinite(w)):
        raise GeometryError("blend: the k-harmonic solve gave non-finite values")
    out[vid] = w
    out[vid[b]] = values
    return out


def positive_laplacian(points: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """(n, n) cotangent Laplacian (``D - W``) whose edge weights are kept positive.

    Obtuse triangles, common on segmented bones, give negative cotangent weights, which
    break the maximum principle (a harmonic field could over- or undershoot its boundary
    values). Each weight is raised to at least 1e-3 of the mean absolute weight, so a
    harmonic field stays between its smallest and largest fixed value.

    Parameters
    ----------
    points : (n, 3) float
    faces : (m, 3) int
    """
    n = len(points)
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, o = faces[:, (k + 1) % 3], faces[:, (k + 2) % 3], faces[:, k]
        u = points[i] - points[o]
        v = points[j] - points[o]
        cross = np.linalg.norm(np.cross(u, v), axis=1)
        rows.append(i)
        cols.append(j)
        vals.append(0.5 * np.einsum("ij,ij->i", u, v) / np.maximum(cross, 1e-300))
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    w = sp.coo_matrix((np.r_[v, v], (np.r_[r, c], np.r_[c, r])), shape=(n, n)).tocsr()
    w.sum_duplicates()
    if w.nnz:
        w.data = np.maximum(w.data, 1e-3 * float(np.abs(w.data).mean()))
    return (sp.diags(np.asarray(w.sum(axis=1)).ravel()) - w).tocsr()


def harmonic_extension(surface: Surface, mask: np.ndarray, known: np.ndarray,
                       values: np.ndarray) -> np.ndarray:
    """Extend values from some vertices over a region: harmonic, free at the region's rim.

    Minimises the Dirichlet energy with the ``known`` values fixed and nothing imposed
    elsewhere, so the region's boundary takes natural (zero normal derivative) values: the
    field neither decays toward the rim nor leaves the range of ``values``
    (:func:`positive_laplacian`).

    Parameters
    ----------
    surface : Surface
    mask : (m,) bool
        Region faces.
    known : (b,) int
        Vertex ids (into ``surface``) with fixed values; must lie in the region.
    values : (b,) float

    Returns
    -------
    field : (n,) float
        At every region vertex (``nan`` outside). Parts of the region not connected to any
        known vertex take the mean of ``values``.

    Raises
    ------
    GeometryError
        No known value, or known vertices outside the region.

    Examples
    --------
    >>> from cargen_fe.phantom import hip_phantom
    >>> import numpy as np
    >>> s = hip_phantom(3.0).head
    >>> region = s.face_centroids[:, 2] > 10
    >>> top = np.flatnonzero(s.points[:, 2] > 20)
    >>> f = harmonic_extension(s, region, top, np.full(len(top), 1.5))
    >>> bool(np.allclose(f[np.unique(s.faces[region])], 1.5))
    True
    """
    known = np.asarray(known, dtype=np.int64)
    values = np.asarray(values, dtype=np.float64)
    if not len(known):
        raise GeometryError("harmonic extension: no vertex with a known value")
    sub, vid = surface.submesh(np.flatnonzero(mask))
    local = np.full(surface.n_points, -1, dtype=np.int64)
    local[vid] = np.arange(len(vid))
    b = local[known]
    if np.any(b < 0):
        raise GeometryError("harmonic extension: known vertices outside the region")
    x = np.full(len(vid), float(values.mean()))
    x[b] = values
    free = np.ones(len(vid), dtype=bool)
    free[b] = False
    fi = np.flatnonzero(free)
    if len(fi):
        lap = positive_laplacian(sub.points, sub.faces)
        a = lap[fi][:, fi].tocsc()
        rhs = -(lap[fi][:, b] @ values)
        ncomp, lab = connected_components(lap, directed=False)
        anchored = np.zeros(ncomp, dtype=bool)
        anchored[lab[b]] = True
        lonely = ~anchored[lab[fi]]
        if lonely.any():  # pin free parts without a known value to the mean
            a = (a + sp.diags(lonely.astype(np.float64))).tocsc()
            rhs = rhs + lonely * float(values.mean())
        x[fi] = spsolve(a, rhs)
    if not np.all(np.isfinite(x)):
        raise GeometryError("harmonic extension: the solve gave non-finite values")
    out = np.full(surface.n_points, np.nan)
    out[vid] = x
    return out
