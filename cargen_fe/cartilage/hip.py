"""Femoral and acetabular cartilage from the femur and pelvis surfaces.

The steps follow Moshfeghifar et al. (distance filtering, trimming, ear removal, largest
component, curvature-based growth on the femur, extrusion by half the bone-to-bone distance,
biharmonic blending to the rim); widths are in mm (see :mod:`.params`). Each step that leaves
nothing raises :class:`~cargen_fe.errors.CartilageError` naming the step and the numbers.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..errors import CartilageError
from ..geometry.blend import blend
from ..geometry.curvature import curvature_measure, principal_curvatures
from ..geometry.distance import SurfaceDistance, WindingNumbers
from ..geometry.normals import smooth_vertex_normals
from ..geometry.regions import (
    boundary_vertices,
    grow,
    largest_component,
    region_vertices,
    remove_ears,
    trim,
)
from ..surface import Surface
from .model import Cartilage
from .params import AcetabularParams, FemoralParams

__all__ = ["BonePair", "femoral_cartilage", "acetabular_cartilage", "distance_filter"]

log = logging.getLogger(__name__)


@dataclass
class BonePair:
    """Two bones with their distance trees, built once and shared by both cartilages."""

    femur: Surface
    pelvis: Surface
    timings: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = time.perf_counter()
        self.to_femur = SurfaceDistance(self.femur)
        self.to_pelvis = SurfaceDistance(self.pelvis)
        self.timings["distance trees"] = time.perf_counter() - t

    def to_other(self, bone: Surface) -> SurfaceDistance:
        return self.to_pelvis if bone is self.femur else self.to_femur

    def winding(self, bone: Surface, query: np.ndarray) -> np.ndarray:
        """(q,) float winding numbers of points with respect to ``bone`` (cached tree)."""
        key = "femur" if bone is self.femur else "pelvis"
        cache = self.__dict__.setdefault("_wn", {})
        if key not in cache:
            cache[key] = WindingNumbers(bone)
        return cache[key](query)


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
    # cheap bound first: distance to the nearest vertex of `other` exceeds the true distance
    # by at most the longest edge of `other`
    dv, _ = cKDTree(other.points).query(c, distance_upper_bound=delta + other.edge_lengths.max())
    cand = np.flatnonzero(np.isfinite(dv))
    mask = np.zeros(bone.n_faces, dtype=bool)
    if len(cand) == 0:
        closest = float(cKDTree(other.points).query(c)[0].min())
        return mask, closest
    d, _, _ = to_other(c[cand])
    mask[cand[d <= delta]] = True
    return mask, float(d.min())


def _check(mask: np.ndarray, cart: str, step: str, detail: str) -> None:
    if not mask.any():
        raise CartilageError(f"{cart} cartilage: step '{step}' left no faces ({detail})")


def _attached_region(bone: Surface, other: Surface, to_other: SurfaceDistance, delta: float,
                     trim_width: float, cart: str, names: tuple[str, str]
                     ) -> tuple[np.ndarray, dict]:
    """Distance filtering, trimming, ear removal and largest component (step 1)."""
    mask, closest = distance_filter(bone, other, to_other, delta)
    _check(mask, cart, "distance filtering",
           f"no {names[0]} face within delta = {delta} mm of the {names[1]}; the closest is "
           f"{closest:.2f} mm away: are the bones in their natural relative position?")
    info: dict = {"filtered_area": _step_area(bone, mask)}
    region = trim(bone, mask, trim_width)
    _check(region, cart, "trimming", f"trim_width = {trim_width} mm removed all "
           f"{info['filtered_area']:.0f} mm^2 of the distance-filtered region")
    region = remove_ears(bone, region)
    region = largest_component(bone, region)
    _check(region, cart, "largest component", "no faces left after ear removal")
    return region, info


def _thickness_field(bone: Surface, region: np.ndarray, extrude: np.ndarray,
                     to_other: SurfaceDistance, factor: float, order: int,
                     rim: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thickness over ``region``: factor x distance on ``extrude`` vertices, blended to 0 on
    the region boundary, then blunted to ``rim``."""
    verts = region_vertices(bone, region)
    ext_v = region_vertices(bone, extrude)
    bnd = boundary_vertices(bone, region)
    ext_v = np.setdiff1d(ext_v, bnd)
    d, _, _ = to_other(bone.points[ext_v])
    t_ext = factor * d
    known = np.r_[ext_v, bnd]
    vals = np.r_[t_ext, np.zeros(len(bnd))]
    field_ = blend(bone, region, known, vals, k=order)
    t = field_[verts]
    t = np.maximum(np.nan_to_num(t, nan=0.0), rim)
    is_ext = np.isin(verts, ext_v)
    return verts, t, is_ext


def _cartilage(pair: BonePair, name: str, p: FemoralParams | AcetabularParams,
               shape: Callable[[BonePair, np.ndarray, dict], tuple[np.ndarray, np.ndarray]]
               ) -> Cartilage:
    """The steps both cartilages share: the attached region (step 1), then ``shape`` gives
    the cartilage's faces and the extruded part, then extrusion and blending (steps 3-4)."""
    femoral = name == "femoral"
    bone, other = (pair.femur, pair.pelvis) if femoral else (pair.pelvis, pair.femur)
    to_other = pair.to_other(bone)
    tm = pair.timings
    t0 = time.perf_counter()
    region, info = _attached_region(bone, other, to_other, p.delta, p.trim_width, name,
                                    ("femur", "pelvis") if femoral else ("pelvis", "femur"))
    tm[f"{name}: filter, trim"] = time.perf_counter() - t0
    faces, extrude = shape(pair, region, info)
    t0 = time.perf_counter()
    normals = smooth_vertex_normals(bone)
    verts, t, is_ext = _thickness_field(bone, faces, extrude, to_other, p.thickness_factor,
                                        p.blend_order, p.rim_thickness)
    tm[f"{name}: extrude, blend"] = time.perf_counter() - t0
    return Cartilage(name, bone, np.flatnonzero(faces), verts, normals[verts], t, is_ext, p,
                     info)


def femoral_cartilage(pair: BonePair, params: FemoralParams | None = None) -> Cartilage:
    """Generate the femoral cartilage: the femur faces near the pelvis, trimmed, grown over
    the head by curvature (stopping at the head-neck junction), extruded by half the gap on
    the initial region and blended to the rim.

    Parameters
    ----------
    pair : BonePair
        Femur (primary) and pelvis (secondary).
    params : FemoralParams, optional
    """
    p = params or FemoralParams()

    def grow_on_curvature(pair: BonePair, region: np.ndarray, info: dict
                          ) -> tuple[np.ndarray, np.ndarray]:
        """Step 2: grow the region over the head while the curvature allows it."""
        femur = pair.femur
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
        pair.timings["femoral: curvature"] = time.perf_counter() - t0
        grown = remove_ears(femur, grow(femur, region, allowed))
        info["grown_area"] = _step_area(femur, grown)
        info["head_curvature_median"] = float(np.nanmedian(kf[region]))
        return grown, region

    return _cartilage(pair, "femoral", p, grow_on_curvature)


def acetabular_cartilage(pair: BonePair, params: AcetabularParams | None = None) -> Cartilage:
    """Generate the acetabular (pelvic) cartilage on ``pair.pelvis`` (secondary: the femur):
    no growth; the extruded part is the attached region less a rim band."""
    p = params or AcetabularParams()

    def trim_for_extrusion(pair: BonePair, region: np.ndarray, info: dict
                           ) -> tuple[np.ndarray, np.ndarray]:
        pelvis = pair.pelvis
        extrude = trim(pelvis, region, p.extrusion_trim_width)
        _check(extrude, "acetabular", "extrusion trimming",
               f"extrusion_trim_width = {p.extrusion_trim_width} mm removed the whole "
               f"{_step_area(pelvis, region):.0f} mm^2 region")
        info["region_area"] = _step_area(pelvis, region)
        info["extruded_area"] = _step_area(pelvis, extrude)
        return region, extrude

    return _cartilage(pair, "acetabular", p, trim_for_extrusion)
