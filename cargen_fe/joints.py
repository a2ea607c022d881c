"""Joint presets: the names and roles of a joint's bones, cartilages and model parts.

A :class:`Joint` says what every stage of the chain needs to know about a joint without any
geometry: its two :class:`Side`\\ s (the convex *head* and the concave *socket*), each with the
bone's name, the cartilage's name and the bone's boundary role in the FE model (``fixed`` or
``loaded``), the parameter preset and scenario template the joint starts from, and the
:class:`GapLayer`\\ s that belong with it (layers that fill a gap joint next to it, such as the
hip's sacroiliac joint). Every file name, part name, contact name and measure key of a model
is derived from these names, so one chain serves every joint:

=============  =======================  ========================
               hip (:data:`HIP`)        shoulder (:data:`SHOULDER`)
=============  =======================  ========================
head           femur, femoral, fixed    humerus, humeral, loaded
socket         pelvis, acetabular,      scapula, glenoid, fixed
               loaded
parts          femur_bone, femur_cart,  humerus_bone, humerus_cart,
               pelvis_cart, pelvis_bone scapula_cart, scapula_bone
scenario       hip_stance.toml          shoulder_compression.toml
gap layers     sacroiliac, pubic        none
=============  =======================  ========================

A gap layer meshed on its own (``cargen-fe gap``) has no joint: its bones are called
``primary`` and ``secondary`` (:data:`PRIMARY`, :data:`SECONDARY`).

Examples
--------
>>> from cargen_fe.joints import get_joint
>>> hip = get_joint("hip")
>>> hip.parts
('femur_bone', 'femur_cart', 'pelvis_cart', 'pelvis_bone')
>>> hip.fixed.bone, hip.loaded.cartilage
('femur', 'acetabular')
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, TypeVar

from .errors import InputError

T = TypeVar("T")

__all__ = ["Side", "GapLayer", "Joint", "HIP", "SHOULDER", "JOINTS", "GAP_LAYERS",
           "get_joint", "get_gap_layer", "PRIMARY", "SECONDARY", "bone_part", "cart_part",
           "SHAPES", "BOUNDARIES", "SUPPORTS"]

#: A side's shape: the convex head or the concave socket.
SHAPES = ("head", "socket")
#: A bone's boundary role in the model.
BOUNDARIES = ("fixed", "loaded")
#: How a bone's boundary node set is chosen (see :func:`cargen_fe.meshing.node_sets.support_nodes`):
#: ``shaft_end`` the end of the bone's long axis away from the joint, ``far_side`` the slab
#: farthest from the joint through the bone's centroid, ``against_load`` the slab farthest
#: from the joint against the load direction.
SUPPORTS = ("shaft_end", "far_side", "against_load")

#: The bone names of a gap layer meshed on its own.
PRIMARY = "primary"
SECONDARY = "secondary"


def bone_part(bone: str) -> str:
    """The model part of a bone: ``"femur"`` -> ``"femur_bone"``."""
    return f"{bone}_bone"


def cart_part(bone: str) -> str:
    """The model part of the cartilage on a bone: ``"femur"`` -> ``"femur_cart"``."""
    return f"{bone}_cart"


@dataclass(frozen=True)
class Side:
    """One side of a joint.

    Attributes
    ----------
    bone : str
        The bone's name, used in file names (``femur.ply``), part names (``femur_bone``,
        ``femur_cart``), contact names (``femur_tie``) and messages.
    cartilage : str
        The cartilage's name, used in file names (``femoral_cartilage.ply``), parameter
        sections (``[femoral]``) and measure keys.
    shape : {"head", "socket"}
        The convex head (its cartilage grows over the head by curvature) or the concave
        socket.
    boundary : {"fixed", "loaded"}
        The bone's role in the FE model: held (node set ``fixed``) or driven (``load``).
    support : str
        How the boundary node set is chosen (:data:`SUPPORTS`).
    label : str
        The bone as a person names it, for help texts (``"hemipelvis"``).
    """

    bone: str
    cartilage: str
    shape: Literal["head", "socket"]
    boundary: Literal["fixed", "loaded"]
    support: str
    label: str = ""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES or self.boundary not in BOUNDARIES:
            raise ValueError(f"side {self.bone}: shape {self.shape!r} / boundary "
                             f"{self.boundary!r} not in {SHAPES} / {BOUNDARIES}")
        if self.support not in SUPPORTS:
            raise ValueError(f"side {self.bone}: support {self.support!r} not in {SUPPORTS}")

    @property
    def bone_part(self) -> str:
        """The name of this side's bone part (``femur_bone``)."""
        return bone_part(self.bone)

    @property
    def cart_part(self) -> str:
        """The name of this side's cartilage part (``femur_cart``)."""
        return cart_part(self.bone)

    @property
    def tie(self) -> str:
        """The name of the tie between the cartilage's base and the bone."""
        return f"{self.bone}_tie"

    @property
    def node_set(self) -> str:
        """The bone's boundary node set: ``fixed`` or ``load``."""
        return "fixed" if self.boundary == "fixed" else "load"


@dataclass(frozen=True)
class GapLayer:
    """A layer that fills a gap joint between two bones (thickness factor 1).

    Attributes
    ----------
    name : str
        The layer, used in parameter sections (``[sacroiliac]``), file names and messages.
    primary, secondary : str
        The bones in a joint's model: the layer's base lies on the primary (a bone of the
        joint), its top on the secondary (an extra bone the joint's model then holds).
    part : str
        The layer's model part.
    primary_label, secondary_label : str
        The bones as a person names them, for help texts.
    trim_width : float
        The layer's default rim trim (mm along the surface).
    in_joint_model : bool
        The layer can be added to its joint's model (``run --sacrum``); otherwise it is made
        and meshed on its own only.
    """

    name: str
    primary: str
    secondary: str
    part: str
    primary_label: str
    secondary_label: str
    trim_width: float = 0.0
    in_joint_model: bool = True

    @property
    def ties(self) -> tuple[tuple[str, str], ...]:
        """``(contact name, layer surface)`` of the layer's two ties: base and top."""
        short = self.part.removesuffix("_cart")
        return ((f"{short}_{self.primary}_tie", "base"), (f"{short}_{self.secondary}_tie", "top"))


@dataclass(frozen=True)
class Joint:
    """A joint preset (see the module docstring).

    Attributes
    ----------
    name : str
        ``--joint NAME``.
    head, socket : Side
    scenario : str
        The scenario template in ``cargen_fe.templates`` the joint's model starts from.
    gap_layers : tuple of GapLayer
        Layers that may be added to the joint's model (``run --sacrum``) or made on their
        own (``cargen-fe gap``).
    description : str
    frames : tuple of (str, str)
        How the anatomical frames of the head's and the socket's bone are found, from their
        shape and from landmarks (:data:`cargen_fe.loads.joint_load.FRAME_RULES`): the
        frames the load cases of the joint are given in (empty: the joint has no frames, so
        no load cases).
    landmarks : tuple of (str, tuple of str)
        The landmark labels the joint's frames use, each with its synonyms (normalised:
        upper case, letters and digits), read by :func:`cargen_fe.loads.landmarks.canonical`.
    inner_landmarks : tuple of str
        Those of them that lie inside a bone (a centre), not on its surface.
    """

    name: str
    head: Side
    socket: Side
    scenario: str
    gap_layers: tuple[GapLayer, ...] = ()
    description: str = ""
    frames: tuple[str, str] = ("", "")
    landmarks: tuple[tuple[str, tuple[str, ...]], ...] = ()
    inner_landmarks: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.head.shape != "head" or self.socket.shape != "socket":
            raise ValueError(f"joint {self.name}: head and socket sides have the wrong shapes")
        if {self.head.boundary, self.socket.boundary} != set(BOUNDARIES):
            raise ValueError(f"joint {self.name}: one side must be fixed and one loaded")

    @property
    def sides(self) -> tuple[Side, Side]:
        """The head side and the socket side."""
        return (self.head, self.socket)

    @property
    def fixed(self) -> Side:
        """The side whose bone is held (the hip: the femur)."""
        return self.head if self.head.boundary == "fixed" else self.socket

    @property
    def loaded(self) -> Side:
        """The side whose bone is driven (the hip: the pelvis)."""
        return self.socket if self.head.boundary == "fixed" else self.head

    @property
    def bones(self) -> tuple[str, str]:
        """The bone names, head first (``('femur', 'pelvis')``)."""
        return (self.head.bone, self.socket.bone)

    @property
    def cartilages(self) -> tuple[str, str]:
        """The cartilage names, head first (``('femoral', 'acetabular')``)."""
        return (self.head.cartilage, self.socket.cartilage)

    @property
    def parts(self) -> tuple[str, str, str, str]:
        """The model parts in the order they are meshed and written."""
        return (self.head.bone_part, self.head.cart_part, self.socket.cart_part,
                self.socket.bone_part)

    def side(self, key: str) -> Side:
        """The side named by its shape, bone or cartilage name."""
        for s in self.sides:
            if key in (s.shape, s.bone, s.cartilage, s.bone_part, s.cart_part):
                return s
        sides = ", ".join(f"{s.shape} = {s.bone} / {s.cartilage}" for s in self.sides)
        raise InputError(f"joint {self.name}: no side {key!r} (sides: {sides})")

    def gap_layer(self, name: str) -> GapLayer:
        """The gap layer ``name`` of this joint (:class:`~cargen_fe.errors.InputError`
        when it has none)."""
        for g in self.gap_layers:
            if g.name == name:
                return g
        have = ", ".join(g.name for g in self.gap_layers) or "none"
        raise InputError(f"joint {self.name} has no gap layer {name!r} (it has: {have})")

    def order_bones(self, bones: Mapping[str, T] | Sequence[T]) -> dict[str, T]:
        """``bones`` keyed by the joint's bone names, in the model's order: the head's bone,
        the socket's, then gap layers' secondary bones (``sacrum``).

        Parameters
        ----------
        bones : mapping or sequence
            By bone name or role (``head``, ``socket``), or the two bones in that order.

        Raises
        ------
        InputError
            A bone missing, or one that belongs to no layer of this joint.
        """
        if not isinstance(bones, Mapping):
            items = list(bones)
            if len(items) != 2:
                raise InputError(f"the {self.name} needs two bones, the {self.head.bone} and "
                                 f"the {self.socket.bone}; got {len(items)}")
            bones = {"head": items[0], "socket": items[1]}
        out: dict[str, T] = {}
        for s in self.sides:
            given = [k for k in (s.bone, s.shape) if k in bones]
            if not given:
                raise InputError(f"the {self.name} needs the {s.bone} ({s.shape}); got "
                                 f"{', '.join(bones) or 'no bones'}")
            out[s.bone] = bones[given[0]]
        extra = [k for k in bones if k not in (*self.bones, "head", "socket")]
        for g in self.gap_layers:
            if g.in_joint_model and g.secondary in extra:
                out[g.secondary] = bones[g.secondary]
                extra.remove(g.secondary)
        if extra:
            raise InputError(f"the {self.name} has no bone {extra[0]!r} (bones: "
                             f"{', '.join(self.bones)}"
                             + "".join(f", {g.secondary} with the {g.name} layer"
                                       for g in self.gap_layers if g.in_joint_model) + ")")
        return out

    def layers_for(self, bones: Iterable[str]) -> list[GapLayer]:
        """The gap layers a model of these bones has (those whose secondary is among them)."""
        names = set(bones)
        return [g for g in self.gap_layers if g.in_joint_model and g.secondary in names]

    def with_layer(self, secondary: str) -> GapLayer | None:
        """The gap layer whose secondary bone is ``secondary`` (``"sacrum"``), if any."""
        return next((g for g in self.gap_layers if g.secondary == secondary), None)


SACROILIAC = GapLayer("sacroiliac", "pelvis", "sacrum", "si_cart", "hemipelvis (ilium)",
                      "sacrum")
PUBIC = GapLayer("pubic", "pelvis", "pelvis_right", "pubic_cart", "left hemipelvis",
                 "right hemipelvis", trim_width=1.5, in_joint_model=False)

#: The hip: the femoral head in the acetabulum; the paper's stance holds the distal femur
#: and pushes the pelvis.
HIP = Joint(
    "hip",
    head=Side("femur", "femoral", "head", "fixed", "shaft_end", "femur"),
    socket=Side("pelvis", "acetabular", "socket", "loaded", "against_load", "hemipelvis"),
    scenario="hip_stance.toml", gap_layers=(SACROILIAC, PUBIC),
    description="femoral head in the acetabulum (femur + hemipelvis)",
    frames=("femur", "hemipelvis"),
    # the labels of the RWTH hip tools (RWTHmediTEC/HipJointForceModel's OrthoLoad landmark
    # files) and of the VSD manual landmarks (Fischer et al. 2019/2020), with synonyms:
    # HJC femoral head centre, P1 femoral mid-line at the neck axis and P2 intercondylar
    # notch (Bergmann et al. 2016), MPC / LPC posterior condyles, MEC / LEC epicondyles,
    # ASIS / PSIS anterior / posterior superior iliac spines, PT pubic tubercle
    landmarks=(("HJC", ("FHC", "HC")), ("P1", ()), ("P2", ("ICN", "NOTCH")), ("MPC", ("PMC",)),
               ("LPC", ("PLC",)), ("MEC", ("ME", "MEPI")), ("LEC", ("LE", "LEPI")),
               ("ASIS", ()), ("PSIS", ()), ("PT", ())),
    inner_landmarks=("HJC", "P1"))

#: The shoulder (glenohumeral joint): the humeral head on the glenoid; the scapula is held
#: far from the glenoid and the humerus is pushed into it.
SHOULDER = Joint(
    "shoulder",
    head=Side("humerus", "humeral", "head", "loaded", "shaft_end", "humerus"),
    socket=Side("scapula", "glenoid", "socket", "fixed", "far_side", "scapula"),
    scenario="shoulder_compression.toml",
    description="humeral head on the glenoid (humerus + scapula)",
    frames=("humerus", "scapula"))

#: The joints by name (``--joint``).
JOINTS = {j.name: j for j in (HIP, SHOULDER)}
#: Every gap layer by name (``cargen-fe gap --layer``).
GAP_LAYERS = {g.name: g for j in JOINTS.values() for g in j.gap_layers}


def _named(table: Mapping[str, T], name: str, kind: str) -> T:
    try:
        return table[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown {kind} {name!r}; {kind}s: {', '.join(table)}") from None


def get_joint(name: str | Joint) -> Joint:
    """The preset named ``name`` (a :class:`Joint` is returned as it is).

    Raises
    ------
    InputError
        Naming the joints there are.
    """
    return name if isinstance(name, Joint) else _named(JOINTS, name, "joint")


def get_gap_layer(name: str | GapLayer) -> GapLayer:
    """The gap layer named ``name`` (a :class:`GapLayer` is returned as it is); an unknown
    name raises :class:`~cargen_fe.errors.InputError` naming the layers there are."""
    return name if isinstance(name, GapLayer) else _named(GAP_LAYERS, name, "gap layer")
