"""Graded bones: each cleaned bone adapted once to a size field set by the joint.

A segmentation's triangles follow the scanner (0.5-2.4 mm everywhere), but a joint model needs
small elements only where the cartilages meet: bone is 1400 times stiffer than cartilage,
and nothing of interest happens in a bone's shaft or its far end. :func:`adapt_bones`
therefore remeshes both cleaned bones *before* the cartilage is generated, so the cartilage,
its footprint (the bone faces under it) and the volumetric mesh all work on the same adapted
bone, and the tied surfaces still coincide exactly.

The size field (target edge length per vertex, mm; :func:`bone_size_field`)
----------------------------------------------------------------------------
With ``d`` the distance of a vertex to the other bone and ``d_min`` its smallest value (the
closest approach of the bones), and the parameters of
:class:`~cargen_fe.bones.params.BoneMeshParams`::

    h = clip(joint_size + growth * (d - d_min - joint_distance), joint_size, far_size)

then ``h`` is lowered where the surface needs it -- the chord error of curved parts
(``sqrt(3 tolerance / kappa)``, :func:`~cargen_fe.geometry.sizing.curvature_size`) and the
local wall thickness (:func:`~cargen_fe.geometry.sizing.wall_thickness`) -- but never below
``joint_size``, and finally it may grow by at most 0.3 mm per mm along the surface
(:func:`~cargen_fe.geometry.sizing.limit_gradation`). A segmentation finer than
``joint_size`` is coarsened in the joint too; one coarser is refined there.

Adapting (:func:`adapt_bone`)
-----------------------------
:func:`~cargen_fe.geometry.remesh.remesh` rebuilds the bone to that field with every vertex
on the segmented surface; where the result strays farther than ``tolerance`` from it the
size is lowered there (by ``0.9 sqrt(tolerance / distance)``, at most down to half the joint
size) and the remeshing continues (two rounds). The result then goes through
:func:`~cargen_fe.geometry.surface_repair.repair_surface` with nothing protected: the folds and
crossing sheets of the segmentation that remeshing reproduced, and any sliver or sharp
crease left, are removed there (crossing sheets by the exact arrangement rather than give
up). The
report gives the distance between the adapted and the segmented bone both ways (Hausdorff:
the largest, sampled at the vertices of one and the face centroids of the other; mean: the
mean of both directions), the face counts and the time.

Examples
--------
>>> from cargen_fe.phantom import hip_phantom
>>> from cargen_fe.bones.params import BoneMeshParams
>>> ph = hip_phantom(2.0)
>>> given = JointBones({"a": ph.head, "b": ph.socket})
>>> out = adapt_bones(given, BoneMeshParams(joint_size=2.0), [("a", "b")])
>>> out["a"].n_faces < ph.head.n_faces and out.adaptation["a"].mean_distance < 0.2
True
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError, MeshingError
from ..geometry.distance import SurfaceDistance
from ..geometry.remesh import Projector, remesh, surface_deviation
from ..geometry.sizing import curvature_size, limit_gradation, wall_thickness
from ..geometry.surface_repair import RepairReport, repair_surface
from ..geometry.triangles import triangle_min_angles
from ..records import Record
from ..surface import Surface
from .params import BoneMeshParams
from .read import JointBones

__all__ = ["AdaptReport", "bone_size_field", "adapt_bone", "adapt_bones"]

log = logging.getLogger(__name__)

#: Largest growth of the size along the surface (mm per mm) after the curvature and
#: thickness limits (about MMG's default gradation of 1.3 per element).
GRADATION = 0.3
#: Neighbourhood of the curvature estimate (mm): smaller features count as noise.
CURVATURE_RADIUS = 2.5
#: Largest edge length as a multiple of the local wall thickness.
THICKNESS_RATIO = 1.0
#: Rounds of refinement where the adapted bone strays farther than the tolerance.
TOLERANCE_ROUNDS = 2
#: Remeshing iterations (the refinement rounds take half as many each).
ITERATIONS = 8


@dataclass(frozen=True)
class AdaptReport(Record):
    """What :func:`adapt_bone` did to one bone (lengths in mm)."""

    name: str
    faces_in: int
    faces_out: int
    points_in: int
    points_out: int
    hausdorff: float  # largest distance adapted <-> segmented (sampled both ways)
    mean_distance: float  # mean of the two directions' mean distances
    p99_distance: float  # 99th percentile of all sampled distances
    joint_size: float
    far_size: float
    joint_limit: float  # the joint: distance to the other bone up to this (mm)
    min_angle_in: float  # degrees
    min_angle_out: float
    seconds: float
    repair: RepairReport | None = None
    note: str = ""  # why the bone was kept as segmented, if it was

    def summary(self) -> str:
        """One line: the faces before and after and the distance to the segmented bone."""
        if self.note:
            return f"{self.name}: kept as segmented ({self.faces_in} faces): {self.note}"
        return (f"{self.name}: {self.faces_in} -> {self.faces_out} faces (joint "
                f"{self.joint_size:g} mm within {self.joint_limit:.2f} mm of the other bone, "
                f"up to {self.far_size:g} mm), distance to the segmented bone: Hausdorff "
                f"{self.hausdorff:.2f} mm, mean {self.mean_distance:.3f} mm; min angle "
                f"{self.min_angle_in:.1f} -> {self.min_angle_out:.1f} deg; "
                f"{self.seconds:.1f} s")


def bone_size_field(bone: Surface, distance: np.ndarray | Sequence[np.ndarray],
                    params: BoneMeshParams,
                    d_min: float | Sequence[float] | None = None) -> tuple[np.ndarray, float]:
    """Target edge length at each vertex of ``bone`` (see the module docstring).

    Parameters
    ----------
    bone : Surface
    distance : (n,) float, or a sequence of them
        Distance of each vertex to the other bone (mm); one array per joint when the bone
        has several (a socket bone with a gap layer: the joint and the layer). The size is the
        smallest the joints ask for.
    params : BoneMeshParams
    d_min : float or sequence of float, optional
        Each joint's closest approach (default: the smallest of its distances).

    Returns
    -------
    size : (n,) float
    joint_limit : float
        Vertices this close to the (first) other bone get ``joint_size``.
    """
    dists = [np.asarray(distance, dtype=np.float64)] if isinstance(distance, np.ndarray) else [
        np.asarray(d, dtype=np.float64) for d in distance]
    if d_min is None or isinstance(d_min, (int, float)):
        mins: list[float | None] = [None if d_min is None else float(d_min)] * len(dists)
    else:
        mins = [float(x) for x in d_min]
    h = np.full(bone.n_points, params.far_size)
    limits = []
    for d, dm in zip(dists, mins, strict=True):
        limit = (float(d.min()) if dm is None else dm) + params.joint_distance
        limits.append(limit)
        h = np.minimum(h, np.clip(params.joint_size + params.growth * (d - limit),
                                  params.joint_size, params.far_size))
    h = np.minimum(h, curvature_size(bone, 0.5 * params.tolerance, CURVATURE_RADIUS))
    h = np.minimum(h, THICKNESS_RATIO * wall_thickness(bone))
    h = np.maximum(h, params.joint_size)
    return limit_gradation(bone, h, GRADATION), limits[0]


def _refine_where_off(bone: Surface, out: Surface, size: np.ndarray, tolerance: float,
                      floor: float) -> np.ndarray | None:
    """A lowered size field where ``out`` strays farther than ``tolerance`` from ``bone``
    (None when it does not)."""
    d_in, d_out, nearest = surface_deviation(bone, out)
    far_in = d_in > tolerance
    far_out = d_out > tolerance
    if not far_in.any() and not far_out.any():
        return None
    factor = np.ones(bone.n_points)
    factor[far_in] = 0.9 * np.sqrt(tolerance / d_in[far_in])
    f_out = 0.9 * np.sqrt(tolerance / d_out[far_out])
    for k in range(3):
        np.minimum.at(factor, bone.faces[nearest[far_out], k], f_out)
    h = np.maximum(np.maximum(factor, 0.3) * size, floor)
    return limit_gradation(bone, np.minimum(h, size), GRADATION)


def adapt_bone(bone: Surface, other: Surface | SurfaceDistance | Sequence[SurfaceDistance],
               params: BoneMeshParams, *, name: str | None = None,
               d_min: float | Sequence[float] | None = None) -> tuple[Surface, AdaptReport]:
    """Adapt one cleaned bone to its size field (see the module docstring).

    Parameters
    ----------
    bone : Surface
        Cleaned, closed, outward-oriented bone (mm).
    other : Surface, SurfaceDistance or sequence of SurfaceDistance
        The other bone of the joint (or a distance tree built on it); one tree per joint
        when the bone has several.
    params : BoneMeshParams
    name : str, optional
        Used in messages (default ``bone.name``).
    d_min : float or sequence of float, optional
        Each joint's closest approach (default: measured from ``bone``'s vertices).

    Returns
    -------
    surface : Surface
        The adapted bone: closed, edge-manifold, free of self-intersections, named like
        ``bone``.
    report : AdaptReport

    Raises
    ------
    MeshingError
        When the remeshed bone cannot be cleared of self-intersections.
    """
    label = name or bone.name
    t0 = time.perf_counter()
    trees = ([other] if isinstance(other, SurfaceDistance) else
             [SurfaceDistance(other)] if isinstance(other, Surface) else list(other))
    size, limit = bone_size_field(bone, [t(bone.points)[0] for t in trees], params, d_min)
    projector = Projector(bone, size)
    out, _, rep = remesh(bone, size, iterations=ITERATIONS, projector=projector)
    for _ in range(TOLERANCE_ROUNDS):
        lowered = _refine_where_off(bone, out, size, params.tolerance,
                                    0.5 * params.joint_size)
        if lowered is None:
            break
        size = lowered
        projector = Projector(bone, size)
        out, _, rep = remesh(bone, size, iterations=ITERATIONS // 2, start=out,
                             projector=projector)
    try:
        rr = repair_surface(out, None, name=label)
    except MeshingError as exc:
        raise MeshingError(f"{label}: the adapted bone could not be cleared of "
                           f"self-intersections ({exc}); try --bone-mesh full") from None
    out = Surface(rr.surface.points, rr.surface.faces, bone.name)
    d_in, d_out, _ = surface_deviation(bone, out)
    both = np.r_[d_in, d_out]
    report = AdaptReport(
        name=label, faces_in=bone.n_faces, faces_out=out.n_faces, points_in=bone.n_points,
        points_out=out.n_points, hausdorff=float(both.max()),
        mean_distance=float(0.5 * (d_in.mean() + d_out.mean())),
        p99_distance=float(np.percentile(both, 99)), joint_size=params.joint_size,
        far_size=params.far_size, joint_limit=limit,
        min_angle_in=float(triangle_min_angles(bone.points, bone.faces).min()),
        min_angle_out=float(triangle_min_angles(out.points, out.faces).min()),
        seconds=time.perf_counter() - t0, repair=rr.report)
    log.info("%s", report.summary())
    return out, report


def _min_distance(a: SurfaceDistance, b: SurfaceDistance) -> float:
    """Closest approach of the surfaces of two distance trees (vertex to surface)."""
    return float(min(b(a.surface.points)[0].min(), a(b.surface.points)[0].min()))


def adapt_bones(bones: JointBones, params: BoneMeshParams,
                joints: Sequence[tuple[str, str]], *,
                progress: Callable[[str], None] | None = None) -> JointBones:
    """Adapt a model's bones to their joints (``params.mode`` is not looked at: the caller
    decides).

    Each bone is adapted to every joint it is part of, each with its own closest approach,
    measured on the bones as segmented (a socket bone with a gap layer: the joint and the
    layer).

    A bone that cannot be adapted (its remeshed surface cannot be cleared of
    self-intersections, or it is not edge-manifold) is kept as segmented, with a warning and
    the reason in its report's ``note``: the mesh stage then treats it as ``full`` does.

    Parameters
    ----------
    bones : JointBones
    params : BoneMeshParams
    joints : sequence of (str, str)
        The pairs of bone names that face each other across a joint.

    Returns
    -------
    JointBones
        The adapted bones, with ``adaptation`` ``{name: AdaptReport}``.
    """
    trees = {k: SurfaceDistance(b) for k, b in bones.bones.items()}
    others: dict[str, list[tuple[SurfaceDistance, float]]] = {k: [] for k in bones.bones}
    for a, b in joints:
        gap = _min_distance(trees[a], trees[b])
        others[a].append((trees[b], gap))
        others[b].append((trees[a], gap))
    out: dict[str, Surface] = {}
    reports: dict[str, AdaptReport] = {}
    for key, bone in bones.bones.items():
        t0 = time.perf_counter()
        if not others[key]:
            out[key] = bone
            continue
        near = [t for t, _ in others[key]]
        gaps = [g for _, g in others[key]]
        try:
            out[key], reports[key] = adapt_bone(bone, near, params, name=key, d_min=gaps)
        except (MeshingError, GeometryError) as exc:
            log.warning("%s: not adapted, kept as segmented: %s", key, exc)
            ang = float(triangle_min_angles(bone.points, bone.faces).min())
            out[key] = bone
            reports[key] = AdaptReport(key, bone.n_faces, bone.n_faces, bone.n_points,
                                       bone.n_points, 0.0, 0.0, 0.0, params.joint_size,
                                       params.far_size, gaps[0] + params.joint_distance, ang,
                                       ang, time.perf_counter() - t0, None, str(exc))
        if progress is not None:
            progress(f"  {reports[key].summary()}")
    return JointBones(out, dict(bones.cleaning), reports, bones.seconds)
