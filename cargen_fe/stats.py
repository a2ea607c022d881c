"""Weighted quantiles: statistics that do not depend on how finely a field is sampled.

A percentile over elements or faces counts every element once, so where a mesh is finer its
values count more: the 95th-percentile von Mises stress of a graded cartilage mesh would move
with the element sizes, not with the stress. Weighted by each element's volume (or each
face's area) the quantile is one of the field over the body (surface) and converges with the
mesh. Used by the cartilage measures (thickness percentiles over the footprint area), the
joint space (gap quantiles over the facing area) and the results summary (von Mises over the
cartilage volume, contact pressure over the area in contact).

Examples
--------
>>> import numpy as np
>>> float(weighted_quantile(np.array([1.0, 2.0, 3.0]), np.array([1.0, 1.0, 2.0]), 0.5))
2.3333333333333335
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["weighted_quantile"]


def weighted_quantile(x: np.ndarray, w: np.ndarray,
                      q: float | Sequence[float] | np.ndarray) -> np.ndarray:
    """Quantiles of ``x`` with weights ``w`` (midpoint rule).

    Each value stands for its weight's share of the total, centred on it: the sorted values
    sit at the cumulative weight fractions ``(W_i - w_i / 2) / W``, and a quantile is
    interpolated linearly between them (clamped to the smallest and largest value outside
    them). With equal weights the ``q`` quantile of ``n`` values lies at rank ``q n - 1/2``.

    Parameters
    ----------
    x : (k,) float
        Values (k >= 1).
    w : (k,) float
        Non-negative weights, not all zero (element volumes, face areas).
    q : float or sequence of float or (m,) float
        Quantiles as fractions in [0, 1].

    Returns
    -------
    float64 array
        Shape of ``q`` (0-d for a scalar ``q``).

    Raises
    ------
    ValueError
        On shapes that differ, no values, negative weights or a zero total weight.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    w = np.asarray(w, dtype=np.float64).ravel()
    if x.shape != w.shape or x.size == 0:
        raise ValueError(f"weighted_quantile: {x.size} values and {w.size} weights "
                         "(need the same number, at least one)")
    if np.any(w < 0) or not w.sum() > 0:
        raise ValueError("weighted_quantile: weights must be non-negative with a positive sum")
    o = np.argsort(x)
    wo = w[o]
    cw = np.cumsum(wo)
    cw = (cw - 0.5 * wo) / cw[-1]
    return np.asarray(np.interp(q, cw, x[o]), dtype=np.float64)
