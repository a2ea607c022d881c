"""The cartilage of each side of a joint: the head's and the socket's, from the two bones.

The steps follow Moshfeghifar et al. - distance filtering, trimming, ear removal, largest
component, curvature-based growth on the head, extrusion by half the bone-to-bone distance
- with two changes that make the result fit every joint:

* the distance filter is the upper end of the joint's own joint space
  (:func:`~cargen_fe.cartilage.joint_space.estimate_joint_space`) unless ``delta`` is set, and
  a *facing test* keeps only the faces where the two bones face each other (both smoothed
  normals within ``facing_angle`` of the gap direction), which ends the socket's region at
  its rim, where the socket turns away from the head, whatever the joint space;
* the thickness is the taper model (:mod:`cargen_fe.cartilage.thickness`) unless
  ``thickness.model = "paper"``.

Each side's region comes from its *region rule* (:data:`SHAPES`, chosen by the side's
``region`` parameter): the hip's head grows by curvature (``curvature``) and its socket keeps
the facing region (``facing``); the shoulder's humeral head takes its whole articular surface
up to the anatomical neck (``sphere``) and the glenoid its whole face (``face``), see
:mod:`.shoulder`. The joint space is sampled on the head's facing faces or over the
socket's face (``joint_space.sample``), and the thickness model is ``taper``, ``paper`` or
``congruent`` (``thickness.model``).

Every footprint is made manifold before the thickness is computed
(:func:`~cargen_fe.geometry.regions.manifold_region`): where a footprint touches itself at a
vertex or across an edge the pinch is filled or cut off, so the closed cartilage surface has
no edge shared by four faces. :func:`smooth_rims` rebuilds both cartilages on bones cut
along smooth rims (``rim.smooth``).

Widths are in mm (see :mod:`.params`). Each step that leaves nothing raises
:class:`~cargen_fe.errors.CartilageError` naming the step and the numbers.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from ..errors import CartilageError, GeometryError
from ..geometry.curvature import curvature_measure, principal_curvatures
from ..geometry.distance import SurfaceDistance, within_reach
from ..geometry.regions import (
    grow,
    largest_component,
    manifold_region,
    region_vertices,
    remove_ears,
    trim,
)
from ..geometry.rim import rim_smoothness, smooth_rim_cut
from ..joints import Side
from ..surface import Surface
from .joint_space import FacingGaps, JointSpace, estimate_joint_space
from .model import Cartilage
from .pair import BonePair
from .params import CartilageParams, JointSpaceParams
from .shoulder import face_joint_space, head_sphere, socket_face
from .thickness import (
    congruent_head_thickness,
    congruent_socket_thickness,
    paper_thickness,
    taper_thickness,
)

__all__ = ["BonePair", "joint_space", "side_cartilage", "head_cartilage", "socket_cartilage",
           "distance_filter", "SHAPES", "congruent_sphere", "cartilage_on", "smooth_rims"]

log = logging.getLogger(__name__)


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


def joint_space(pair: BonePair, params: JointSpaceParams | CartilageParams | None = None
                ) -> JointSpace:
    """The joint space (see :func:`~cargen_fe.cartilage.joint_space.estimate_joint_space`):
    from the faces of the head's bone that face the socket's (``joint_space.sample =
    "head_facing"``), or over the socket's articular face (``"socket_face"``,
    :func:`~.shoulder.face_joint_space`).

    Parameters
    ----------
    pair : BonePair
    params : JointSpaceParams or CartilageParams, optional
        A joint-space section alone is completed with the joint's preset (the socket's face
        needs the head's and the socket's region parameters).
    """
    if isinstance(params, CartilageParams):
        full = params
    else:
        full = CartilageParams.for_joint(pair.joint.name)
        if params is not None:
            full = replace(full, joint_space=params)
    p = full.joint_space
    with pair.timed("joint space"):
        if p.sample == "socket_face":
            return face_joint_space(pair, full)
        return estimate_joint_space(pair.gaps(pair.head, p.reach), pair.head.face_areas,
                                    facing_angle=p.facing_angle, bandwidth=p.bandwidth,
                                    valley_fraction=p.valley_fraction, touch_gap=p.touch_gap,
                                    reach=p.reach, names=(pair.head.name, pair.socket.name))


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


Shape = Callable[[BonePair, np.ndarray, dict, CartilageParams], tuple[np.ndarray, np.ndarray]]


def _grow_on_curvature(pair: BonePair, region: np.ndarray, info: dict,
                       params: CartilageParams) -> tuple[np.ndarray, np.ndarray]:
    """The head's step 2: grow the region over the head while the curvature allows it."""
    bone, p = pair.head, params.head
    info["initial_area"] = _step_area(bone, region)
    with pair.timed(f"{pair.joint.head.cartilage}: curvature"):
        # curvature on the part of the bone the growth may reach
        seed_pts = bone.points[region_vertices(bone, region)]
        dnear, _ = cKDTree(seed_pts).query(bone.points, distance_upper_bound=p.growth_limit)
        zv = np.flatnonzero(np.isfinite(dnear))
        k1, k2 = principal_curvatures(bone, p.curvature_radius, vertices=zv)
        kv = np.full(bone.n_points, np.nan)
        kv[zv] = curvature_measure(k1, k2, p.curvature_measure)
        kf = kv[bone.faces].mean(axis=1)
        allowed = np.isfinite(kf) & (kf >= p.kappa_min) & (kf <= p.kappa_max)
    grown = remove_ears(bone, grow(bone, region, allowed))
    info["grown_area"] = _step_area(bone, grown)
    info["head_curvature_median"] = float(np.nanmedian(kf[region]))
    return grown, region


def _extruded_part(pair: BonePair, region: np.ndarray, info: dict, params: CartilageParams
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The socket's step 2: no growth; the whole region faces the head (taper model), or the
    extruded part is the region less a rim band (the paper's model)."""
    bone, p = pair.socket, params.socket
    name = pair.joint.socket.cartilage
    info["region_area"] = _step_area(bone, region)
    if params.thickness.model != "paper":
        return region, region
    extrude = trim(bone, region, p.extrusion_trim_width)
    _check(extrude, name, "extrusion trimming",
           f"extrusion_trim_width = {p.extrusion_trim_width} mm removed the whole "
           f"{_step_area(bone, region):.0f} mm^2 region")
    info["extruded_area"] = _step_area(bone, extrude)
    return region, extrude


def _articular_sphere(pair: BonePair, region: np.ndarray, info: dict,
                      params: CartilageParams) -> tuple[np.ndarray, np.ndarray]:
    """The head's step 2 for a spherical head (``region = "sphere"``): the articular surface
    up to the anatomical neck (:func:`~.shoulder.head_sphere`); the attached region within
    it is where the bones face each other."""
    bone = pair.head
    info["initial_area"] = _step_area(bone, region)
    with pair.timed(f"{pair.joint.head.cartilage}: head sphere"):
        head = head_sphere(pair, params)
    info.update(head.info(bone.face_areas))
    source = region & head.region
    _check(source, pair.joint.head.cartilage, "head sphere",
           f"the {info['articular_area']:.0f} mm^2 articular surface found holds none of the "
           f"{info['initial_area']:.0f} mm^2 where the bones face each other")
    return head.region, source


def _socket_face(pair: BonePair, region: np.ndarray, info: dict, params: CartilageParams
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The socket's step 2 for a socket in front of a spherical head (``region = "face"``):
    its whole articular face (:func:`~.shoulder.socket_face`); the attached region within
    it is where the bones face each other."""
    bone = pair.socket
    info["region_area"] = _step_area(bone, region)
    with pair.timed(f"{pair.joint.socket.cartilage}: face"):
        face = socket_face(pair, params)
    info["face_area"] = _step_area(bone, face)
    source = region & face
    if not source.any():  # the thickness models need a facing part; the face is one
        source = face
    return face, source


#: The step 2 of each side's shape, by region rule (the side's ``region`` parameter).
SHAPES: dict[str, dict[str, Shape]] = {
    "head": {"curvature": _grow_on_curvature, "sphere": _articular_sphere},
    "socket": {"facing": _extruded_part, "face": _socket_face},
}


def congruent_sphere(pair: BonePair, params: CartilageParams, space: JointSpace
                     ) -> tuple[np.ndarray, float, float]:
    """The congruent model's articulating sphere: the head's sphere
    (:func:`~.shoulder.head_sphere`) grown by the head's cartilage, ``head.thickness_factor``
    x the median joint space.

    Returns
    -------
    centre : (3,) float
    radius : float
        The head's radius plus ``t_head`` (mm).
    t_head : float
        The head's cartilage thickness (mm).
    """
    head = head_sphere(pair, params)
    t_head = params.head.thickness_factor * space.median
    return head.sphere.centre, head.sphere.radius + t_head, t_head


def _thickness(pair: BonePair, s: Side, faces: np.ndarray, source: np.ndarray,
               params: CartilageParams, js: JointSpace
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
    """Steps 3-4: the side's thickness by ``thickness.model``: vertices, thickness,
    ``from_gap``, extrusion directions, what to record."""
    bone = pair.head if s.shape == "head" else pair.socket
    p = params.head if s.shape == "head" else params.socket
    th = params.thickness
    if th.model == "taper":
        verts, t, from_gap = taper_thickness(bone, faces, source, pair.to_other(bone),
                                             p.thickness_factor, p.rim_thickness,
                                             th.rim_width, js.q95)
        return verts, t, from_gap, pair.normals(bone)[verts], {}
    if th.model == "paper":
        verts, t, from_gap = paper_thickness(bone, faces, source, pair.to_other(bone),
                                             p.thickness_factor, p.blend_order,
                                             p.rim_thickness)
        return verts, t, from_gap, pair.normals(bone)[verts], {}
    centre, radius, t_head = congruent_sphere(pair, params, js)
    info = {"congruent_radius": float(radius), "head_thickness": float(t_head)}
    if s.shape == "head":
        verts, t, from_gap = congruent_head_thickness(bone, faces, source, t_head,
                                                      p.rim_thickness, th.rim_width)
        return verts, t, from_gap, pair.normals(bone)[verts], info
    cap = max(js.q95 - t_head, p.rim_thickness)
    info["socket_cap"] = float(cap)
    verts, t, from_gap, directions = congruent_socket_thickness(
        bone, faces, pair.to_other(bone), centre, radius, p.thickness_factor, cap,
        p.rim_thickness, th.rim_width)
    return verts, t, from_gap, directions, info


def side_cartilage(pair: BonePair, side: str | Side, params: CartilageParams | None = None,
                   space: JointSpace | None = None) -> Cartilage:
    """Generate the cartilage of one side of the joint.

    The steps both sides share: the attached region (step 1, its filter from the joint
    space unless ``delta`` is set), then the side's region rule (:data:`SHAPES`; the hip's
    head: grown over the head by curvature, stopping at the head-neck junction; the hip's
    socket: the facing region) gives the cartilage's faces and the part where the bones
    face each other, then the thickness model (steps 3-4).

    Parameters
    ----------
    pair : BonePair
    side : {"head", "socket"} or Side
    params : CartilageParams, optional
        Default: the joint's preset.
    space : JointSpace, optional
        The joint space (estimated here when not given).
    """
    s = side if isinstance(side, Side) else pair.joint.side(side)
    hp = params or CartilageParams.for_joint(pair.joint.name)
    js = space or joint_space(pair, hp)
    p = hp.head if s.shape == "head" else hp.socket
    bone = pair.head if s.shape == "head" else pair.socket
    other = pair.other(bone)
    name = s.cartilage
    with pair.timed(f"{name}: filter, trim"):
        delta = js.valley if p.delta is None else p.delta
        region, info = _attached_region(bone, pair.gaps(bone, delta), delta, p.facing_angle,
                                        p.trim_width, name, (bone.name, other.name))
        info["delta"] = float(delta)
    faces, source = SHAPES[s.shape][p.region](pair, region, info, hp)
    faces = manifold_region(bone, faces)
    _check(faces, name, "manifold footprint", "no faces left after removing its pinches")
    return cartilage_on(pair, s, faces, source & faces, hp, js, info)


def cartilage_on(pair: BonePair, side: str | Side, faces: np.ndarray, source: np.ndarray,
                 params: CartilageParams, space: JointSpace, info: dict | None = None
                 ) -> Cartilage:
    """The cartilage of one side on the given faces of its bone (steps 3-4: the thickness).

    Parameters
    ----------
    pair : BonePair
        The bones; the cartilage lies on ``pair.head`` or ``pair.socket`` as ``side`` says.
    side : {"head", "socket"} or Side
    faces : (m,) bool
        The footprint: faces of that bone.
    source : (m,) bool
        The part of it where the thickness is half the gap.
    params : CartilageParams
    space : JointSpace
    info : dict, optional
        Kept in the cartilage's ``info``, with the source faces (``"source_faces"``).
    """
    s = side if isinstance(side, Side) else pair.joint.side(side)
    p = params.head if s.shape == "head" else params.socket
    bone = pair.head if s.shape == "head" else pair.socket
    name = s.cartilage
    with pair.timed(f"{name}: thickness"):
        verts, t, from_gap, directions, tinfo = _thickness(pair, s, faces, source, params,
                                                           space)
        info = {**(info or {}), **tinfo, "source_faces": np.flatnonzero(source)}
    return Cartilage(name, bone, np.flatnonzero(faces), verts, directions, t, from_gap, p,
                     info)


def smooth_rims(pair: BonePair, head: Cartilage, socket: Cartilage,
                params: CartilageParams, space: JointSpace
                ) -> tuple[BonePair, Cartilage, Cartilage]:
    """Both cartilages rebuilt on bones cut along their footprints' smooth rims.

    Each bone is cut along the smoothed rim of its cartilage's footprint
    (:func:`~cargen_fe.geometry.rim.smooth_rim_cut` with ``params.rim``); the footprint is
    then the faces inside it, and the thickness is computed again on the cut bones (the
    half gap on the faces that lie in the old source faces).

    Parameters
    ----------
    pair : BonePair
    head, socket : Cartilage
        The head's and the socket's cartilage built on ``pair``.
    params : CartilageParams
        Resolved (the derived values filled in).
    space : JointSpace

    Returns
    -------
    pair : BonePair
        The cut head and socket bones: *the* bones from here on.
    head, socket : Cartilage
        Their ``info["rim"]`` has the areas before and after, the rim's smoothness before
        and after, and what the cut did.
    """
    r = params.rim
    cuts = []
    for c in (head, socket):
        with pair.timed(f"{c.name}: smooth rim"):
            mask = np.zeros(c.bone.n_faces, dtype=bool)
            mask[c.footprint] = True
            try:
                cut = smooth_rim_cut(c.bone, mask, r.smoothing, snap=r.snap)
            except GeometryError as exc:
                raise CartilageError(f"{c.name} cartilage: smooth rim: {exc} (rim.smooth = "
                                     "false keeps the rim on whole bone triangles)") from None
        cuts.append((c, mask, cut))
    new = BonePair(cuts[0][2].surface, cuts[1][2].surface, pair.joint, pair.timings)
    out = []
    for side, (c, mask, cut) in zip((pair.joint.head, pair.joint.socket), cuts, strict=True):
        src = np.zeros(c.bone.n_faces, dtype=bool)
        src[c.info["source_faces"]] = True
        rim = {"area_before": cut.area_before, "area_after": cut.area_after,
               "max_move": cut.max_move,
               "before": rim_smoothness(c.bone, mask).to_dict(),
               "after": rim_smoothness(cut.surface, cut.region).to_dict(),
               **{k: v for k, v in cut.info.items() if k != "seconds"}}
        info = {k: v for k, v in c.info.items() if k != "source_faces"}
        out.append(cartilage_on(new, side, cut.region, cut.map_region(src), params, space,
                                {**info, "rim": rim}))
    log.info("smooth rims: %s %.0f -> %.0f mm^2, %s %.0f -> %.0f mm^2", head.name,
             cuts[0][2].area_before, cuts[0][2].area_after, socket.name,
             cuts[1][2].area_before, cuts[1][2].area_after)
    return new, out[0], out[1]


def head_cartilage(pair: BonePair, params: CartilageParams | None = None,
                   space: JointSpace | None = None) -> Cartilage:
    """The head's cartilage (see :func:`side_cartilage`)."""
    return side_cartilage(pair, "head", params, space)


def socket_cartilage(pair: BonePair, params: CartilageParams | None = None,
                     space: JointSpace | None = None) -> Cartilage:
    """The socket's cartilage (see :func:`side_cartilage`)."""
    return side_cartilage(pair, "socket", params, space)
