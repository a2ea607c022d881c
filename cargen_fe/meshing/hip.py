"""Meshing a hip: four parts from the bones and their cartilages, measured for the gate.

Parts (names from :data:`cargen_fe.part.HIP_PARTS`):

=============  =========  =========================================================
``femur_bone``  bone       tet4, surface ``footprint``, node set ``fixed``
``femur_cart``  cartilage  layered (penta6 or tet4), surfaces ``base``/``top``/``rim``
``pelvis_cart`` cartilage  layered, idem
``pelvis_bone`` bone       tet4, surface ``footprint``, node set ``load``
=============  =========  =========================================================

:func:`mesh_hip` works in memory; :func:`cargen_fe.stages.mesh_stage` reads a cartilage
folder, meshes and writes the mesh folder with the quality report.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from ..cartilage.model import Cartilage
from ..part import HIP_PART_OF, HIP_PARTS, Part
from ..surface import Surface
from .bone import footprint_centroid, mesh_bone_detailed, pelvis_load_nodes
from .ftetwild_backend import FtetwildOptions
from .layered import layered_cartilage
from .quality import QualityReport, QualityThresholds, quality_report
from .tetgen_backend import TetgenOptions

__all__ = ["HipMeshOptions", "HipMesh", "HipGeometry", "mesh_hip"]

log = logging.getLogger(__name__)


class HipGeometry(Protocol):
    """What meshing needs of a hip: the two bones and the two cartilages on them.

    :class:`~cargen_fe.cartilage.generate.HipCartilage` (in memory) and
    :class:`~cargen_fe.cartilage.store.CartilageDir` (read from a cartilage folder) are both.
    """

    @property
    def femur(self) -> Surface: ...

    @property
    def pelvis(self) -> Surface: ...

    @property
    def femoral(self) -> Cartilage: ...

    @property
    def acetabular(self) -> Cartilage: ...


@dataclass(frozen=True)
class HipMeshOptions:
    """Choices of the meshing stage.

    Attributes
    ----------
    backend : {"tetgen", "ftetwild"}
        Bone mesher (cartilage is always layered).
    layers : int
        Element layers through the cartilage.
    cell_type : {"penta6", "tet4"}
        Cartilage cells (penta6 recommended: tets fail at the thin rim).
    grading : float
        Cartilage layer thickness ratio.
    timeout : float or None
        Mesher time limit per bone in s (None: backend default).
    thresholds : QualityThresholds
    fixed_depth, load_depth : float
        Slab depths (mm) of the femur ``fixed`` and pelvis ``load`` node sets.
    tetgen, ftetwild : options or None
    retries : int
        Bone mesher retries while tets fail the gate (see :func:`~.bone.mesh_bone`).
    """

    backend: str = "tetgen"
    layers: int = 3
    cell_type: str = "penta6"
    grading: float = 1.0
    timeout: float | None = None
    thresholds: QualityThresholds = field(default_factory=QualityThresholds)
    fixed_depth: float = 5.0
    load_depth: float = 5.0
    tetgen: TetgenOptions | None = None
    ftetwild: FtetwildOptions | None = None
    retries: int = 3


@dataclass(frozen=True, eq=False)
class HipMesh:
    parts: list[Part]
    reports: list[QualityReport]
    summary: dict[str, Any]

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.reports)


def _load_direction(femur: Surface, pelvis: Surface) -> np.ndarray:
    """Unit z, pointing from the pelvis toward the femur (the paper pushes along z)."""
    dz = femur.face_centroids[:, 2].mean() - pelvis.face_centroids[:, 2].mean()
    return np.array([0.0, 0.0, 1.0 if dz > 0 else -1.0])


def mesh_hip(hip: HipGeometry, options: HipMeshOptions | None = None, *,
             progress: Callable[[str], None] | None = None,
             pelvis_footprints: Mapping[str, np.ndarray] | None = None) -> HipMesh:
    """Mesh the two bones and two cartilages; measure every part against the gate.

    Parameters
    ----------
    hip : HipCartilage or CartilageDir
        Bones and cartilages (from :func:`~cargen_fe.cartilage.generate.generate_hip_cartilage`
        or :func:`~cargen_fe.cartilage.store.read_cartilage_dir`).
    options : HipMeshOptions, optional
    progress : callable, optional
        Receives one line per part.
    pelvis_footprints : mapping of str to (g,) int, optional
        Other layers' footprints on the pelvis (surface name -> pelvis face ids, e.g. the
        sacroiliac layer's ``{"si_footprint": ...}``): the pelvis is meshed keeping them too,
        and each becomes a surface of its own; the ``load`` node set is the same as without.

    Returns
    -------
    HipMesh
        The parts in the order femur_bone, femur_cart, pelvis_cart, pelvis_bone and their
        quality reports (the gate is *not* enforced here; see
        :func:`~cargen_fe.meshing.quality.require_quality`).

    Examples
    --------
    >>> from cargen_fe.phantom import hip_phantom
    >>> from cargen_fe.cartilage.generate import generate_hip_cartilage
    >>> ph = hip_phantom(4.0)
    >>> mesh = mesh_hip(generate_hip_cartilage(ph.femur, ph.pelvis))   # doctest: +SKIP
    >>> [p.name for p in mesh.parts], mesh.passed                       # doctest: +SKIP
    (['femur_bone', 'femur_cart', 'pelvis_cart', 'pelvis_bone'], True)
    """
    opt = options or HipMeshOptions()
    say = progress or (lambda s: log.info(s))
    parts: dict[str, Part] = {}
    info: dict[str, Any] = {"options": {"backend": opt.backend, "layers": opt.layers,
                                        "cell_type": opt.cell_type, "grading": opt.grading},
                            "parts": {}}
    load_dir = _load_direction(hip.femur, hip.pelvis)
    for key in ("femoral", "acetabular"):
        c = getattr(hip, key)
        t0 = time.perf_counter()
        part = layered_cartilage(c.base_points, c.top_points, c.faces, opt.layers,
                                 opt.cell_type, name=HIP_PART_OF[key], grading=opt.grading)
        dt = time.perf_counter() - t0
        parts[HIP_PART_OF[key]] = part
        info["parts"][part.name] = {"seconds": round(dt, 3), "cells": part.n_cells,
                                    "nodes": part.n_points}
        say(f"  {part.name}: {part.n_cells} {part.cell_type} in {dt:.2f} s")
    for key, cart in (("femur", hip.femoral), ("pelvis", hip.acetabular)):
        bone = getattr(hip, key)
        say(f"  {HIP_PART_OF[key]}: meshing with {opt.backend} ...")
        fp = cart.footprint
        anatomy: str | None = key
        sets = None
        if key == "pelvis" and pelvis_footprints:
            fp = np.concatenate([cart.footprint, *pelvis_footprints.values()])
            centre = footprint_centroid(bone, cart.footprint)
            anatomy, sets = None, {"load": lambda pts, _c, c=centre: pelvis_load_nodes(
                pts, c, load_dir, opt.load_depth)}
        res = mesh_bone_detailed(bone, fp, HIP_PART_OF[key], anatomy=anatomy,
                                 backend=opt.backend, tetgen=opt.tetgen, ftetwild=opt.ftetwild,
                                 timeout=opt.timeout, thresholds=opt.thresholds,
                                 fixed_depth=opt.fixed_depth, load_depth=opt.load_depth,
                                 load_direction=load_dir, node_sets=sets,
                                 retries=opt.retries)
        if sets is not None and pelvis_footprints:
            from .gap import split_footprint

            res = replace(res, part=split_footprint(res.part, bone, {
                "footprint": cart.footprint, **pelvis_footprints}))
        parts[res.part.name] = res.part
        info["parts"][res.part.name] = res.summary()
        say(f"  {res.part.name}: {res.part.n_cells} tets in {res.seconds['total']:.1f} s, "
            f"footprint distance {res.footprint_distance:.3g} mm")
    plist = [parts[n] for n in HIP_PARTS]
    reports = [quality_report(p, thresholds=opt.thresholds) for p in plist]
    info["passed"] = all(r.passed for r in reports)
    info["load_direction"] = load_dir.tolist()
    return HipMesh(plist, reports, info)
