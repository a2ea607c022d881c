"""An anatomical frame of a bone, in the scan's coordinates.

A :class:`Frame` has an origin and three unit axes named by anatomy: ``lateral``,
``anterior``, ``superior`` (x, y, z). On a left bone these three make a left-handed triple:
that is how published load data given for a right bone (Bergmann et al. 2016: "presented for
the right side for all subjects; left sides were mirrored") apply unchanged to either side -
the components are taken along the anatomical directions.

Examples
--------
>>> import numpy as np
>>> f = Frame("humerus", np.zeros(3), np.eye(3), method="test")
>>> f.to_scan([0.0, 0.0, -1.0]).tolist()
[0.0, 0.0, -1.0]
>>> f.side
'right'
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import GeometryError
from ..geometry.fitting import unit
from ..geometry.sphere import fit_sphere
from ..records import Record
from ..surface import Surface

__all__ = ["Frame", "AXES", "axis_angles", "socket_opening", "area_centroid", "principal_axis"]

#: The frame's axes in order (x, y, z).
AXES = ("lateral", "anterior", "superior")

_SCAN = ("x", "y", "z")


def axis_angles(axes: np.ndarray) -> list[dict[str, Any]]:
    """For each row of ``axes``: the nearest scan axis (with its sign) and the angle to it.

    Parameters
    ----------
    axes : (3, 3) float
        Unit axes as rows, in scan coordinates.

    Returns
    -------
    list of dict
        ``{"axis": "lateral", "scan_axis": "-x", "angle_deg": 8.4}`` per row.
    """
    out = []
    for name, v in zip(AXES, np.asarray(axes, dtype=np.float64), strict=True):
        i = int(np.argmax(np.abs(v)))
        sign = "+" if v[i] > 0 else "-"
        ang = float(np.degrees(np.arccos(np.clip(abs(v[i]), -1.0, 1.0))))
        out.append({"axis": name, "scan_axis": f"{sign}{_SCAN[i]}", "angle_deg": ang})
    return out


@dataclass(frozen=True)
class Frame(Record):
    """A bone's anatomical frame.

    Attributes
    ----------
    bone : str
        The bone's name (:attr:`cargen_fe.joints.Side.bone`).
    origin : (3,) float
        mm, scan coordinates (the head's or the socket's centre).
    axes : (3, 3) float
        Rows: the unit ``lateral``, ``anterior`` and ``superior`` axes in scan coordinates
        (orthonormal; determinant +1 for a right bone in a right-handed scan, -1 for a left).
    method : str
        How the frame was found, in a sentence (the shape features or the landmarks).
    landmarks : tuple of str
        The landmark labels used (empty for a frame from the shape).
    details : dict
        The measured quantities behind the frame (fit radii and residuals, shaft length,
        angles), JSON-able.
    """

    bone: str
    origin: np.ndarray
    axes: np.ndarray
    method: str
    landmarks: tuple[str, ...] = ()
    details: dict[str, Any] = field(default_factory=dict)

    JSON_EXTRA = ("side", "scan_angles")

    def __post_init__(self) -> None:
        o = np.asarray(self.origin, dtype=np.float64).reshape(3)
        a = np.asarray(self.axes, dtype=np.float64).reshape(3, 3)
        if not np.allclose(a @ a.T, np.eye(3), atol=1e-6):
            raise GeometryError(f"{self.bone} frame: the axes are not orthonormal")
        object.__setattr__(self, "origin", o)
        object.__setattr__(self, "axes", a)

    @property
    def side(self) -> str:
        """``right`` or ``left``: the handedness of (lateral, anterior, superior) in a
        right-handed scan (a left bone gives a left-handed triple)."""
        return "right" if np.linalg.det(self.axes) > 0 else "left"

    @property
    def scan_angles(self) -> list[dict[str, Any]]:
        """Each axis's nearest scan axis and the angle to it (:func:`axis_angles`)."""
        return axis_angles(self.axes)

    @property
    def max_scan_angle(self) -> float:
        """The largest angle (degrees) between an axis and its nearest scan axis."""
        return max(a["angle_deg"] for a in self.scan_angles)

    def to_scan(self, vector: Any) -> np.ndarray:
        """A vector given by its (lateral, anterior, superior) components, in scan
        coordinates.

        Parameters
        ----------
        vector : (3,) float

        Returns
        -------
        (3,) float
        """
        return np.asarray(vector, dtype=np.float64) @ self.axes

    def from_scan(self, vector: Any) -> np.ndarray:
        """A scan-coordinate vector's (lateral, anterior, superior) components."""
        return self.axes @ np.asarray(vector, dtype=np.float64)

    def angle_to(self, other: Frame) -> float:
        """The largest angle (degrees) between corresponding axes of two frames."""
        cos = np.clip(np.einsum("ij,ij->i", self.axes, other.axes), -1.0, 1.0)
        return float(np.degrees(np.arccos(cos)).max())


def socket_opening(socket_points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The socket's centre, unit opening direction, radius and fit residual.

    Parameters
    ----------
    socket_points : (n, 3) float
        Points on the socket (its cartilage footprint's vertices).

    Returns
    -------
    centre : (3,) float
    opening : (3,) float
        From the points' centroid through the centre (out of the socket).
    radius, sigma : float
        The fitted sphere's radius and the robust spread of its residuals (mm).
    """
    fit = fit_sphere(socket_points)
    opening = unit(fit.centre - np.asarray(socket_points, dtype=np.float64).mean(axis=0))
    return fit.centre, opening, fit.radius, fit.sigma


def area_centroid(bone: Surface) -> np.ndarray:
    """(3,) float: the centroid of the bone's surface (its faces' centroids weighted by
    area)."""
    a = bone.face_areas
    return (bone.face_centroids * a[:, None]).sum(axis=0) / a.sum()


def principal_axis(bone: Surface, towards: np.ndarray) -> np.ndarray:
    """The bone's longest principal axis (area-weighted over its faces), turned so that it
    points from the bone's centroid towards ``towards`` (the head's centre).

    Returns
    -------
    (3,) float
        A unit vector.
    """
    cen, area = bone.face_centroids, bone.face_areas
    mean = area_centroid(bone)
    x = cen - mean
    _, vecs = np.linalg.eigh((x * area[:, None]).T @ x)
    axis = vecs[:, -1]
    return axis if (np.asarray(towards) - mean) @ axis > 0 else -axis
