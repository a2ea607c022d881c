"""Point-to-surface distances with a reusable AABB tree (libigl)."""

from __future__ import annotations

import numpy as np

from ..surface import Surface

__all__ = ["SurfaceDistance", "WindingNumbers"]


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
