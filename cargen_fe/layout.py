"""The layout of a model: which bones and layers it has, how they are tied and loaded.

One :class:`Layout` describes every model the chain makes, by name only: the bones (each a
tetrahedral part, with its boundary role), the layers on them (the joint's two cartilages and
any gap layers, each a wedge part), the ties between layers and bones, and the sliding
contact between the two cartilages. The mesher, the ``.feb`` writer, the pre-solve checks
and the results all read it, so a joint, a joint with a gap layer and a gap layer on its
own are the same code.

* :func:`joint_layout` - a joint's model, optionally with gap layers. A gap layer on the
  joint's loaded bone passes the load on: its secondary bone is driven instead (the hip with
  the sacrum is driven through the sacroiliac joint).
* :func:`gap_layout` - a gap layer on its own: ``primary`` held, ``secondary`` driven.

Examples
--------
>>> from cargen_fe.joints import SHOULDER
>>> lay = joint_layout(SHOULDER)
>>> lay.parts
('humerus_bone', 'humerus_cart', 'scapula_cart', 'scapula_bone')
>>> [t.name for t in lay.ties], lay.sliding
(['humerus_tie', 'scapula_tie'], ('humerus_cart', 'scapula_cart'))
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .errors import InputError
from .joints import (
    GAP_LAYERS,
    JOINTS,
    PRIMARY,
    SECONDARY,
    GapLayer,
    Joint,
    bone_part,
    get_gap_layer,
    get_joint,
)

__all__ = ["BoneSpec", "LayerSpec", "TieSpec", "Layout", "joint_layout", "gap_layout",
           "layout_of", "layout_matching", "known_layouts", "FOOTPRINT"]

#: The surface of a bone part under the first layer on it (further layers on the same bone
#: add ``<layer part prefix>_footprint``, e.g. ``si_footprint``).
FOOTPRINT = "footprint"


@dataclass(frozen=True)
class BoneSpec:
    """A bone of the model: its name, part, boundary role and node-set rule."""

    bone: str
    part: str
    boundary: str | None  # "fixed", "loaded" or None (free: held through its ties)
    support: str | None

    @property
    def node_set(self) -> str | None:
        return {"fixed": "fixed", "loaded": "load"}.get(self.boundary or "")


@dataclass(frozen=True)
class LayerSpec:
    """A layer of the model: a joint cartilage (``kind`` head or socket) or a gap layer."""

    name: str  # the cartilage's name (Side.cartilage) or the gap layer's
    part: str
    bone: str  # the bone its base lies on
    kind: str  # "head", "socket" or "gap"
    footprint: str  # the surface of the bone part under it
    secondary: str | None = None  # gap layers: the bone its top lies on


@dataclass(frozen=True)
class TieSpec:
    """A tie: the layer part's surface tied to the bone part's surface."""

    name: str
    layer_part: str
    layer_surface: str
    bone_part: str
    bone_surface: str


@dataclass(frozen=True)
class Layout:
    """The parts of a model and how they are joined (see the module docstring).

    Attributes
    ----------
    name : str
        ``"hip"``, ``"hip+sacroiliac"``, or a gap layer's name on its own.
    joint : str or None
        The joint preset (None for a gap layer on its own).
    bones, layers, ties : tuples of specs
    sliding : (str, str) or None
        The cartilage parts of the sliding contact (head first).
    """

    name: str
    joint: str | None
    bones: tuple[BoneSpec, ...]
    layers: tuple[LayerSpec, ...]
    ties: tuple[TieSpec, ...]
    sliding: tuple[str, str] | None

    @property
    def parts(self) -> tuple[str, ...]:
        """The part names in the order they are meshed and written: the joint's head bone,
        its cartilages, its socket bone, then each gap layer and its secondary bone (a gap
        layer on its own: primary bone, layer, secondary bone)."""
        by_bone = {b.bone: b.part for b in self.bones}
        out: list[str] = []
        joint_layers = [la for la in self.layers if la.kind != "gap"]
        if joint_layers:
            head, socket = joint_layers
            out += [by_bone[head.bone], head.part, socket.part, by_bone[socket.bone]]
        for la in self.layers:
            if la.kind == "gap":
                if by_bone[la.bone] not in out:
                    out.append(by_bone[la.bone])
                out += [la.part, by_bone[la.secondary or ""]]
        return tuple(out)

    @property
    def roles(self) -> dict[str, str]:
        """Part -> material role (``bone`` or ``cartilage``)."""
        out = {b.part: "bone" for b in self.bones}
        out.update({la.part: "cartilage" for la in self.layers})
        return {p: out[p] for p in self.parts}

    def bone(self, name: str) -> BoneSpec:
        """The bone called ``name`` (its bone or part name); ``KeyError`` when absent."""
        for b in self.bones:
            if name in (b.bone, b.part):
                return b
        raise KeyError(name)

    def layer(self, name: str) -> LayerSpec:
        """The layer called ``name`` (its name or part name); ``KeyError`` when absent."""
        for la in self.layers:
            if name in (la.name, la.part):
                return la
        raise KeyError(name)

    @property
    def fixed(self) -> BoneSpec:
        """The held bone."""
        return next(b for b in self.bones if b.boundary == "fixed")

    @property
    def loaded(self) -> BoneSpec:
        """The driven bone."""
        return next(b for b in self.bones if b.boundary == "loaded")

    def layers_on(self, bone: str) -> list[LayerSpec]:
        """The layers whose base lies on ``bone``, in layout order."""
        return [la for la in self.layers if la.bone == bone]

    def requirements(self) -> dict[str, tuple[tuple[str, ...], tuple[str, ...]]]:
        """Part -> (surfaces, node sets) the model needs of it."""
        need: dict[str, tuple[list[str], list[str]]] = {p: ([], []) for p in self.parts}
        for la in self.layers:
            need[la.part][0].extend(["base", "top"])
        for b in self.bones:
            need[b.part][0].extend(la.footprint for la in self.layers_on(b.bone))
            if b.node_set:
                need[b.part][1].append(b.node_set)
        for t in self.ties:
            if t.bone_surface not in need[t.bone_part][0]:
                need[t.bone_part][0].append(t.bone_surface)
        return {p: (tuple(dict.fromkeys(s)), tuple(n)) for p, (s, n) in need.items()}


def _footprint_name(layer_part: str, first: bool) -> str:
    return FOOTPRINT if first else f"{layer_part.removesuffix('_cart')}_{FOOTPRINT}"


def joint_layout(joint: str | Joint, gap_layers: Sequence[str | GapLayer] = ()) -> Layout:
    """The model of a joint (see the module docstring).

    Raises
    ------
    InputError
        A gap layer that does not belong with the joint.
    """
    j = get_joint(joint)
    layers_in = [j.gap_layer(g if isinstance(g, str) else g.name) for g in gap_layers]
    bones: dict[str, BoneSpec] = {
        s.bone: BoneSpec(s.bone, s.bone_part, s.boundary, s.support) for s in j.sides}
    layers = [LayerSpec(s.cartilage, s.cart_part, s.bone, s.shape, FOOTPRINT) for s in j.sides]
    ties = [TieSpec(s.tie, s.cart_part, "base", s.bone_part, FOOTPRINT) for s in j.sides]
    for g in layers_in:
        if not g.in_joint_model:
            raise InputError(f"gap layer {g.name}: made and meshed on its own only "
                             "(cargen-fe gap), not in the joint's model")
        if g.primary not in bones:
            raise InputError(f"gap layer {g.name}: its primary bone {g.primary} is not a bone "
                             f"of the {j.name}")
        prim = bones[g.primary]
        fp = _footprint_name(g.part, first=False)
        sec = BoneSpec(g.secondary, bone_part(g.secondary), None, None)
        if prim.boundary == "loaded":  # the load comes through the layer
            sec = BoneSpec(g.secondary, bone_part(g.secondary), "loaded", prim.support)
            bones[g.primary] = BoneSpec(prim.bone, prim.part, None, None)
        bones[g.secondary] = sec
        layers.append(LayerSpec(g.name, g.part, g.primary, "gap", fp, g.secondary))
        (tb, sb), (tt, st) = g.ties
        ties += [TieSpec(tb, g.part, sb, prim.part, fp),
                 TieSpec(tt, g.part, st, bone_part(g.secondary), FOOTPRINT)]
    name = "+".join([j.name, *(g.name for g in layers_in)])
    return Layout(name, j.name, tuple(bones.values()), tuple(layers), tuple(ties),
                  (j.head.cart_part, j.socket.cart_part))


def gap_layout(layer: str | GapLayer) -> Layout:
    """A gap layer on its own: the ``primary`` bone held, the ``secondary`` driven."""
    g = get_gap_layer(layer)
    prim = BoneSpec(PRIMARY, bone_part(PRIMARY), "fixed", "against_load")
    sec = BoneSpec(SECONDARY, bone_part(SECONDARY), "loaded", "against_load")
    short = g.part.removesuffix("_cart")
    ties = (TieSpec(f"{short}_{PRIMARY}_tie", g.part, "base", prim.part, FOOTPRINT),
            TieSpec(f"{short}_{SECONDARY}_tie", g.part, "top", sec.part, FOOTPRINT))
    return Layout(g.name, None, (prim, sec),
                  (LayerSpec(g.name, g.part, PRIMARY, "gap", FOOTPRINT, SECONDARY),), ties, None)


def layout_of(name: str) -> Layout:
    """The layout a mesh folder records by name (``"hip"``, ``"hip+sacroiliac"``,
    ``"sacroiliac"``)."""
    head, *rest = name.split("+")
    try:
        return joint_layout(head, rest)
    except InputError:
        if rest:
            raise
        return gap_layout(head)


def known_layouts() -> list[Layout]:
    """Every layout the presets make: each joint alone and with each gap layer whose primary
    is one of its bones, and each gap layer on its own."""
    out = []
    for j in JOINTS.values():
        out.append(joint_layout(j))
        out += [joint_layout(j, [g]) for g in j.gap_layers if g.in_joint_model]
    out += [gap_layout(g) for g in GAP_LAYERS.values()]
    return out


def layout_matching(part_names: Iterable[str]) -> Layout | None:
    """The layout whose parts are exactly ``part_names`` (in any order), or None."""
    names = set(part_names)
    return next((lay for lay in known_layouts() if set(lay.parts) == names), None)
