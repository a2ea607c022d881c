"""Triangle shape: interior angles and normals, the one home of these primitives.

Angles are ``atan2(|u x v|, u . v)``: accurate near 0 and 180 degrees, and 0 for a
zero-length edge.

Examples
--------
>>> import numpy as np
>>> pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
>>> triangle_angles(pts, np.array([[0, 1, 2]])).round(6).tolist()
[[90.0, 45.0, 45.0]]
"""

from __future__ import annotations

import numpy as np

__all__ = ["corner_angles", "triangle_angles", "triangle_min_angles", "corner_min_angles",
           "corner_normals"]


def corner_normals(x: np.ndarray) -> np.ndarray:
    """(k, 3) float: the normals of triangles given by their corners (k, 3, 3), not
    normalised (their length is twice the triangle's area; right-hand rule of the corners'
    order)."""
    return np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])


def corner_angles(x: np.ndarray) -> np.ndarray:
    """Interior angles (degrees) of triangles given by their corners.

    Parameters
    ----------
    x : (k, 3, 3) float
        Corner coordinates.

    Returns
    -------
    (k, 3) float
        The angle at each corner.
    """
    x = np.asarray(x, dtype=np.float64)
    out = np.empty((len(x), 3))
    for k in range(3):
        u = x[:, (k + 1) % 3] - x[:, k]
        v = x[:, (k + 2) % 3] - x[:, k]
        out[:, k] = np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=1),
                                          np.einsum("ij,ij->i", u, v)))
    return out


def corner_min_angles(x: np.ndarray) -> np.ndarray:
    """(k,) float: the smallest angle (degrees) of triangles given by corners (k, 3, 3)."""
    if len(x) == 0:
        return np.zeros(0)
    return corner_angles(x).min(axis=1)


def triangle_angles(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Interior angles in degrees.

    Parameters
    ----------
    points : (n, 3) float
    faces : (m, 3) int

    Returns
    -------
    angles : (m, 3) float
        Angle at each corner of each face.
    """
    return corner_angles(np.asarray(points, dtype=np.float64)[np.asarray(faces, dtype=np.int64)])


def triangle_min_angles(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m,) float: smallest interior angle of each triangle in degrees (0 if degenerate)."""
    if len(faces) == 0:
        return np.zeros(0)
    return triangle_angles(points, faces).min(axis=1)
