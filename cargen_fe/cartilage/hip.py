"""Femoral and acetabular cartilage from the femur and pelvis surfaces.

The steps follow Moshfeghifar et al. - distance filtering, trimming, ear removal, largest
component, curvature-based growth on the femur, extrusion by half the bone-to-bone distance
- with two changes that make the result fit every hip:

* the distance filter is the upper end of the hip's own joint space
  (:func:`~cargen_fe.cartilage.joint.estimate_joint_space`) unless ``delta`` is set, and a
  *facing test* keeps only the faces where the two bones face each other (both smoothed
  normals within ``facing_angle`` of the gap direction), which ends the acetabular region
  at the rim, where the socket turns away from the head, whatever the joint space;
* the thickness is the taper model (:mod:`cargen_fe.cartilage.thickness`) unless
  ``thickness.model = "paper"``.

Widths are in mm (see :mod:`.params`). Each step that leaves nothing raises
:class:`~cargen_fe.errors.CartilageError` naming the step and the numbers.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from ..errors import CartilageError
from ..geometry.curvature import curvature_measure, principal_curvatures
from ..geometry.distance import SurfaceDistance, WindingNumbers, within_reach
from ..geometry.normals import smooth_vertex_normals
from ..geometry.regions import grow, largest_component, region_vertices, remove_ears, trim
from ..surface import Surface
from .joint import FacingGaps, JointSpace, estimate_joint_space, facing_gaps
from .model import Cartilage
from .params import HipParams, JointParams
from .thickness import paper_thickness, taper_thickness

__all__ = ["BonePair", "joint_space", "femoral_cartilage", "acetabular_cartilage",
           "distance_filter"]

log = logging.getLogger(__name__)


@dataclass
class BonePair:
    """Two bones with their distance trees and smoothed normals, built once and shared by
    both cartilages."""

    femur: Surface
    pelvis: Surface
    timings: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = time.perf_counter()
        self.to_femur = SurfaceDistance(self.femur)
        self.to_pelvis = SurfaceDistance(self.pelvis)
        self.timings["distance trees"] = (self.timings.get("distance trees", 0.0)
                                          + time.perf_counter() - t)

    def to_other(self, bone: Surface) -> SurfaceDistance:
        return self.to_pelvis if bone is self.femur else self.to_femur

    @cached_property
    def femur_normals(self) -> np.ndarray:
        """(n, 3) float: smoothed unit vertex normals of the femur (extrusion directions)."""
        return smooth_vertex_normals(self.femur)

    @cached_property
    def pelvis_normals(self) -> np.ndarray:
        """(n, 3) float: smoothed unit vertex normals of the pelvis."""
        return smooth_vertex_normals(self.pelvis)

    def normals(self, bone: Surface) -> np.ndarray:
        return self.femur_normals if bone is self.femur else self.pelvis_normals

    def gaps(self, bone: Surface, reach: float) -> FacingGaps:
        """Facing gaps of ``bone``'s faces within ``reach`` mm of the other bone (cached; a
        wider earlier sample is cut down)."""
        key = "femur" if bone is self.femur else "pelvis"
        cache: dict[str, tuple[float, FacingGaps]] = self.__dict__.setdefault("_gaps", {})
        if key in cache and cache[key][0] >= reach:
            have = cache[key][1]
            if cache[key][0] == reach:
                return have
            k = have.gap <= reach
            return FacingGaps(have.faces[k], have.gap[k], have.cos_own[k], have.cos_other[k],
                              have.direction[k])
        other = self.pelvis if bone is self.femur else self.femur
        g = facing_gaps(bone, other, self.to_other(bone), reach, self.normals(bone),
                        self.normals(other))
        cache[key] = (reach, g)
        return g

    def winding(self, bone: Surface, query: np.ndarray) -> np.ndarray:
        """(q,) float winding numbers of points with respect to ``bone`` (cached tree)."""
        key = "femur" if bone is self.femur else "pelvis"
        cache = self.__dict__.setdefault("_wn", {})
        if key not in cache:
            cache[key] = WindingNumbers(bone)
        return cache[key](query)


def _add(timings: dict[str, float], key: str, t0: float) -> None:
    """Add the time since ``t0`` to ``timings[key]`` (steps may run more than once)."""
    timings[key] = timings.get(key, 0.0) + time.perf_counter() - t0


def _step_area(bone: Surface, mask: np.ndarray) -> float:
    return float(bone.face_areas[mask].sum())


def distance_filter(bone: Surface, other: Surface, to_other: SurfaceDistance, delta: float,
                    ) -> tuple[np.ndarray, float]:
    """Faces of ``bone`` whose barycentre lies within ``delta`` mm of ``other``.

    Returns
    -------
    mask : (m,) bool
    closest : float
        The smallest barycentre-to-surface distance found (mm).
    """
    c = bone.face_centroids
    cand = np.flatnonzero(within_reach(c, other.points, delta))
    mask = np.zeros(bone.n_faces, dtype=bool)
    if len(cand) == 0:
        return mask, float(cKDTree(other.points).query(c)[0].min())
    d, _, _ = to_other(c[cand])
    mask[cand[d <= delta]] = True
    return mask, float(d.min())


def _check(mask: np.ndarray, cart: str, step: str, detail: str) -> None:
    if not mask.any():
        raise CartilageError(f"{cart} cartilage: step '{step}' left no faces ({detail})")


def joint_space(pair: BonePair, params: JointParams | None = None) -> JointSpace:
    """The hip's joint space, from the femur faces that face the pelvis (see
    :func:`~cargen_fe.cartilage.joint.estimate_joint_space`)."""
    p = params or JointParams()
    t0 = time.perf_counter()
    js = estimate_joint_space(pair.gaps(pair.femur, p.reach), pair.femur.face_areas,
                              facing_angle=p.facing_angle, bandwidth=p.bandwidth,
                              valley_fraction=p.valley_fraction, touch_gap=p.touch_gap,
                              reach=p.reach, name=pair.femur.name)
    _add(pair.timings, "joint space", t0)
    return js


def _attached_region(bone: Surface, gaps: FacingGaps, delta: float, angle: float,
                     trim_width: float, cart: str, names: tuple[str, str]
                     ) -> tuple[np.ndarray, dict]:
    """Distance filtering with the facing test, trimming, ear removal and largest component
    (step 1)."""
    mask = gaps.mask(bone.n_faces, gaps.facing(angle, delta))
    closest = float(gaps.gap.min()) if len(gaps.gap) else float("inf")
    facing = "" if angle >= 180 else f" and facing it within {angle:g} deg"
    _check(mask, cart, "distance filtering",
           f"no {names[0]} face within delta = {round(delta, 3)} mm of the {names[1]}"
           f"{facing}; the closest is {closest:.2f} mm away: are the bones in their natural "
           "relative position?")
    info: dict = {"filtered_area": _step_area(bone, mask)}
    region = trim(bone, mask, trim_width)
    _check(region, cart, "trimming", f"trim_width = {trim_width} mm removed all "
           f"{info['filtered_area']:.0f} mm^2 of the distance-filtered region")
    region = largest_component(bone, remove_ears(bone, region))
    _check(region, cart, "largest component", "no faces left after ear removal")
    return region, info


Shape = Callable[[BonePair, np.ndarray, dict, HipParams], tuple[np.ndarray, np.ndarray]]


def _cartilage(pair: BonePair, name: str, params: HipParams | None, joint: JointSpace | None,
               shape: Shape) -> Cartilage:
    """The steps both cartilages share: the attached region (step 1, its filter from the
    joint space unless ``delta`` is set), then ``shape`` gives the cartilage's faces and the
    part where the thickness is half the gap, then the thickness model (steps 3-4).
    ``params`` defaults to :class:`HipParams`; ``joint`` is estimated when not given."""
    hp = params or HipParams()
    js = joint or joint_space(pair, hp.joint)
    femoral = name == "femoral"
    p = hp.femoral if femoral else hp.acetabular
    bone, names = ((pair.femur, ("femur", "pelvis")) if femoral
                   else (pair.pelvis, ("pelvis", "femur")))
    tm = pair.timings
    t0 = time.perf_counter()
    delta = js.valley if p.delta is None else p.delta
    region, info = _attached_region(bone, pair.gaps(bone, delta), delta, p.facing_angle,
                                    p.trim_width, name, names)
    info["delta"] = float(delta)
    _add(tm, f"{name}: filter, trim", t0)
    faces, source = shape(pair, region, info, hp)
    t0 = time.perf_counter()
    th = hp.thickness
    if th.model == "taper":
        verts, t, from_gap = taper_thickness(bone, faces, source, pair.to_other(bone),
                                             p.thickness_factor, p.rim_thickness,
                                             th.rim_width, js.q95)
    else:
        verts, t, from_gap = paper_thickness(bone, faces, source, pair.to_other(bone),
                                             p.thickness_factor, p.blend_order,
                                             p.rim_thickness)
    _add(tm, f"{name}: thickness", t0)
    return Cartilage(name, bone, np.flatnonzero(faces), verts, pair.normals(bone)[verts], t,
                     from_gap, p, info)


def _grow_on_curvature(pair: BonePair, region: np.ndarray, info: dict, params: HipParams
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Femoral step 2: grow the region over the head while the curvature allows it."""
    femur, p = pair.femur, params.femoral
    info["initial_area"] = _step_area(femur, region)
    t0 = time.perf_counter()
    # curvature on the part of the femur the growth may reach
    seed_pts = femur.points[region_vertices(femur, region)]
    dnear, _ = cKDTree(seed_pts).query(femur.points, distance_upper_bound=p.growth_limit)
    zv = np.flatnonzero(np.isfinite(dnear))
    k1, k2 = principal_curvatures(femur, p.curvature_radius, vertices=zv)
    kv = np.full(femur.n_points, np.nan)
    kv[zv] = curvature_measure(k1, k2, p.curvature_measure)
    kf = kv[femur.faces].mean(axis=1)
    allowed = np.isfinite(kf) & (kf >= p.kappa_min) & (kf <= p.kappa_max)
    _add(pair.timings, "femoral: curvature", t0)
    grown = remove_ears(femur, grow(femur, region, allowed))
    info["grown_area"] = _step_area(femur, grown)
    info["head_curvature_median"] = float(np.nanmedian(kf[region]))
    return grown, region


def _extruded_part(pair: BonePair, region: np.ndarray, info: dict, params: HipParams
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Acetabular step 2: no growth; the whole region faces the head (taper model), or the
    extruded part is the region less a rim band (the paper's model)."""
    pelvis, p = pair.pelvis, params.acetabular
    info["region_area"] = _step_area(pelvis, region)
    if params.thickness.model == "taper":
        return region, region
    extrude = trim(pelvis, region, p.extrusion_trim_width)
    _check(extrude, "acetabular", "extrusion trimming",
           f"extrusion_trim_width = {p.extrusion_trim_width} mm removed the whole "
           f"{_step_area(pelvis, region):.0f} mm^2 region")
    info["extruded_area"] = _step_area(pelvis, extrude)
    return region, extrude


def femoral_cartilage(pair: BonePair, params: HipParams | None = None,
                      joint: JointSpace | None = None) -> Cartilage:
    """Generate the femoral cartilage: the femur faces facing the pelvis within the distance
    filter, grown over the head by curvature (stopping at the head-neck junction), half the
    gap thick where the bones face each other and extended from there over the rest.

    Parameters
    ----------
    pair : BonePair
        Femur (primary) and pelvis (secondary).
    params : HipParams, optional
    joint : JointSpace, optional
        The hip's joint space (estimated here when not given).
    """
    return _cartilage(pair, "femoral", params, joint, _grow_on_curvature)


def acetabular_cartilage(pair: BonePair, params: HipParams | None = None,
                         joint: JointSpace | None = None) -> Cartilage:
    """Generate the acetabular (pelvic) cartilage on ``pair.pelvis`` (secondary: the femur);
    see :func:`femoral_cartilage` for the arguments."""
    return _cartilage(pair, "acetabular", params, joint, _extruded_part)
