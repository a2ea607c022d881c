"""The hip meshing stage: four parts from a cartilage folder, with the quality gate.

Parts (names as the FEBio writer expects them):

=============  =========  =========================================================
``femur_bone``  bone       tet4, surface ``footprint``, node set ``fixed``
``femur_cart``  cartilage  layered (penta6 or tet4), surfaces ``base``/``top``/``rim``
``pelvis_cart`` cartilage  layered, idem
``pelvis_bone`` bone       tet4, surface ``footprint``, node set ``load``
=============  =========  =========================================================

:func:`mesh_hip_stage` reads the cartilage folder, meshes, writes the parts
(:func:`~cargen_fe.meshing.store.write_parts`), ``quality.json``, ``quality.txt`` and
``histograms/PART_METRIC.png``, and raises :class:`~cargen_fe.errors.QualityError` (after
writing, so the failing mesh can be inspected) when a part fails the gate.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, QualityError
from ..part import Part
from ..render import quality_histograms
from ..surface import Surface
from .bone import mesh_bone_detailed
from .ftetwild_backend import FtetwildOptions
from .layered import layered_cartilage
from .quality import (
    QualityReport,
    QualityThresholds,
    quality_report,
    require_quality,
)
from .store import write_parts, write_report_json, write_report_table
from .tetgen_backend import TetgenOptions

__all__ = ["HipMeshOptions", "HipMesh", "CartilageInput", "HipInputs", "load_hip_inputs",
           "mesh_hip", "mesh_hip_stage", "PART_NAMES"]

log = logging.getLogger(__name__)

#: Part names used by the FEBio writer.
PART_NAMES = {"femur": "femur_bone", "femoral": "femur_cart", "acetabular": "pelvis_cart",
              "pelvis": "pelvis_bone"}


@dataclass(frozen=True, eq=False)
class CartilageInput:
    """What meshing needs of one cartilage (plain arrays)."""

    base_points: np.ndarray
    top_points: np.ndarray
    faces: np.ndarray
    footprint: np.ndarray


@dataclass(frozen=True, eq=False)
class HipInputs:
    femur: Surface
    pelvis: Surface
    femoral: CartilageInput
    acetabular: CartilageInput


def load_hip_inputs(cartilage_dir: str | os.PathLike[str]) -> HipInputs:
    """Read what meshing needs from a cartilage folder (the one place that knows its layout).

    Uses :func:`cargen_fe.cartilage.store.read_cartilage_dir`.
    """
    from ..cartilage.store import read_cartilage_dir

    c = read_cartilage_dir(cartilage_dir)

    def arrays(x) -> CartilageInput:
        return CartilageInput(np.asarray(x.base_points), np.asarray(x.top_points),
                              np.asarray(x.faces), np.asarray(x.footprint))

    return HipInputs(c.femur, c.pelvis, arrays(c.femoral), arrays(c.acetabular))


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


def mesh_hip(inputs: HipInputs, options: HipMeshOptions | None = None, *,
             progress: Callable[[str], None] | None = None) -> HipMesh:
    """Mesh the two bones and two cartilages; measure every part against the gate.

    Returns the parts in the order femur_bone, femur_cart, pelvis_cart, pelvis_bone (the gate
    is *not* enforced here; see :func:`~cargen_fe.meshing.quality.require_quality`).
    """
    opt = options or HipMeshOptions()
    say = progress or (lambda s: log.info(s))
    parts: dict[str, Part] = {}
    info: dict[str, Any] = {"options": {"backend": opt.backend, "layers": opt.layers,
                                        "cell_type": opt.cell_type, "grading": opt.grading},
                            "parts": {}}
    load_dir = _load_direction(inputs.femur, inputs.pelvis)
    for key in ("femoral", "acetabular"):
        c = getattr(inputs, key)
        t0 = time.perf_counter()
        part = layered_cartilage(c.base_points, c.top_points, c.faces, opt.layers,
                                 opt.cell_type, name=PART_NAMES[key], grading=opt.grading)
        dt = time.perf_counter() - t0
        parts[PART_NAMES[key]] = part
        info["parts"][part.name] = {"seconds": round(dt, 3), "cells": part.n_cells,
                                    "nodes": part.n_points}
        say(f"  {part.name}: {part.n_cells} {part.cell_type} in {dt:.2f} s")
    for key, kind, cart in (("femur", "femur", inputs.femoral),
                            ("pelvis", "pelvis", inputs.acetabular)):
        bone = getattr(inputs, key)
        say(f"  {PART_NAMES[key]}: meshing with {opt.backend} ...")
        res = mesh_bone_detailed(bone, cart.footprint, PART_NAMES[key], kind=kind,
                                 backend=opt.backend, tetgen=opt.tetgen, ftetwild=opt.ftetwild,
                                 timeout=opt.timeout, thresholds=opt.thresholds,
                                 fixed_depth=opt.fixed_depth, load_depth=opt.load_depth,
                                 load_direction=load_dir)
        parts[res.part.name] = res.part
        info["parts"][res.part.name] = res.summary()
        say(f"  {res.part.name}: {res.part.n_cells} tets in {res.seconds['total']:.1f} s, "
            f"footprint distance {res.footprint_distance:.3g} mm")
    order = [PART_NAMES[k] for k in ("femur", "femoral", "acetabular", "pelvis")]
    plist = [parts[n] for n in order]
    reports = [quality_report(p, thresholds=opt.thresholds) for p in plist]
    info["passed"] = all(r.passed for r in reports)
    info["load_direction"] = load_dir.tolist()
    return HipMesh(plist, reports, info)


def mesh_hip_stage(cartilage_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str], *,
                   backend: str = "tetgen", layers: int = 3, cell_type: str = "penta6",
                   thresholds: QualityThresholds | None = None, timeout: float | None = None,
                   options: HipMeshOptions | None = None, histograms: bool = True,
                   strict: bool = True, progress: Callable[[str], None] | None = None
                   ) -> tuple[list[Path], dict[str, Any]]:
    """Read a cartilage folder, mesh, write the mesh folder and the quality report.

    Parameters
    ----------
    cartilage_dir, out_dir : path-like
    backend, layers, cell_type, thresholds, timeout
        Shortcuts for the fields of ``options`` (they override it).
    options : HipMeshOptions, optional
    histograms : bool
        Write ``histograms/PART_METRIC.png``.
    strict : bool
        Raise :class:`~cargen_fe.errors.QualityError` when the gate fails (after writing).

    Returns
    -------
    written : list of Path
    summary : dict
        Per-part timings, counts, repair and optimisation reports, and the quality verdicts.
    """
    opt = options or HipMeshOptions()
    opt = replace(opt, backend=backend, layers=layers, cell_type=cell_type,
                  thresholds=thresholds or opt.thresholds,
                  timeout=timeout if timeout is not None else opt.timeout)
    if opt.layers < 1:
        raise InputError(f"--layers must be at least 1, got {opt.layers}")
    out = Path(out_dir)
    t0 = time.perf_counter()
    inputs = load_hip_inputs(cartilage_dir)
    hm = mesh_hip(inputs, opt, progress=progress)
    written = write_parts(out, hm.parts, hm.reports, extra={"mesh": hm.summary})
    written.append(write_report_json(out / "quality.json", hm.reports,
                                     extra={"info": hm.summary}))
    written.append(write_report_table(out / "quality.txt", hm.reports))
    if histograms:
        for r in hm.reports:
            written.extend(quality_histograms(out / "histograms", r))
    summary = dict(hm.summary)
    summary["seconds"] = round(time.perf_counter() - t0, 3)
    summary["quality"] = {r.part: {"passed": r.passed, "cells": r.n_cells,
                                   "min_dihedral": r.metrics["min_dihedral"].min,
                                   "max_dihedral": r.metrics["max_dihedral"].max,
                                   "min_scaled_jacobian": r.metrics["scaled_jacobian"].min,
                                   "failures": [g.describe(r.part, r.n_cells)
                                                for g in r.failures]}
                          for r in hm.reports}
    if strict and not hm.passed:
        try:
            require_quality(hm.reports)
        except QualityError as exc:
            raise QualityError(f"{exc}\n(meshes and report written to {out}/)") from None
    return written, summary
