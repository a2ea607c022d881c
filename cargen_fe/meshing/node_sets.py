"""The boundary node sets of a bone: which nodes a model holds or drives.

The rule for each bone comes from its joint's preset (:class:`cargen_fe.joints.Side`
``support``), so the FE result depends on it only through these documented choices:

``shaft_end`` (:func:`shaft_end_nodes`)
    The bone's long axis is the first principal axis of its surface (area-weighted PCA of
    the face centroids). Its two ends are the extreme projections; the *far* end is the one
    on the other side of the centroid from the cartilage footprint (the distal cut of a
    scan of a long bone's proximal end, opposite the head). Every node (surface and
    interior) within ``depth`` mm of that end along the axis is in the set: the cut face
    and a thin slab behind it, as in the paper's distal fixation of the head's bone in x, y,
    z.
``against_load`` (:func:`against_direction_nodes`)
    The nodes farthest from the joint *against* a direction ``d`` (the direction the bone is
    pushed toward the joint): every node whose height ``(x - c)·(-d)`` above the footprint
    centroid ``c`` is within ``depth`` mm of the maximum - a slab at the far end of a socket
    bone pushed onto the head.
``far_side`` (:func:`far_side_nodes`)
    The slab farthest from the joint along the line from the footprint centroid through the
    bone's centroid: the medial body of a scapula, far from the glenoid.

Examples
--------
>>> import numpy as np
>>> pts = np.c_[np.zeros(11), np.zeros(11), np.arange(11.0)]
>>> shaft_end_nodes(pts, np.array([0.0, 0, 10]), depth=2.5).tolist()
[0, 1, 2]
"""

from __future__ import annotations

import numpy as np

from ..surface import Surface

__all__ = ["long_axis", "footprint_centroid", "shaft_end_nodes", "against_direction_nodes",
           "far_side_nodes", "support_nodes"]


def long_axis(points: np.ndarray, faces: np.ndarray | None = None) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """Centroid and unit first principal axis of a point cloud (area-weighted if faces).

    Returns
    -------
    center : (3,) float
    axis : (3,) float
    """
    p = np.asarray(points, dtype=np.float64)
    if faces is not None and len(faces):
        f = np.asarray(faces, dtype=np.int64)
        x = p[f].mean(axis=1)
        w = 0.5 * np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]),
                                 axis=1)
    else:
        x, w = p, np.ones(len(p))
    w = w / w.sum()
    center = (w[:, None] * x).sum(axis=0)
    y = x - center
    cov = (w[:, None] * y).T @ y
    vals, vecs = np.linalg.eigh(cov)
    return center, vecs[:, np.argmax(vals)]


def footprint_centroid(surface: Surface, footprint: np.ndarray) -> np.ndarray:
    """(3,) float: area-weighted centroid of the footprint faces."""
    fp = np.asarray(footprint, dtype=np.int64)
    a = surface.face_areas[fp]
    return (a[:, None] * surface.face_centroids[fp]).sum(axis=0) / max(a.sum(), 1e-300)


def shaft_end_nodes(points: np.ndarray, footprint_center: np.ndarray, depth: float = 5.0, *,
                    axis: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Nodes within ``depth`` mm of the bone's far end along its long axis.

    Parameters
    ----------
    points : (n, 3) float
        The Part's nodes.
    footprint_center : (3,) float
        Centroid of the cartilage footprint.
    depth : float
        Slab thickness in mm.
    axis : (center, unit axis), optional
        Defaults to :func:`long_axis` of ``points``; pass the surface's (area-weighted)
        axis for a result independent of the interior node density.

    Returns
    -------
    (q,) int
    """
    p = np.asarray(points, dtype=np.float64)
    center, ax = axis if axis is not None else long_axis(p)
    s = (p - center) @ ax
    s_fp = float((np.asarray(footprint_center) - center) @ ax)
    if s_fp >= 0:
        return np.flatnonzero(s <= s.min() + depth)
    return np.flatnonzero(s >= s.max() - depth)


def against_direction_nodes(points: np.ndarray, footprint_center: np.ndarray,
                            direction: np.ndarray | tuple[float, float, float] = (0.0, 0.0, -1.0),
                            depth: float = 5.0) -> np.ndarray:
    """Nodes farthest from the joint against ``direction`` (the push toward the joint).

    Parameters
    ----------
    points : (n, 3) float
    footprint_center : (3,) float
    direction : (3,) float
        Direction the bone is pushed toward the joint.
    depth : float
        Slab thickness in mm.

    Returns
    -------
    (q,) int
    """
    p = np.asarray(points, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    n = np.linalg.norm(d)
    if not n > 0:
        raise ValueError("direction must be a non-zero vector")
    h = (p - np.asarray(footprint_center, dtype=np.float64)) @ (-d / n)
    return np.flatnonzero(h >= h.max() - depth)


def far_side_nodes(points: np.ndarray, footprint_center: np.ndarray, depth: float = 5.0, *,
                   center: np.ndarray | None = None) -> np.ndarray:
    """Nodes farthest from the joint along the line from the footprint centroid through the
    bone's centroid ``center`` (default: the mean node).

    Returns
    -------
    (q,) int
    """
    p = np.asarray(points, dtype=np.float64)
    c = p.mean(axis=0) if center is None else np.asarray(center, dtype=np.float64)
    return against_direction_nodes(p, footprint_center, np.asarray(footprint_center) - c,
                                   depth)


def support_nodes(rule: str, points: np.ndarray, footprint_center: np.ndarray, depth: float,
                  *, axis: tuple[np.ndarray, np.ndarray] | None = None,
                  direction: np.ndarray | None = None) -> np.ndarray:
    """The node set a support rule (:data:`cargen_fe.joints.SUPPORTS`) chooses.

    Parameters
    ----------
    rule : {"shaft_end", "far_side", "against_load"}
    points : (n, 3) float
    footprint_center : (3,) float
    depth : float
    axis : (center, unit axis), optional
        The surface's long axis (``shaft_end``) and centroid (``far_side``).
    direction : (3,) float, optional
        The push toward the joint (``against_load``).
    """
    if rule == "shaft_end":
        return shaft_end_nodes(points, footprint_center, depth, axis=axis)
    if rule == "far_side":
        return far_side_nodes(points, footprint_center, depth,
                              center=None if axis is None else axis[0])
    if rule == "against_load":
        if direction is None:
            raise ValueError("the against_load rule needs a direction")
        return against_direction_nodes(points, footprint_center, direction, depth)
    raise ValueError(f"unknown support rule {rule!r}")
