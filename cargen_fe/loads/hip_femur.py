"""The anatomical frame of a long bone with a spherical head (the femur), from its shape.

The frame is the one the hip contact forces of Bergmann et al. 2016 (PLoS ONE
11:e0155612) are given in, quoted in RWTHmediTEC/HipJointForceModel
(``createFemurCS_TFM_Bergmann2016.m``): "The origin of this coordinate system is located at
the centre of the femoral head. The +z axis points upward and is defined by the line
connecting the two points where the curved femoral mid-line intersected with the neck axis
(P1) and where it passes the intercondylar notch (P2). The +x axis points laterally and is
oriented parallel to the proximal contour of the condyles. The +y axis points in the
anterior direction."

How each piece is found (:func:`long_bone_frame`):

* **head centre**: a sphere fitted to the head's cartilage footprint;
* **shaft**: the bone is cut in 2 mm slabs across its long axis; the shaft is the longest run
  of slabs whose ring radius stays within 25 % of the run's median (below the trochanters, above
  the condyles); the shaft axis is the line through the slab centroids (fitted again on slabs
  cut across it). Fewer than ``min_shaft`` mm of shaft is an error;
* **neck axis**: from the head centre through the centroid of the bone surface within 1.3-1.5
  head radii of it (the neck is the only bone there);
* **z** (P1 to P2) where the distal femur is segmented: P1 the shaft axis point nearest the
  neck axis, P2 the centroid of the condyles; on a proximal femur, the shaft axis;
* **x**: the posterior condylar line where the condyles are segmented; else the hemipelvis's
  lateral axis across z (the femur taken in neutral rotation, as it is in the load data's
  neutral posture), or without a hemipelvis frame the lateral direction of the plane through
  the shaft axis and the head centre (the *neck plane*, turned from the condylar line by the
  femoral anteversion about z). ``details["neck_plane_to_x_deg"]`` is the measured angle
  between the neck plane and x;
* **y** = anterior: z x x or x x z, the sign told by the hemipelvis frame's anterior axis, by
  the socket's opening (which points anterior of the neck plane: acetabular plus femoral
  anteversion, both positive in healthy hips), and with the condyles by the neck (anterior of
  the condylar line). Every cue given must agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError, InputError
from ..geometry.fitting import fit_line, unit
from ..geometry.sphere import fit_sphere
from ..surface import Surface
from .frame import Frame, principal_axis

__all__ = ["long_bone_frame", "ShaftProfile", "shaft_profile", "MIN_SHAFT"]

#: Shaft (mm) below the trochanters that :func:`long_bone_frame` needs for the shaft axis.
MIN_SHAFT = 25.0

_SLAB = 2.0
#: Slabs whose ring radius is within this factor of the run's median belong to the shaft.
_SHAFT_SPREAD = 1.1
#: The neck shell, in head radii from the head centre.
_NECK_SHELL = (1.3, 1.5)
#: Below this |cos| between the socket's opening and the candidate anterior axis, the side
#: cannot be told (the opening lies within 3 degrees of the neck plane).
_MIN_CUE = 0.05


@dataclass(frozen=True)
class ShaftProfile:
    """A bone cut in slabs across an axis.

    Attributes
    ----------
    depth : (k,) float
        Each slab's mid-depth below the head centre along the axis (mm, positive distal).
    centroid : (k, 3) float
        Area-weighted centroid of the bone surface in the slab.
    radius : (k,) float
        Median distance of the slab's surface from its centroid, across the axis (mm).
    """

    depth: np.ndarray
    centroid: np.ndarray
    radius: np.ndarray


def shaft_profile(bone: Surface, centre: np.ndarray, axis: np.ndarray,
                  slab: float = _SLAB) -> ShaftProfile:
    """Cut ``bone`` in slabs of ``slab`` mm across ``axis`` from ``centre`` distally.

    Parameters
    ----------
    bone : Surface
    centre : (3,) float
        The head centre (depth 0).
    axis : (3,) float
        Unit axis pointing proximally (from the shaft to the head).
    slab : float
        Slab width (mm).
    """
    cen, area = bone.face_centroids, bone.face_areas
    depth = -(cen - centre) @ axis
    k = np.floor(depth / slab).astype(np.int64)
    keep = k >= 0
    k, cen_k, area_k = k[keep], cen[keep], area[keep]
    n = int(k.max()) + 1 if len(k) else 0
    wsum = np.bincount(k, weights=area_k, minlength=n)
    c = np.stack([np.bincount(k, weights=area_k * cen_k[:, i], minlength=n)
                  for i in range(3)], axis=1)
    ok = wsum > 0
    c[ok] = c[ok] / wsum[ok, None]
    r = np.full(n, np.nan)
    rel = cen_k - c[k]
    rad = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)
    order = np.argsort(k, kind="stable")
    bounds = np.searchsorted(k[order], np.arange(n + 1))
    for i in np.flatnonzero(ok):
        r[i] = float(np.median(rad[order[bounds[i]:bounds[i + 1]]]))
    idx = np.flatnonzero(ok)
    return ShaftProfile(depth=(idx + 0.5) * slab, centroid=c[idx], radius=r[idx])


def _shaft_run(prof: ShaftProfile, start: float) -> tuple[int, int, float]:
    """The longest run of slabs deeper than ``start`` whose radius stays within
    ``_SHAFT_SPREAD`` of the run's median: (first, last + 1, median radius)."""
    ok = np.flatnonzero(prof.depth > start)
    if len(ok) < 3:
        return 0, 0, float("nan")
    best = (0, 0, float("nan"))
    # the reference radius is taken over the thin part; candidates are tried from thin up
    for ref in np.unique(np.round(np.sort(prof.radius[ok])[: max(3, len(ok) // 2)], 1)):
        inside = (prof.radius <= ref * _SHAFT_SPREAD) & (prof.radius >= ref / _SHAFT_SPREAD)
        inside &= prof.depth > start
        i = 0
        while i < len(inside):
            if not inside[i]:
                i += 1
                continue
            j = i
            while j < len(inside) and inside[j]:
                j += 1
            if j - i > best[1] - best[0]:
                best = (i, j, float(np.median(prof.radius[i:j])))
            i = j
    return best


def _neck_axis(bone: Surface, centre: np.ndarray, radius: float) -> np.ndarray:
    cen, area = bone.face_centroids, bone.face_areas
    d = np.linalg.norm(cen - centre, axis=1)
    sel = (d > _NECK_SHELL[0] * radius) & (d < _NECK_SHELL[1] * radius)
    if area[sel].sum() <= 0:
        raise GeometryError(f"{bone.name}: no bone within {_NECK_SHELL[0]}-{_NECK_SHELL[1]} "
                            "head radii of the head centre (no neck found)")
    neck = (cen[sel] * area[sel, None]).sum(axis=0) / area[sel].sum()
    return unit(neck - centre)


def _perp(v: np.ndarray, z: np.ndarray) -> np.ndarray:
    return unit(v - (v @ z) * z)


def long_bone_frame(bone: Surface, head_points: np.ndarray, *,
                    opening: np.ndarray | None = None, reference: Frame | None = None,
                    min_shaft: float = MIN_SHAFT, name: str = "femur") -> Frame:
    """The femur's frame (Bergmann et al. 2016) from its shape.

    Parameters
    ----------
    bone : Surface
        The femur (mm).
    head_points : (n, 3) float
        Points on the femoral head (its cartilage footprint's vertices).
    opening : (3,) float, optional
        Unit direction out of the socket (the acetabulum's opening): tells anterior from
        posterior (see the module docstring).
    reference : Frame, optional
        The socket bone's frame (the hemipelvis's): its anterior axis tells anterior from
        posterior, and on a femur without condyles its lateral axis, across the shaft, is
        the x axis. Without ``opening`` and ``reference`` the condyles must be segmented.
    min_shaft : float
        Shaft length (mm) needed below the trochanters.
    name : str
        The bone's name for the frame and messages.

    Returns
    -------
    Frame
        ``details`` holds the head fit, the shaft length and radius, the neck-shaft angle,
        which axes were used, and the side cue.

    Raises
    ------
    InputError
        Less than ``min_shaft`` mm of shaft segmented.
    GeometryError
        No head, neck or shaft found, or anterior cannot be told from posterior.
    """
    head = fit_sphere(head_points)
    c, radius = head.centre, head.radius
    cen, area = bone.face_centroids, bone.face_areas
    axis = principal_axis(bone, c)
    start = 2.5 * radius
    for _ in range(3):
        prof = shaft_profile(bone, c, axis)
        i, j, r_shaft = _shaft_run(prof, start)
        if j - i < 3:
            break
        line = fit_line(prof.centroid[i:j])
        d = line.direction
        axis = d if (c - line.point) @ d > 0 else -d
    length = (j - i) * _SLAB if j > i else 0.0
    total = float(prof.depth.max() + _SLAB / 2) if len(prof.depth) else 0.0
    if length < min_shaft:
        raise InputError(
            f"{bone.name}: only {length:.0f} mm of {name} shaft is segmented below the "
            f"trochanters (the bone reaches {total:.0f} mm below the head centre); the "
            f"{name} frame needs at least {min_shaft:.0f} mm of shaft - segment the {name} "
            "further down, or give landmarks")
    shaft_pts = prof.centroid[i:j]
    shaft = fit_line(shaft_pts)
    s_dir = shaft.direction if (c - shaft.point) @ shaft.direction > 0 else -shaft.direction
    neck = _neck_axis(bone, c, radius)
    # P1: the shaft-axis point nearest the neck axis
    w0 = shaft.point - c
    b = float(s_dir @ neck)
    denom = 1.0 - b * b
    t_s = (b * (neck @ w0) - (s_dir @ w0)) / denom if denom > 1e-9 else 0.0
    p1 = shaft.point + t_s * s_dir
    neck_shaft = float(np.degrees(np.arccos(np.clip(neck @ s_dir, -1.0, 1.0))))
    details: dict = {"head_radius_mm": radius, "head_fit_sigma_mm": head.sigma,
                     "head_points": int(head.inliers.sum()), "shaft_length_mm": length,
                     "shaft_radius_mm": r_shaft, "shaft_fit_rms_mm": shaft.rms,
                     "bone_length_below_head_mm": total, "neck_shaft_angle_deg": neck_shaft,
                     "p1": p1}
    # the distal end: condyles where the bone goes on wider than the shaft below it
    end_depth = float(prof.depth[j - 1] + _SLAB / 2)
    depth_all = -(cen - c) @ s_dir
    distal = depth_all > end_depth + r_shaft
    has_condyles = bool(area[distal].sum() > 0 and np.nanmax(prof.radius[j:], initial=0.0)
                        > 1.6 * r_shaft and total - end_depth > 2.0 * r_shaft)
    details["condyles"] = has_condyles
    if has_condyles:
        p2 = (cen[distal] * area[distal, None]).sum(axis=0) / area[distal].sum()
        z = unit(p1 - p2)
        details["axis"] = "P1 (shaft axis at the neck axis) to P2 (the condyles' centroid)"
        details["shaft_to_straight_axis_deg"] = float(
            np.degrees(np.arccos(np.clip(z @ s_dir, -1.0, 1.0))))
    else:
        z = s_dir
        details["axis"] = "the shaft axis (the condyles are not segmented)"
    x_neck = _perp(p1 - c, z)
    y0 = np.cross(z, x_neck)
    cues = {}
    if reference is not None:
        cues[f"the {reference.bone}'s anterior axis"] = float(reference.axes[1] @ y0)
    if opening is not None:
        cues["the socket's opening"] = float(unit(np.asarray(opening, dtype=np.float64)) @ y0)
    if has_condyles:
        cues["the neck's anteversion"] = -float(neck @ y0)
    if not cues:
        raise GeometryError(f"{bone.name}: anterior cannot be told from posterior on a "
                            f"proximal {name} alone (give the socket or landmarks)")
    details["anterior_cues_cos"] = cues
    which, cue = next(iter(cues.items()))
    details["anterior_cue"] = which
    if abs(cue) < _MIN_CUE:
        raise GeometryError(f"{bone.name}: anterior cannot be told from posterior ({which} "
                            "lies within 3 degrees of the neck plane); give landmarks")
    sign = 1.0 if cue > 0 else -1.0
    against = [k for k, v in cues.items() if abs(v) >= _MIN_CUE and (v > 0) != (sign > 0)]
    if against:
        raise GeometryError(f"{bone.name}: {which} and {against[0]} disagree on which way is "
                            "anterior; check the bones belong together, or give landmarks")
    if has_condyles:
        x = _condylar_line(cen[distal], z, x_neck, -sign * y0)
        details["x"] = "the posterior condylar line"
    elif reference is not None:
        x = _perp(reference.axes[0], z)
        details["x"] = (f"the {reference.bone}'s lateral axis across the shaft (the condyles "
                        "are not segmented: the femur taken in neutral rotation)")
    else:
        x = x_neck
        details["x"] = "the neck plane (the condyles are not segmented)"
    details["neck_plane_to_x_deg"] = float(np.degrees(np.arccos(np.clip(x @ x_neck, -1, 1))))
    y = sign * np.cross(z, x)
    axes = np.stack([x, y, z])
    method = (f"{name} head sphere fit ({int(head.inliers.sum())} points, radius {radius:.1f} mm); "
              f"z: {details['axis']}; x: {details['x']}; anterior from "
              f"{details['anterior_cue']}")
    return Frame(bone=name, origin=c, axes=axes, method=method, details=details)


def _condylar_line(points: np.ndarray, z: np.ndarray, lateral: np.ndarray,
                   posterior: np.ndarray) -> np.ndarray:
    """The lateral direction of the line touching both condyles posteriorly (across z)."""
    x = lateral
    p = _perp(posterior, z)
    mid = points.mean(axis=0)
    for _ in range(4):
        side = (points - mid) @ x
        lat, med = points[side > 0], points[side <= 0]
        if len(lat) == 0 or len(med) == 0:
            raise GeometryError("the condyles could not be split into medial and lateral")
        a = lat[np.argmax(lat @ p)]
        b = med[np.argmax(med @ p)]
        x_new = _perp(a - b, z)
        if x_new @ lateral < 0:
            x_new = -x_new
        p = _perp(p - (p @ x_new) * x_new, z)
        if np.allclose(x_new, x, atol=1e-9):
            break
        x = x_new
    return x
