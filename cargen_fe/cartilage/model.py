"""The cartilage type: a bone-side patch (faces of the bone, never copied or moved), a
thickness per patch vertex and an extrusion direction, from which the articulating and
closed surfaces are derived."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..surface import Surface
from ..topology import boundary_half_edges

__all__ = ["Cartilage"]


@dataclass(frozen=True, eq=False)
class Cartilage:
    """A generated cartilage layer on a bone.

    Parameters
    ----------
    name : str
        The cartilage's name (:attr:`cargen_fe.joints.Side.cartilage`) or the gap layer's.
    bone : Surface
        The cleaned primary bone (the cartilage's base lies exactly on it).
    footprint : (f,) int
        Footprint: indices into ``bone.faces`` covered by the cartilage.
    vertices : (p,) int
        Sorted bone vertex ids of the footprint.
    normals : (p, 3) float
        Unit extrusion directions (outward from the bone).
    thickness : (p,) float
        Thickness in mm along ``normals`` (the rim has ``rim_thickness``).
    extruded : (p,) bool
        True where the thickness came from the bone-to-bone distance, False where blended.
    params : object
        The parameters used (a frozen dataclass).
    """

    name: str
    bone: Surface
    footprint: np.ndarray
    vertices: np.ndarray
    normals: np.ndarray
    thickness: np.ndarray
    extruded: np.ndarray
    params: Any = None
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for k in ("footprint", "vertices", "normals", "thickness", "extruded"):
            a = np.array(getattr(self, k))
            a.flags.writeable = False
            object.__setattr__(self, k, a)
        p = len(self.vertices)
        if self.normals.shape != (p, 3) or self.thickness.shape != (p,):
            raise ValueError(f"{self.name} cartilage: normals/thickness must match the "
                             f"{p} footprint vertices")

    # ----------------------------------------------------------------- patch
    @cached_property
    def faces(self) -> np.ndarray:
        """(f, 3) int: footprint triangles in local vertex ids (bone orientation)."""
        f = self.bone.faces[self.footprint]
        return np.searchsorted(self.vertices, f)

    @cached_property
    def base_points(self) -> np.ndarray:
        """(p, 3) float: the bone's own vertices under the cartilage."""
        return self.bone.points[self.vertices]

    @cached_property
    def top_points(self) -> np.ndarray:
        """(p, 3) float: articulating-surface vertices."""
        return self.base_points + self.thickness[:, None] * self.normals

    @cached_property
    def rim_edges(self) -> np.ndarray:
        """(r, 2) int: directed boundary edges of the patch (local ids, face orientation)."""
        return boundary_half_edges(self.faces, len(self.vertices))

    @cached_property
    def rim_vertices(self) -> np.ndarray:
        """(r,) int: local ids of patch boundary vertices."""
        return np.unique(self.rim_edges)

    # ----------------------------------------------------------------- surfaces
    @cached_property
    def base_surface(self) -> Surface:
        """Bone-side surface, normals flipped (pointing into the bone, out of the cartilage)."""
        return Surface(self.base_points, self.faces[:, ::-1], f"{self.name} base")

    @cached_property
    def top_surface(self) -> Surface:
        """Articulating surface, normals pointing away from the bone."""
        return Surface(self.top_points, self.faces, f"{self.name} top")

    @cached_property
    def closed_surface(self) -> Surface:
        """Closed cartilage surface: base (flipped) + top + rim wall, outward oriented.

        Vertex ``i`` is base vertex ``i`` for ``i < p`` and top vertex ``i - p`` otherwise.
        """
        p = len(self.vertices)
        f = self.faces
        a, b = self.rim_edges[:, 0], self.rim_edges[:, 1]
        wall = np.vstack([np.c_[a, b, b + p], np.c_[a, b + p, a + p]])
        faces = np.vstack([f[:, ::-1], f + p, wall])
        return Surface(np.vstack([self.base_points, self.top_points]), faces,
                       f"{self.name} cartilage")

    def with_thickness(self, thickness: np.ndarray, **info: Any) -> Cartilage:
        """A copy with new thickness (the bone and footprint unchanged)."""
        new_info = {**self.info, **info}
        return Cartilage(self.name, self.bone, self.footprint, self.vertices, self.normals,
                         np.asarray(thickness, dtype=np.float64), self.extruded, self.params,
                         new_info)

    def __repr__(self) -> str:
        return (f"Cartilage({self.name!r}, faces={len(self.footprint)}, "
                f"vertices={len(self.vertices)}, max_thickness={self.thickness.max():.3f} mm)")
