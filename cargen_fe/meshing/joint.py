"""Meshing a model: its layers and the bones under them, measured for the gate.

One function for every layout (:mod:`cargen_fe.layout`) - a joint, a joint with a gap layer,
a gap layer on its own:

* each layer (a joint cartilage or a gap layer) as layered wedges on its base triangles
  (:func:`layer_part`): surfaces ``base``/``top``, node sets ``base``/``top``/``rim``;
* each bone as tets (:func:`~.bone.mesh_bone_detailed`) with the footprints of the layers on
  it kept bit for bit: surface ``footprint`` (and ``<layer>_footprint`` for a second layer,
  e.g. ``si_footprint``); a gap layer's secondary bone gets as ``footprint`` the faces its
  top lies on plus ``tie_rings`` rings (:func:`secondary_footprint`);
* the node set of each bone's boundary role (``fixed`` or ``load``), chosen by its support
  rule (:mod:`.node_sets`). In a joint's model every bone is pushed along the load direction,
  +z or -z from the loaded bone toward the held one (the paper pushes along z); in a gap
  layer on its own the bones are pushed along the layer's axis, from the base toward the top.

:func:`mesh_joint` works in memory; :func:`cargen_fe.stages.mesh.mesh_stage` reads a
cartilage folder, meshes and writes the mesh folder with the quality report.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..cartilage.gap import GapCartilage
from ..cartilage.generate import JointCartilage
from ..cartilage.model import Cartilage
from ..errors import MeshingError
from ..layout import FOOTPRINT, Layout
from ..part import Part
from ..surface import Surface
from .bone import mesh_bone_detailed
from .ftetwild_backend import FtetwildOptions
from .layered import layered_cartilage
from .node_sets import footprint_centroid, long_axis, support_nodes
from .quality import QualityReport, QualityThresholds, quality_report
from .tetgen_backend import TetgenOptions

__all__ = ["MeshOptions", "JointMesh", "mesh_joint", "layer_part", "secondary_footprint",
           "layer_axis", "split_footprint", "load_direction"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MeshOptions:
    """Choices of the meshing stage.

    Attributes
    ----------
    backend : {"tetgen", "ftetwild"}
        Bone mesher (layers are always layered wedges).
    layers : int
        Element layers through each layer.
    cell_type : {"penta6", "tet4"}
        Layer cells (penta6 recommended: tets fail at the thin rim).
    grading : float
        Layer thickness ratio.
    timeout : float or None
        Mesher time limit per bone in s (None: backend default).
    thresholds : QualityThresholds
    fixed_depth, load_depth : float
        Slab depths (mm) of the ``fixed`` and ``load`` node sets.
    tetgen, ftetwild : options or None
    retries : int
        Bone mesher retries while tets fail the gate (see :func:`~.bone.mesh_bone`).
    tie_rings : int
        Rings of a gap layer's secondary faces around those its top lies on (the tie
        surface).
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
    tie_rings: int = 1


@dataclass(frozen=True, eq=False)
class JointMesh:
    """The meshed parts of a model in layout order, their quality reports and a summary.

    Attributes
    ----------
    layout : Layout
    parts : list of Part
    reports : list of QualityReport
    summary : dict
        Per-part timings and counts, repair and optimisation reports, the load direction.
    """

    layout: Layout
    parts: list[Part]
    reports: list[QualityReport]
    summary: dict[str, Any]

    @property
    def passed(self) -> bool:
        """True when every part passed the quality gate."""
        return all(r.passed for r in self.reports)


def layer_part(c: Cartilage, n_layers: int = 3, cell_type: str = "penta6", *,
               name: str = "cartilage", grading: float = 1.0) -> Part:
    """A layer as layered wedges (or tets) on its base triangles.

    Returns
    -------
    Part
        Role ``cartilage``; surfaces ``base`` and ``top`` (``rim`` too for tet4), node sets
        ``base``, ``top``, ``rim``.

    Examples
    --------
    >>> from cargen_fe.phantom import gap_phantom
    >>> from cargen_fe.cartilage.gap import generate_gap_cartilage
    >>> ph = gap_phantom(3.0)
    >>> part = layer_part(generate_gap_cartilage(ph.primary, ph.secondary), 2, name="si_cart")
    >>> part.name, sorted(part.surfaces), part.n_cells == 2 * len(part.surfaces["top"])
    ('si_cart', ['base', 'top'], True)
    """
    return layered_cartilage(c.base_points, c.top_points, c.faces, n_layers, cell_type,
                             name=name, grading=grading)


def secondary_footprint(gc: GapCartilage, rings: int = 1) -> np.ndarray:
    """(s,) int: the secondary faces the top nodes lie on, plus ``rings`` rings around them."""
    sec = gc.secondary
    mask = np.zeros(sec.n_faces, dtype=bool)
    mask[np.asarray(gc.top_faces, dtype=np.int64)] = True
    adj = sec.face_adjacency
    for _ in range(max(int(rings), 0)):
        mask |= (adj @ mask.astype(np.float64)) > 0
    return np.flatnonzero(mask)


def layer_axis(c: Cartilage) -> np.ndarray:
    """(3,) unit vector from a layer's base toward its top (area-weighted)."""
    a = c.base_surface.vertex_areas[:, None]
    v = ((c.top_points - c.base_points) * a).sum(axis=0)
    n = float(np.linalg.norm(v))
    if not n > 0:
        raise MeshingError(f"{c.name} cartilage: no axis (zero thickness)")
    return v / n


def split_footprint(part: Part, bone: Surface, groups: dict[str, np.ndarray]) -> Part:
    """Split a bone part's ``footprint`` surface into named surfaces by bone face.

    Parameters
    ----------
    part : Part
        A bone part meshed with the union of the groups as its footprint.
    bone : Surface
        The bone surface it was meshed from.
    groups : dict of str to (g,) int
        Surface name -> bone face ids (``{"footprint": joint, "si_footprint": si}``).

    Returns
    -------
    Part
        With one surface per group (each footprint triangle goes to the group of its nearest
        bone face: the same face for TetGen, the nearest one for fTetWild).
    """
    tris = part.surfaces[FOOTPRINT]
    owner = np.full(bone.n_faces, -1, dtype=np.int64)
    names = list(groups)
    for i, name in enumerate(names):
        owner[np.asarray(groups[name], dtype=np.int64)] = i
    near = cKDTree(bone.face_centroids).query(part.points[tris].mean(axis=1))[1]
    who = owner[near]
    if np.any(who < 0):
        raise MeshingError(f"{part.name}: {int(np.count_nonzero(who < 0))} footprint faces "
                           "match no group")
    surfaces = {k: v for k, v in part.surfaces.items() if k != FOOTPRINT}
    for i, name in enumerate(names):
        surfaces[name] = tris[who == i]
        if not len(surfaces[name]):
            raise MeshingError(f"{part.name}: footprint group {name!r} is empty")
    return Part(part.name, part.role, part.points, part.cells, part.cell_type, surfaces,
                dict(part.node_sets))


def load_direction(fixed: Surface, loaded: Surface) -> np.ndarray:
    """Unit z, pointing from the loaded bone toward the held one (the paper pushes along
    z)."""
    dz = fixed.face_centroids[:, 2].mean() - loaded.face_centroids[:, 2].mean()
    return np.array([0.0, 0.0, 1.0 if dz > 0 else -1.0])


def _footprints(jc: JointCartilage, bone: str, tie_rings: int) -> dict[str, np.ndarray]:
    """Surface name -> face ids of everything tied to ``bone``: the layers on it, and the
    tops of gap layers whose secondary it is."""
    out: dict[str, np.ndarray] = {}
    for la in jc.layout.layers_on(bone):
        out[la.footprint] = np.asarray(jc.layers[la.name].footprint)
    for la in jc.layout.layers:
        if la.kind == "gap" and la.secondary == bone:
            gc = jc.layers[la.name]
            assert isinstance(gc, GapCartilage)
            out[FOOTPRINT] = secondary_footprint(gc, tie_rings)
    return out


def mesh_joint(jc: JointCartilage, options: MeshOptions | None = None, *,
               progress: Callable[[str], None] | None = None) -> JointMesh:
    """Mesh a model's layers and bones; measure every part against the gate.

    Parameters
    ----------
    jc : JointCartilage
        Bones and layers (from :func:`~cargen_fe.cartilage.generate.generate_cartilage` or
        :func:`~cargen_fe.cartilage.store.read_cartilage_dir`).
    options : MeshOptions, optional
    progress : callable, optional
        Receives one line per part.

    Returns
    -------
    JointMesh
        The parts in layout order and their quality reports (the gate is *not* enforced
        here; see :func:`~cargen_fe.meshing.quality.require_quality`).

    Examples
    --------
    >>> from cargen_fe.phantom import shoulder_phantom
    >>> from cargen_fe.cartilage.generate import generate_cartilage
    >>> ph = shoulder_phantom(4.0)
    >>> jc = generate_cartilage(ph.head, ph.socket, joint="shoulder")  # doctest: +SKIP
    >>> mesh = mesh_joint(jc)                                          # doctest: +SKIP
    >>> [p.name for p in mesh.parts], mesh.passed                      # doctest: +SKIP
    (['humerus_bone', 'humerus_cart', 'scapula_cart', 'scapula_bone'], True)
    """
    opt = options or MeshOptions()
    say = progress or (lambda s: log.info(s))
    lay = jc.layout
    parts: dict[str, Part] = {}
    info: dict[str, Any] = {"layout": lay.name,
                            "options": {"backend": opt.backend, "layers": opt.layers,
                                        "cell_type": opt.cell_type, "grading": opt.grading},
                            "parts": {}}
    for la in lay.layers:
        t0 = time.perf_counter()
        part = layer_part(jc.layers[la.name], opt.layers, opt.cell_type, name=la.part,
                          grading=opt.grading)
        dt = time.perf_counter() - t0
        parts[part.name] = part
        info["parts"][part.name] = {"seconds": round(dt, 3), "cells": part.n_cells,
                                    "nodes": part.n_points}
        say(f"  {part.name}: {part.n_cells} {part.cell_type} in {dt:.2f} s")
    if lay.joint is not None:
        push = {b.bone: load_direction(jc.bones[lay.fixed.bone], jc.bones[lay.loaded.bone])
                for b in lay.bones}
        info["load_direction"] = next(iter(push.values())).tolist()
    else:
        axis = layer_axis(next(iter(jc.layers.values())))
        push = {lay.fixed.bone: axis, lay.loaded.bone: -axis}
        info["joint_axis"] = axis.tolist()
    for b in lay.bones:
        bone = jc.bones[b.bone]
        groups = _footprints(jc, b.bone, opt.tie_rings)
        fp = np.concatenate(list(groups.values()))
        sets = {}
        if b.node_set is not None and b.support is not None:
            centre = footprint_centroid(bone, groups[FOOTPRINT])
            axis_b = long_axis(bone.points, bone.faces)
            depth = opt.fixed_depth if b.boundary == "fixed" else opt.load_depth
            toward = push.get(b.bone)
            sets[b.node_set] = (lambda pts, _c, r=b.support, c=centre, a=axis_b, d=depth,
                                direction=toward:
                                support_nodes(r, pts, c, d, axis=a, direction=direction))
        say(f"  {b.part}: meshing with {opt.backend} ...")
        res = mesh_bone_detailed(bone, fp, b.part, backend=opt.backend, tetgen=opt.tetgen,
                                 ftetwild=opt.ftetwild, timeout=opt.timeout,
                                 thresholds=opt.thresholds, node_sets=sets,
                                 retries=opt.retries)
        part = res.part
        if len(groups) > 1:
            part = split_footprint(part, bone, groups)
        parts[part.name] = part
        info["parts"][part.name] = res.summary()
        say(f"  {part.name}: {part.n_cells} tets in {res.seconds['total']:.1f} s, "
            f"footprint distance {res.footprint_distance:.3g} mm")
    plist = [parts[n] for n in lay.parts]
    reports = [quality_report(p, thresholds=opt.thresholds) for p in plist]
    info["passed"] = all(r.passed for r in reports)
    return JointMesh(lay, plist, reports, info)
