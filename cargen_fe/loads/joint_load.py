"""A joint's load for one subject: frames from its meshed bones, forces in newtons, the seat.

:func:`joint_frames` finds the anatomical frames of a model's two bones (from the meshed
bones and the cartilage bases, or from landmarks); :func:`resolve_load` turns load cases (in
% body weight or newtons, in a bone's frame) and a body mass into force vectors in the scan's
coordinates, one per phase; :func:`seat_distance` measures how far the driven bone must move
along the first force before the cartilages touch.

**Posture.** A case gives the force in one bone's frame (:class:`~.cases.LoadCase`
``frame``); the joint angles of its instant are not in the load data (:mod:`.cases`), so no
bone is posed: the force is applied in that bone's frame with the bone as scanned. Relative
to that bone (and its cartilage) the force is then as measured; relative to the other bone it
is turned by the difference between the scanned posture and the activity's (the scanned
posture's angles are reported, :attr:`JointLoad.scan_posture`). With rigid bones and force
control, the driven bone takes the position that balances the force (it translates; its
rotations are held).

**Which bone is pushed.** The data's force acts on the head (from the socket). The model
holds one bone and drives the other (:class:`~cargen_fe.joints.Joint`): a driven socket bone
is pushed with the force itself, a driven head bone with its opposite.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import GeometryError, InputError
from ..geometry.fitting import unit
from ..geometry.rays import distances_along
from ..joints import Joint, get_joint
from ..layout import Layout
from ..part import Part
from ..records import Record
from ..surface import Surface
from ..topology import boundary_faces, drop_unused
from . import hip_frames, shoulder
from .cases import LoadCase
from .frame import Frame, socket_opening
from .frame_rules import FrameRule
from .landmarks import Landmarks, place_landmarks

__all__ = ["JointFrames", "LoadPhase", "JointLoad", "joint_frames", "bone_frames",
           "resolve_load",
           "custom_case", "check_body_mass", "seat_distance", "Seat", "BODY_MASS_RANGE",
           "GRAVITY", "FRAME_RULES", "part_surface"]

#: Body masses accepted (kg): an adult's, with a wide margin.
BODY_MASS_RANGE = (25.0, 250.0)
#: Standard gravity (m/s^2), body weight = mass x GRAVITY.
GRAVITY = 9.80665
#: The interference (mm) added to the measured gap when seating the driven bone.
SEAT_INTERFERENCE = 0.05


def check_body_mass(kg: Any, where: str = "") -> float:
    """``kg`` as a float within :data:`BODY_MASS_RANGE`, else InputError naming ``where``."""
    at = f"{where}: " if where else ""
    try:
        m = float(kg)
    except (TypeError, ValueError):
        raise InputError(f"{at}body mass {kg!r} is not a number (kg)") from None
    lo, hi = BODY_MASS_RANGE
    if not lo <= m <= hi:
        raise InputError(f"{at}body mass {m:g} kg is outside {lo:g}-{hi:g} kg (an adult's); "
                         "give the subject's mass in kilograms")
    return m


def part_surface(part: Part) -> Surface:
    """The outer surface of a volumetric part (its boundary triangles)."""
    faces, _ = boundary_faces(part.cells, part.cell_type, part.n_points, quads="split")
    points, faces, _ = drop_unused(part.points, faces)
    return Surface(points, faces, name=part.name)


@dataclass(frozen=True)
class JointFrames(Record):
    """The frames of a model's two bones.

    Attributes
    ----------
    head, socket : Frame
        The head bone's and the socket bone's frames used.
    shape : dict of str to Frame
        The frames from the shape, by bone (equal to ``head``/``socket`` unless landmarks
        gave those).
    notes : tuple of str
        How they were found and how landmark frames compare with the shape's.
    """

    head: Frame
    socket: Frame
    shape: dict[str, Frame] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def by_bone(self) -> dict[str, Frame]:
        return {self.head.bone: self.head, self.socket.bone: self.socket}


#: Frame rules by name (:attr:`cargen_fe.joints.Joint.frames`), from the joints' anatomy
#: modules.
FRAME_RULES: dict[str, FrameRule] = {**hip_frames.RULES, **shoulder.RULES}


def _rule(name: str, joint: Joint) -> FrameRule:
    if name not in FRAME_RULES:
        raise InputError(f"the {joint.name}'s frames ({name or 'none'}) are not "
                         "implemented; its load cases cannot be applied")
    return FRAME_RULES[name]


def _by_name(parts: Mapping[str, Part] | Sequence[Part]) -> dict[str, Part]:
    return dict(parts) if isinstance(parts, Mapping) else {p.name: p for p in parts}


def joint_frames(parts: Mapping[str, Part] | Sequence[Part], layout: Layout,
                 landmarks: Landmarks | None = None) -> JointFrames:
    """The anatomical frames of a joint model's two bones (see :func:`bone_frames`), from
    its meshed parts: the bones' outer surfaces and the cartilages' bases.

    Parameters
    ----------
    parts : mapping of str to Part, or sequence of Part
        The meshed model (with ``<bone>_bone`` and ``<bone>_cart`` parts).
    layout : Layout
        A joint's layout.
    landmarks : Landmarks, optional

    Raises
    ------
    InputError
        Not a joint's model, too little shaft, a landmark set incomplete or off the bones.
    GeometryError
        A shape feature not found.
    """
    if layout.joint is None:
        raise InputError(f"the {layout.name} model is a gap layer on its own: it has no "
                         "joint load")
    joint = get_joint(layout.joint)
    parts = _by_name(parts)
    hs, ss = joint.head, joint.socket
    for p in (hs.bone_part, hs.cart_part, ss.bone_part, ss.cart_part):
        if p not in parts:
            raise InputError(f"the {joint.name} model has no part {p!r}")
    hc, sc = parts[hs.cart_part], parts[ss.cart_part]
    return bone_frames(joint, part_surface(parts[hs.bone_part]),
                       part_surface(parts[ss.bone_part]),
                       hc.points[np.unique(hc.surfaces["base"])],
                       sc.points[np.unique(sc.surfaces["base"])], landmarks)


def bone_frames(joint: Joint, head_bone: Surface, socket_bone: Surface, head_points: np.ndarray,
                socket_points: np.ndarray, landmarks: Landmarks | None = None) -> JointFrames:
    """The anatomical frames of a joint's two bones.

    From the shape, by the joint's frame rules (:attr:`~cargen_fe.joints.Joint.frames`):
    the socket bone's first, then the head bone's with it as reference. With landmarks, the
    frames the rules build from them (:attr:`.FrameRule.landmarks`) replace the shape's, and
    the notes give the angle between the two.

    Parameters
    ----------
    joint : Joint
    head_bone, socket_bone : Surface
    head_points, socket_points : (n, 3) float
        Points on the head and on the socket (the cartilages' footprints).
    landmarks : Landmarks, optional

    Raises
    ------
    InputError, GeometryError
        See :func:`joint_frames`.
    """
    hs, ss = joint.head, joint.socket
    _, opening, _, _ = socket_opening(socket_points)
    socket_rule, head_rule = _rule(joint.frames[1], joint), _rule(joint.frames[0], joint)
    s_shape = socket_rule.shape(socket_bone, socket_points, name=ss.bone)
    h_shape = head_rule.shape(head_bone, head_points, s_shape, opening, hs.bone)
    head, socket = h_shape, s_shape
    notes: list[str] = []
    if landmarks is not None:
        marks = place_landmarks(landmarks, {hs.bone: head_bone, ss.bone: socket_bone})
        notes.append(f"landmarks {marks.path}: {marks.note}")
        rules = ((ss, socket_rule, s_shape), (hs, head_rule, h_shape))
        if all(rule.landmarks is None for _, rule, _ in rules):
            raise InputError(f"landmark frames are not implemented for the {joint.name}")
        found: dict[str, Frame] = {}
        for side, rule, shape in rules:
            fr = rule.landmarks(marks, shape) if rule.landmarks is not None else None
            if fr is not None:
                found[side.bone] = fr
                notes.append(f"{side.bone} frame from the landmarks "
                             f"{'+'.join(fr.landmarks)}: {fr.angle_to(shape):.1f} degrees "
                             "from the shape's")
        if not found:
            needs = ", ".join(f"the {side.bone} needs {rule.needs}" for side, rule, _ in rules
                              if rule.landmarks is not None)
            raise InputError(f"{marks.path}: no complete landmark set for a frame: {needs}")
        head, socket = found.get(hs.bone, h_shape), found.get(ss.bone, s_shape)
    if head.side != socket.side:
        raise GeometryError(f"the {hs.bone} frame is a {head.side} one and the {ss.bone}'s a "
                            f"{socket.side} one: the bones are not one joint, or the "
                            "landmarks are of the other side")
    return JointFrames(head=head, socket=socket, shape={hs.bone: h_shape, ss.bone: s_shape},
                       notes=tuple(notes))


@dataclass(frozen=True)
class LoadPhase(Record):
    """One load step: a case and its force for this subject.

    Attributes
    ----------
    name : str
        The case (or ``custom``).
    activity : str
    force_bw : (3,) float or None
        The case's components (% BW, the frame named by ``frame``); None for a load given in N.
    frame : str
        The bone whose frame the components are in (or ``scan``).
    force_n : (3,) float
        The force on the head bone, scan coordinates (N).
    push_n : (3,) float
        The force the model applies to its driven bone (N): ``force_n`` when the socket bone
        is driven, its opposite when the head bone is.
    magnitude_source, direction_source, note : str
    """

    name: str
    activity: str
    force_bw: tuple[float, float, float] | None
    frame: str
    force_n: np.ndarray
    push_n: np.ndarray
    magnitude_source: str = ""
    direction_source: str = ""
    note: str = ""

    JSON_EXTRA = ("magnitude_n",)

    @property
    def magnitude_n(self) -> float:
        return float(np.linalg.norm(self.force_n))


@dataclass(frozen=True)
class JointLoad(Record):
    """A subject's load: its frames, body weight and the phases.

    Attributes
    ----------
    joint : str
    body_mass_kg : float or None
        None for loads given in N only.
    body_weight_n : float or None
    frames : JointFrames
    phases : tuple of LoadPhase
    posture : str
        How the posture is treated (see the module docstring).
    scan_posture : dict of str to float
        The head bone's frame relative to the socket bone's as scanned: flexion, adduction,
        internal rotation (degrees; approximate decomposition, for reporting).
    """

    joint: str
    body_mass_kg: float | None
    body_weight_n: float | None
    frames: JointFrames
    phases: tuple[LoadPhase, ...]
    posture: str
    scan_posture: dict[str, float] = field(default_factory=dict)

    def scenario_values(self, seat: float) -> dict[str, Any]:
        """The scenario ``[load]`` values of this load (force control, one step a phase)."""
        return {"load.control": "force",
                "load.phases": [[float(c) for c in p.push_n] for p in self.phases],
                "load.phase_names": [p.name for p in self.phases], "load.seat": float(seat)}


def custom_case(vector: Sequence[float], frame: str = "head", units: str = "bw",
                name: str = "custom") -> tuple[str, np.ndarray, str]:
    """A load given by its vector: ``(frame, components, units)`` checked.

    Parameters
    ----------
    vector : (3,) float
        The force on the head bone: % BW or N.
    frame : str
        ``head`` / the head bone's name (its frame, lateral-anterior-superior), ``socket`` /
        the socket bone's name, or ``scan``.
    units : {"bw", "N"}
    """
    try:
        v = np.array([float(c) for c in vector], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"load vector {vector!r}: need three numbers") from None
    if v.shape != (3,) or not np.isfinite(v).all() or not np.linalg.norm(v) > 0:
        raise InputError(f"load vector {list(vector)!r}: need three finite numbers, not all 0")
    if units.lower() not in ("bw", "%bw", "n"):
        raise InputError(f"load units {units!r}: 'bw' (% body weight) or 'N'")
    return frame, v, "bw" if units.lower() in ("bw", "%bw") else "N"


def _frame_named(frames: JointFrames, joint: Joint, name: str) -> Frame | None:
    if name in ("head", joint.head.bone):
        return frames.head
    if name in ("socket", joint.socket.bone):
        return frames.socket
    if name == "scan":
        return None
    raise InputError(f"load frame {name!r}: '{joint.head.bone}', '{joint.socket.bone}' or "
                     "'scan'")


def _angles(head: Frame, socket: Frame) -> dict[str, float]:
    x, y, z = socket.axes
    zf, yf = head.axes[2], head.axes[1]
    deg = np.degrees
    return {"flexion_deg": float(deg(np.arctan2(-(zf @ y), zf @ z))),
            "adduction_deg": float(deg(np.arctan2(zf @ x, zf @ z))),
            "internal_rotation_deg": float(deg(np.arctan2(-(yf @ x), yf @ y)))}


def resolve_load(cases: Sequence[LoadCase | tuple[str, np.ndarray, str]],
                 frames: JointFrames, layout: Layout, body_mass_kg: float | None = None,
                 ) -> JointLoad:
    """The subject's load: each case's force in N in scan coordinates.

    Parameters
    ----------
    cases : sequence
        :class:`~.cases.LoadCase` objects, or custom loads from :func:`custom_case`; one
        phase each, in order.
    frames : JointFrames
    layout : Layout
        The joint's layout (which bone is driven).
    body_mass_kg : float, optional
        Needed for cases in % BW (checked with :func:`check_body_mass`).

    Raises
    ------
    InputError
        No case, a body mass missing or out of range, or a case of another joint.
    """
    if not cases:
        raise InputError("no load case given")
    joint = get_joint(layout.joint or "")
    needs_bw = any(c.per_body_weight if isinstance(c, LoadCase) else c[2] == "bw"
                   for c in cases)
    mass = bw = None
    if body_mass_kg is not None or needs_bw:
        if body_mass_kg is None:
            raise InputError("the load cases are in % body weight: give the subject's body "
                             "mass (--body-mass KG, or the cohort column body_mass_kg)")
        mass = check_body_mass(body_mass_kg)
        bw = mass * GRAVITY
    sign = 1.0 if joint.loaded is joint.socket else -1.0
    phases = []
    for c in cases:
        if isinstance(c, LoadCase):
            if c.joint != joint.name:
                raise InputError(f"load case {c.name!r} is a {c.joint} case, not a "
                                 f"{joint.name} one")
            cf = frames.head if c.frame == "head" else frames.socket
            f = cf.to_scan(c.force_n(bw))
            phases.append(LoadPhase(c.name, c.activity, c.force if c.per_body_weight else None,
                                    cf.bone, f, sign * f, c.magnitude_source,
                                    c.direction_source, c.note))
            continue
        frame_name, v, units = c
        fr = _frame_named(frames, joint, frame_name)
        comp = v * bw / 100.0 if units == "bw" and bw is not None else v
        f = fr.to_scan(comp) if fr is not None else comp
        comps = (float(v[0]), float(v[1]), float(v[2])) if units == "bw" else None
        phases.append(LoadPhase(f"custom{len(phases) + 1}" if len(cases) > 1 else "custom",
                                "custom load", comps, fr.bone if fr is not None else "scan",
                                f, sign * f, "given by the user", "given by the user"))
    for ph in phases:
        fr_ = frames.by_bone().get(ph.frame)
        if fr_ is not None and fr_.details.get("side_assumed") and abs(
                float(fr_.from_scan(ph.force_n)[1])) > 1e-6 * ph.magnitude_n:
            raise InputError(f"load {ph.name!r} has an anterior component in the {ph.frame} "
                             f"frame, but the {ph.frame}'s side is not known from its shape "
                             f"({fr_.details.get('side_cue')}); give the load in the scan's "
                             "frame (--load-frame scan)")
    if all(p.frame == frames.socket.bone for p in phases):
        posture = (f"the force is applied in the {frames.socket.bone} frame with the "
                   f"{joint.head.bone} as scanned: its direction does not depend on the "
                   f"scanned posture, where the head meets the {joint.socket.cartilage} "
                   "does")
    else:
        posture = (f"the force is applied in the {frames.head.bone} frame with the "
                   f"{joint.head.bone} as scanned (not posed to the activity: the joint "
                   "angles of the instants are not in the load data); relative to the "
                   f"{joint.socket.bone} it is turned by the difference between the scanned "
                   "posture and the activity's")
    return JointLoad(joint=joint.name, body_mass_kg=mass, body_weight_n=bw, frames=frames,
                     phases=tuple(phases), posture=posture,
                     scan_posture=_angles(frames.head, frames.socket))


@dataclass(frozen=True)
class Seat(Record):
    """How far the driven bone moves along the first force before the cartilages touch.

    Attributes
    ----------
    gap_mm : float
        The smallest distance along the force from the driven side's articulating surface
        to the other's (0 where they touch).
    seat_mm : float
        ``gap_mm`` plus :data:`SEAT_INTERFERENCE`: the seat step's displacement.
    rays_hit : int
        Vertices whose ray met the other surface.
    """

    gap_mm: float
    seat_mm: float
    rays_hit: int


def seat_distance(parts: Mapping[str, Part] | Sequence[Part], layout: Layout,
                  push: np.ndarray) -> Seat:
    """The seat of a force-controlled model (see :class:`Seat`).

    Rays from the driven cartilage's top surface along ``push`` (the driven bone's force)
    onto the held cartilage's top.

    Raises
    ------
    GeometryError
        No ray meets the other cartilage (the force points away from the joint).
    """
    joint = get_joint(layout.joint or "")
    parts = _by_name(parts)
    driven = parts[joint.loaded.cart_part]
    held = parts[joint.fixed.cart_part]
    top_h = held.surfaces["top"]
    surf = Surface(held.points, top_h, name=held.name)
    pts = driven.points[np.unique(driven.surfaces["top"])]
    d = unit(np.asarray(push, dtype=np.float64))
    r = distances_along(pts, d, surf)
    hit = np.isfinite(r.ahead)
    if not hit.any():
        raise GeometryError(f"the force on the {joint.loaded.bone} points away from the "
                            f"joint: no ray from {driven.name} along it meets {held.name}")
    gap = max(float(r.ahead[hit].min()), 0.0)
    return Seat(gap_mm=gap, seat_mm=gap + SEAT_INTERFERENCE, rays_hit=int(hit.sum()))
