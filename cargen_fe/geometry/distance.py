"""Point-to-surface distances with a reusable AABB tree (libigl)."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_dilation

from ..surface import Surface

__all__ = ["SurfaceDistance", "WindingNumbers", "within_reach"]


def within_reach(points: np.ndarray, other: np.ndarray, reach: float) -> np.ndarray:
    """Which points may lie within ``reach`` mm of a cloud of other points.

    A cheap prefilter before exact distances: the other points mark the cells of a voxel
    grid (at most 128 cells along the longest side), the marks are dilated by ``reach``, and
    a point is kept when its cell is marked. Every point truly within ``reach`` of one of
    ``other`` is kept (the result is a superset); the cost is linear in the number of
    points, whereas a k-d tree query of far points is slow.

    Parameters
    ----------
    points : (n, 3) float
    other : (m, 3) float
    reach : float
        mm.

    Returns
    -------
    (n,) bool

    Examples
    --------
    >>> import numpy as np
    >>> within_reach(np.array([[0.0, 0, 0], [50, 0, 0]]), np.array([[3.0, 0, 0]]), 5.0)
    array([ True, False])
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    other = np.asarray(other, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(points), dtype=bool)
    if not len(points) or not len(other):
        return out
    near = np.all((other >= points.min(axis=0) - reach) & (other <= points.max(axis=0) + reach),
                  axis=1)
    other = other[near]
    if not len(other):
        return out
    extent = float((other.max(axis=0) - other.min(axis=0)).max()) + 2.0 * reach
    cell = max(reach / 3.0, extent / 128.0, 1e-6)
    lo = other.min(axis=0) - reach - cell
    dims = np.floor((other.max(axis=0) + reach + cell - lo) / cell).astype(np.int64) + 1
    occupied = np.zeros(dims, dtype=bool)
    k = np.floor((other - lo) / cell).astype(np.int64)
    occupied[k[:, 0], k[:, 1], k[:, 2]] = True
    r = int(np.ceil(reach / cell))
    g = np.arange(-r, r + 1)
    offsets = np.stack(np.meshgrid(g, g, g, indexing="ij"))
    closest = np.maximum(np.abs(offsets) - 1, 0) * cell  # nearest approach of two cells
    ball = np.sqrt((closest ** 2).sum(axis=0)) <= reach
    occupied = binary_dilation(occupied, structure=ball)
    q = np.floor((points - lo) / cell).astype(np.int64)
    inside = np.all((q >= 0) & (q < dims), axis=1)
    qi = q[inside]
    out[inside] = occupied[qi[:, 0], qi[:, 1], qi[:, 2]]
    return out


class SurfaceDistance:
    """Unsigned point-to-triangle distances to one surface, the tree built once.

    Parameters
    ----------
    surface : Surface
        The surface distances are measured to.

    Examples
    --------
    >>> import numpy as np
    >>> from cargen_fe.surface import Surface
    >>> s = Surface(np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> float(SurfaceDistance(s)(np.array([[0.2, 0.2, 3.0]]))[0][0])
    3.0
    """

    def __init__(self, surface: Surface) -> None:
        import igl

        self.surface = surface
        self._v = np.ascontiguousarray(surface.points)
        self._f = np.ascontiguousarray(surface.faces)
        self._tree = igl.AABB()
        self._tree.init(self._v, self._f)

    def __call__(self, query: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distances from points to the surface.

        Parameters
        ----------
        query : (q, 3) float

        Returns
        -------
        dist : (q,) float
            Distance in mm.
        face : (q,) int
            Nearest face.
        closest : (q, 3) float
            Nearest point on the surface.
        """
        q = np.ascontiguousarray(query, dtype=np.float64).reshape(-1, 3)
        if len(q) == 0:
            return np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        sq, idx, c = self._tree.squared_distance(self._v, self._f, q)
        return np.sqrt(np.maximum(sq, 0.0)), np.asarray(idx, dtype=np.int64), c


class WindingNumbers:
    """Generalised winding numbers with respect to one surface, the tree built once.

    A point is inside a closed, outward surface where the winding number exceeds 0.5.
    """

    def __init__(self, surface: Surface) -> None:
        import igl

        self._bvh = igl.FastWindingNumberBVH()
        self._bvh.init(np.ascontiguousarray(surface.points),
                       np.ascontiguousarray(surface.faces), 2)

    def __call__(self, query: np.ndarray) -> np.ndarray:
        """(q,) float winding numbers of ``query`` (q, 3)."""
        if len(query) == 0:
            return np.zeros(0)
        q = np.ascontiguousarray(query, dtype=np.float64)
        return np.asarray(self._bvh.winding_number(q))
