"""The volumetric part type: one named mesh with its material role, surfaces and node sets."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .surface import check_faces, check_points
from .topology import CELL_NODES, SUPPORTED_CELL_TYPES

__all__ = ["Part", "HIP_PARTS", "HIP_ROLES", "HIP_PART_OF", "FEMUR_BONE", "FEMUR_CART",
           "PELVIS_CART", "PELVIS_BONE", "SI_CART", "SACRUM_BONE", "SI_PARTS", "PRIMARY_BONE",
           "SECONDARY_BONE", "GAP_CART"]

# The parts of a hip model (the one place their names are spelled): FEBio domain names.
FEMUR_BONE = "femur_bone"
FEMUR_CART = "femur_cart"
PELVIS_CART = "pelvis_cart"
PELVIS_BONE = "pelvis_bone"
#: The four parts of a hip model, in the order they are meshed and written.
HIP_PARTS = (FEMUR_BONE, FEMUR_CART, PELVIS_CART, PELVIS_BONE)
#: The material role of each hip part.
HIP_ROLES = {FEMUR_BONE: "bone", FEMUR_CART: "cartilage", PELVIS_CART: "cartilage",
             PELVIS_BONE: "bone"}
#: The part made of each bone and each cartilage.
HIP_PART_OF = {"femur": FEMUR_BONE, "femoral": FEMUR_CART, "acetabular": PELVIS_CART,
               "pelvis": PELVIS_BONE}

# The gap joints' parts (issue 9): the sacroiliac layer and the sacrum added to a hip model,
# and the three parts of a gap joint meshed on its own.
SI_CART = "si_cart"
SACRUM_BONE = "sacrum_bone"
#: The parts a hip model with the sacrum adds, in the order they are written.
SI_PARTS = (SI_CART, SACRUM_BONE)
PRIMARY_BONE = "primary_bone"
SECONDARY_BONE = "secondary_bone"
#: The layer part of each gap joint.
GAP_CART = {"sacroiliac": SI_CART, "pubic": "pubic_cart"}


@dataclass(frozen=True, eq=False)
class Part:
    """A volumetric mesh of one body (a bone or a cartilage), ready for FEBio.

    Parameters
    ----------
    name : str
        Part name, used as the FEBio domain name (for example ``"femur_bone"``).
    role : {"bone", "cartilage"}
        Material role; the scenario maps roles to materials.
    points : (n, 3) float
        Node coordinates in mm.
    cells : (k, c) int
        0-based connectivity, ``c`` = 4 (tet4), 6 (penta6) or 8 (hex8), positively oriented
        (FEBio's node order).
    cell_type : str
        ``"tet4"``, ``"penta6"`` or ``"hex8"``.
    surfaces : mapping of str to (m, 3) int
        Named triangle surfaces, node indices into ``points``, normals pointing out of this
        part (for example ``"base"`` bone side, ``"top"`` articulating, ``"footprint"``).
    node_sets : mapping of str to (q,) int
        Named node sets (for example ``"fixed"``, ``"load"``).
    """

    name: str
    role: str
    points: np.ndarray
    cells: np.ndarray
    cell_type: str = "tet4"
    surfaces: Mapping[str, np.ndarray] = field(default_factory=dict)
    node_sets: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.cell_type not in SUPPORTED_CELL_TYPES:
            raise ValueError(f"part {self.name}: unknown cell type {self.cell_type!r}")
        pts = check_points(self.points, f"part {self.name}: points")
        cells = check_faces(self.cells, len(pts), f"part {self.name}: cells",
                            width=CELL_NODES[self.cell_type])
        surfs = {k: check_faces(v, len(pts), f"part {self.name}: surface {k}")
                 for k, v in self.surfaces.items()}
        nsets = {}
        for k, v in self.node_sets.items():
            arr = np.ascontiguousarray(v, dtype=np.int64).ravel()
            if arr.size and (arr.min() < 0 or arr.max() >= len(pts)):
                raise ValueError(
                    f"part {self.name}: node set {k} has ids outside 0..{len(pts) - 1}")
            nsets[k] = arr
        for a in (pts, cells, *surfs.values(), *nsets.values()):
            a.flags.writeable = False
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "cells", cells)
        object.__setattr__(self, "surfaces", MappingProxyType(surfs))
        object.__setattr__(self, "node_sets", MappingProxyType(nsets))

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.cells.shape[0])

    def __repr__(self) -> str:
        return (f"Part(name={self.name!r}, role={self.role!r}, n_points={self.n_points}, "
                f"n_cells={self.n_cells} {self.cell_type}, surfaces={list(self.surfaces)}, "
                f"node_sets={list(self.node_sets)})")
