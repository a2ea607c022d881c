"""Harmonic / biharmonic interpolation of a scalar over part of a surface."""

from __future__ import annotations

import numpy as np

from ..errors import GeometryError
from ..surface import Surface

__all__ = ["blend"]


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
