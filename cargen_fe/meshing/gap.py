"""Meshing a gap layer: layered wedges between the two bones, and the bones it is tied to.

The layer is meshed by :func:`~cargen_fe.meshing.layered.layered_cartilage` directly on the
primary's footprint triangles: layer 0 *is* the primary bone surface, the last layer's nodes
are the top vertices (on the secondary's surface), ``n_layers`` layers in between.

Surfaces and node sets of the layer part: ``bottom`` (on the primary, normals into it),
``top`` (on the secondary, normals into it), node sets ``bottom``, ``top``, ``rim``.

A gap joint meshed on its own (:func:`mesh_gap`, a gap folder given to ``cargen-fe mesh``)
has three parts: ``primary_bone`` (surface ``footprint`` = the layer's bottom faces, node set
``fixed``), the layer (``si_cart`` or ``pubic_cart``), and ``secondary_bone`` (surface
``footprint`` = the secondary faces the top nodes lie on plus ``tie_rings`` rings, node set
``load``). ``fixed`` and ``load`` are the slabs (``fixed_depth`` / ``load_depth`` mm) at the
bones' far ends along the joint axis (from the layer's bottom toward its top).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..cartilage.gap import GapCartilage
from ..errors import MeshingError
from ..part import GAP_CART, PRIMARY_BONE, SACRUM_BONE, SECONDARY_BONE, SI_CART, Part
from ..surface import Surface
from .bone import footprint_centroid, mesh_bone_detailed, pelvis_load_nodes
from .hip import HipGeometry, HipMesh, HipMeshOptions, mesh_hip
from .layered import layered_cartilage
from .quality import quality_report

__all__ = ["gap_layer_part", "secondary_footprint",
           "joint_axis", "split_footprint", "mesh_gap", "mesh_hip_with_sacrum"]

log = logging.getLogger(__name__)


def gap_layer_part(gc: GapCartilage, n_layers: int = 3, cell_type: str = "penta6",
                   name: str | None = None, grading: float = 1.0) -> Part:
    """The layer as layered wedges (or tets) from the primary's footprint triangles.

    Returns
    -------
    Part
        Role ``cartilage``; surfaces ``bottom`` and ``top`` (``rim`` too for tet4), node sets
        ``bottom``, ``top``, ``rim``.

    Examples
    --------
    >>> from cargen_fe.phantom import gap_phantom
    >>> from cargen_fe.cartilage.gap import generate_gap_cartilage
    >>> ph = gap_phantom(3.0)
    >>> part = gap_layer_part(generate_gap_cartilage(ph.primary, ph.secondary), 2)
    >>> part.name, sorted(part.surfaces), part.n_cells == 2 * len(part.surfaces["top"])
    ('si_cart', ['bottom', 'top'], True)
    """
    part = layered_cartilage(gc.base_points, gc.top_points, gc.faces, n_layers, cell_type,
                             name=name or GAP_CART[gc.joint], grading=grading)

    def renamed(d: Any) -> dict[str, np.ndarray]:
        return {("bottom" if k == "base" else k): v for k, v in d.items()}

    return Part(part.name, part.role, part.points, part.cells, part.cell_type,
                renamed(part.surfaces), renamed(part.node_sets))


def secondary_footprint(gc: GapCartilage, rings: int = 1) -> np.ndarray:
    """(s,) int: the secondary faces the top nodes lie on, plus ``rings`` rings around them."""
    sec = gc.secondary
    mask = np.zeros(sec.n_faces, dtype=bool)
    mask[np.asarray(gc.top_faces, dtype=np.int64)] = True
    adj = sec.face_adjacency
    for _ in range(max(int(rings), 0)):
        mask |= (adj @ mask.astype(np.float64)) > 0
    return np.flatnonzero(mask)


def joint_axis(gc: GapCartilage) -> np.ndarray:
    """(3,) unit vector from the layer's bottom toward its top (area-weighted centroids)."""
    a = gc.base_surface.vertex_areas[:, None]
    v = ((gc.top_points - gc.base_points) * a).sum(axis=0)
    n = float(np.linalg.norm(v))
    if not n > 0:
        raise MeshingError(f"{gc.joint} cartilage: no joint axis (zero thickness)")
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
        Surface name -> bone face ids (``{"footprint": hip, "si_footprint": si}``).

    Returns
    -------
    Part
        With one surface per group (each footprint triangle goes to the group of its nearest
        bone face: the same face for TetGen, the nearest one for fTetWild).
    """
    tris = part.surfaces["footprint"]
    owner = np.full(bone.n_faces, -1, dtype=np.int64)
    names = list(groups)
    for i, name in enumerate(names):
        owner[np.asarray(groups[name], dtype=np.int64)] = i
    near = cKDTree(bone.face_centroids).query(part.points[tris].mean(axis=1))[1]
    who = owner[near]
    if np.any(who < 0):
        raise MeshingError(f"{part.name}: {int(np.count_nonzero(who < 0))} footprint faces "
                           "match no group")
    surfaces = {k: v for k, v in part.surfaces.items() if k != "footprint"}
    for i, name in enumerate(names):
        surfaces[name] = tris[who == i]
        if not len(surfaces[name]):
            raise MeshingError(f"{part.name}: footprint group {name!r} is empty")
    return Part(part.name, part.role, part.points, part.cells, part.cell_type, surfaces,
                dict(part.node_sets))


def mesh_gap(gc: GapCartilage, options: HipMeshOptions | None = None, *,
             progress: Callable[[str], None] | None = None, tie_rings: int = 1) -> HipMesh:
    """Mesh a gap joint on its own: primary bone, layer, secondary bone (see the module
    docstring); every part measured against the gate (not enforced here).

    Parameters
    ----------
    gc : GapCartilage
    options : HipMeshOptions, optional
        Bone mesher, layers and cell type of the layer, gate, slab depths of ``fixed``
        (primary) and ``load`` (secondary).
    tie_rings : int
        Rings of secondary faces around those under the top (the tie surface).
    """
    opt = options or HipMeshOptions()
    say = progress or log.info
    info: dict[str, Any] = {"joint": gc.joint, "options": {
        "layers": opt.layers, "cell_type": opt.cell_type, "backend": opt.backend,
        "tie_rings": tie_rings}, "parts": {}}
    t0 = time.perf_counter()
    layer = gap_layer_part(gc, opt.layers, opt.cell_type, grading=opt.grading)
    info["parts"][layer.name] = {"seconds": round(time.perf_counter() - t0, 3),
                                 "cells": layer.n_cells, "nodes": layer.n_points}
    say(f"  {layer.name}: {layer.n_cells} {layer.cell_type}")
    axis = joint_axis(gc)
    bones = {}
    for name, bone, fp, set_name, depth, push in (
            (PRIMARY_BONE, gc.primary, gc.footprint, "fixed", opt.fixed_depth, axis),
            (SECONDARY_BONE, gc.secondary, secondary_footprint(gc, tie_rings), "load",
             opt.load_depth, -axis)):
        bones[name], info["parts"][name] = _mesh_tied_bone(bone, fp, name, set_name, push,
                                                           depth, opt, say)
    parts = [bones[PRIMARY_BONE], layer, bones[SECONDARY_BONE]]
    reports = [quality_report(p, thresholds=opt.thresholds) for p in parts]
    info["joint_axis"] = axis.tolist()
    info["passed"] = all(r.passed for r in reports)
    return HipMesh(parts, reports, info)


def _mesh_tied_bone(bone: Surface, footprint: np.ndarray, name: str, set_name: str,
                    push: np.ndarray, depth: float, opt: HipMeshOptions,
                    say: Callable[[str], None]) -> tuple[Part, dict[str, Any]]:
    """A bone under a gap layer, with the slab farthest from the joint against ``push``
    (the direction it is pushed or held toward the joint) as node set ``set_name``."""
    centre = footprint_centroid(bone, footprint)
    say(f"  {name}: meshing with {opt.backend} ...")
    res = mesh_bone_detailed(
        bone, footprint, name, backend=opt.backend, tetgen=opt.tetgen, ftetwild=opt.ftetwild,
        timeout=opt.timeout, thresholds=opt.thresholds,
        node_sets={set_name: lambda pts, _c: pelvis_load_nodes(pts, centre, push, depth)})
    say(f"  {name}: {res.part.n_cells} tets in {res.seconds['total']:.1f} s")
    return res.part, res.summary()


def mesh_hip_with_sacrum(hip: HipGeometry, si: GapCartilage,
                         options: HipMeshOptions | None = None, *,
                         progress: Callable[[str], None] | None = None, tie_rings: int = 1
                         ) -> HipMesh:
    """Mesh a hip with its sacroiliac layer and the sacrum: six parts.

    Parameters
    ----------
    hip : HipCartilage or CartilageDir
    si : GapCartilage
        The sacroiliac layer on ``hip.pelvis`` (primary) and the sacrum (secondary).
    options : HipMeshOptions, optional
        Used for every part (layers and cell type of the layer too).
    tie_rings : int
        Rings of sacrum faces around those under the layer's top (the tie surface).

    Returns
    -------
    HipMesh
        Parts ``femur_bone``, ``femur_cart``, ``pelvis_cart``, ``pelvis_bone`` (surfaces
        ``footprint`` and ``si_footprint``), ``si_cart`` (``bottom``, ``top``) and
        ``sacrum_bone`` (surface ``footprint``, node set ``load``: the slab farthest from the
        joint against the loading direction, as the pelvis's).
    """
    opt = options or HipMeshOptions()
    say = progress or log.info
    pelvis = hip.pelvis
    if (si.primary.points.shape != pelvis.points.shape
            or si.primary.faces.shape != pelvis.faces.shape
            or not np.array_equal(si.primary.faces, pelvis.faces)
            or not np.array_equal(si.primary.points, pelvis.points)):
        raise MeshingError("the sacroiliac layer was not made on this hip's pelvis (the "
                           "cleaned pelvis surfaces differ); generate both from the same files")
    hm = mesh_hip(hip, opt, progress=progress,
                  pelvis_footprints={"si_footprint": np.asarray(si.footprint)})
    t0 = time.perf_counter()
    layer = gap_layer_part(si, opt.layers, opt.cell_type, name=SI_CART, grading=opt.grading)
    say(f"  {layer.name}: {layer.n_cells} {layer.cell_type} in "
        f"{time.perf_counter() - t0:.2f} s")
    load_dir = np.asarray(hm.summary["load_direction"], dtype=np.float64)
    fp = secondary_footprint(si, tie_rings)
    sacrum, sacrum_info = _mesh_tied_bone(si.secondary, fp, SACRUM_BONE, "load", load_dir,
                                          opt.load_depth, opt, say)
    parts = [*hm.parts, layer, sacrum]
    reports = [*hm.reports, *(quality_report(p, thresholds=opt.thresholds)
                              for p in (layer, sacrum))]
    info = dict(hm.summary)
    info["parts"] = {**hm.summary["parts"], layer.name: {"cells": layer.n_cells,
                                                          "nodes": layer.n_points},
                     SACRUM_BONE: sacrum_info}
    info["sacroiliac"] = {"tie_rings": int(tie_rings), "tie_faces": int(len(fp))}
    info["passed"] = all(r.passed for r in reports)
    return HipMesh(parts, reports, info)
