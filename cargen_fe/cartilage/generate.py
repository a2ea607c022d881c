"""Cartilage generation for a joint, end to end: two cleaned bones in, both cartilages out.

1. Distance trees, the optional rest-position correction (``joint_space.target_gap``), the
   overlap check.
2. The joint space (:func:`~.sides.joint_space`); joints outside what the method handles are
   refused here (:func:`~.joint_space.check_joint_space`); the values left to the joint are
   derived from it (:meth:`~.params.CartilageParams.resolve`).
3. Both cartilages (:mod:`.sides`), then the local repair of the bones over their footprints
   and two rings (:mod:`.bone_repair`); when the repair moved a vertex, steps 2-3 are redone
   on the repaired bones (at most three rounds).
4. With ``rim.smooth`` both bones are cut along the smoothed rims of the footprints and the
   cartilages rebuilt on the cut bones (:func:`~.sides.smooth_rims`).
5. The non-penetrating interface (split at the head's articulating sphere with the
   ``congruent`` thickness model); with ``repair.enabled``, where a closed surface crosses
   itself over the repaired bone (a bone that overhangs), its extrusion is turned and
   lowered there, or the footprint's faces there are dropped (:mod:`.folds`), and the
   interface made again; the exact checks of both closed surfaces (:mod:`.checks`: edge-
   and vertex-manifold, no self-intersection), the measures.

The joint's preset (:meth:`~.params.CartilageParams.for_joint`) chooses the rules: the hip's
defaults, or the shoulder's (:mod:`.shoulder`: the humeral head's articular surface up to the
anatomical neck, the whole glenoid face, the joint space over the glenoid face, the congruent
thickness model).

The result, :class:`JointCartilage`, is also what a cartilage folder reads back as
(:func:`~.store.read_cartilage_dir`) and what the mesher takes: the bones by name and the
layers on them - the joint's two cartilages and any gap layers (:func:`with_gap_layer`), or
a gap layer on its own (:func:`gap_layer_cartilage`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import CartilageError, InputError
from ..geometry.distance import within_reach
from ..geometry.regions import largest_component, manifold_region
from ..joints import PRIMARY, SECONDARY, Joint, Side, get_joint
from ..layout import Layout, gap_layout, joint_layout
from ..surface import Surface
from .bone_repair import JointRepair, repair_joint_bones
from .checks import GapChecks, check_closed_surface
from .folds import resolve_folds
from .gap import GapCartilage
from .interface import InterfaceReport, inside_mask, resolve_interface
from .joint_space import JointSpace, check_joint_space, rest_position
from .measures import (
    CartilageMeasures,
    GapMeasures,
    cartilage_measures,
    contact_area,
    format_table,
)
from .model import Cartilage
from .params import DERIVED, CartilageParams, GapParams
from .sides import (
    BonePair,
    cartilage_on,
    congruent_sphere,
    joint_space,
    side_cartilage,
    smooth_rims,
)

__all__ = ["JointCartilage", "GapResult", "generate_cartilage", "check_bone_overlap",
           "with_gap_layer", "gap_layer_cartilage"]

log = logging.getLogger(__name__)

#: Rounds of region finding and bone repair (the second normally confirms the first).
REPAIR_ROUNDS = 3
#: Rounds of resolving folds of the closed surfaces (the second normally confirms the first).
FOLD_ROUNDS = 3


@dataclass(frozen=True, eq=False)
class GapResult:
    """A checked gap layer with its measures and the parameters it was made with."""

    layer: GapCartilage
    measures: GapMeasures
    checks: GapChecks
    params: GapParams

    def to_dict(self) -> dict[str, Any]:
        """The measures, checks, info and timings as a JSON-able dict."""
        return {**self.measures.to_dict(), "checks": self.checks.to_dict(),
                "info": {k: v for k, v in self.layer.info.items() if k != "timings_s"},
                "timings_s": dict(self.layer.info.get("timings_s", {}))}


@dataclass(frozen=True, eq=False)
class JointCartilage:
    """The bones of a model and the layers on them, with their measures.

    Made by :func:`generate_cartilage` (a joint's two cartilages, with everything measured),
    extended by :func:`with_gap_layer`, made for a gap layer on its own by
    :func:`gap_layer_cartilage`, and read back from a cartilage folder
    (:func:`~.store.read_cartilage_dir`: then the typed details are ``None`` and
    :attr:`measures` holds what ``measures.json`` holds).

    Attributes
    ----------
    layout : Layout
        The model's bones, layers, ties and sliding pair, by name.
    bones : dict of str to Surface
        The bones by name (the joint's, then gap layers' secondaries) - the bones the
        cartilage was built on (repaired under it and, with ``joint_space.target_gap``, the
        head's bone translated), so the bones to write and mesh.
    layers : dict of str to Cartilage
        The layers by name: the head's and the socket's cartilage, then the gap layers
        (:class:`~.gap.GapCartilage`).
    params : CartilageParams or None
        With the derived values filled in; ``param_origin`` says for every ``"SECTION.KEY"``
        whether it is the ``default``, ``derived`` from this joint, or set by the ``user``.
    measures : dict
        The JSON-able measures (``measures.json``).
    """

    layout: Layout
    bones: dict[str, Surface]
    layers: dict[str, Cartilage]
    measures: dict[str, Any] = field(default_factory=dict)
    params: CartilageParams | None = None
    head_measures: CartilageMeasures | None = None
    socket_measures: CartilageMeasures | None = None
    contact_area: float = float("nan")
    min_bone_distance: float = float("nan")
    interface: InterfaceReport | None = None
    timings: dict[str, float] = field(default_factory=dict)
    space: JointSpace | None = None
    param_origin: dict[str, str] = field(default_factory=dict)
    repair: JointRepair | None = None
    translation: np.ndarray | None = None
    warnings: tuple[str, ...] = ()
    gap: dict[str, GapResult] = field(default_factory=dict)

    # ------------------------------------------------------------------ by role
    @property
    def joint(self) -> Joint:
        """The joint preset (raises for a gap layer on its own)."""
        if self.layout.joint is None:
            raise InputError(f"{self.layout.name}: a gap layer on its own has no joint")
        return get_joint(self.layout.joint)

    @property
    def head(self) -> Cartilage:
        """The head's cartilage."""
        return self.layers[self.joint.head.cartilage]

    @property
    def socket(self) -> Cartilage:
        """The socket's cartilage."""
        return self.layers[self.joint.socket.cartilage]

    def bone_of(self, layer: str) -> Surface:
        """The bone a layer's base lies on."""
        return self.bones[self.layout.layer(layer).bone]

    @property
    def gap_layers(self) -> dict[str, GapCartilage]:
        """The gap layers among the layers, by name (``sacroiliac``)."""
        return {k: v for k, v in self.layers.items() if isinstance(v, GapCartilage)}

    # ------------------------------------------------------------------ reports
    def measures_dict(self) -> dict[str, Any]:
        """The measures as written to ``measures.json``."""
        if self.head_measures is None or self.socket_measures is None or self.params is None:
            return {**self.measures, **{k: g.to_dict() for k, g in self.gap.items()}}
        p = self.params
        out: dict[str, Any] = {
            "joint": self.joint.name,
            self.head.name: self.head_measures.to_dict(),
            self.socket.name: self.socket_measures.to_dict(),
            "contact_area": self.contact_area,
            "contact_tolerance": p.interface.contact_tolerance,
            "min_bone_distance": self.min_bone_distance,
            "interface": self.interface.to_dict() if self.interface else None,
            "thickness_model": p.thickness.model,
        }
        if self.space is not None:
            out["joint_space"] = self.space.to_dict()
        out["derived_parameters"] = {k: p.value(k) for k, v in self.param_origin.items()
                                     if v == "derived"}
        out["user_parameters"] = {k: p.value(k) for k, v in self.param_origin.items()
                                  if v == "user"}
        if self.repair is not None:
            out["bone_repair"] = self.repair.to_dict()
        rims = {c.name: c.info["rim"] for c in (self.head, self.socket) if "rim" in c.info}
        folds = {c.name: c.info["folds"] for c in (self.head, self.socket) if "folds" in c.info}
        if folds:
            out["folds"] = folds
        if rims:
            out["smooth_rim"] = rims
        if self.translation is not None:
            t = np.asarray(self.translation, dtype=float)
            out["rest_position"] = {"translation": t.tolist(),
                                    "distance": float(np.linalg.norm(t)),
                                    "target_gap": p.joint_space.target_gap}
        out["warnings"] = list(self.warnings)
        out["timings_s"] = dict(self.timings)
        out["units"] = {"length": "mm", "area": "mm^2", "volume": "mm^3", "angle": "deg"}
        out.update({k: g.to_dict() for k, g in self.gap.items()})
        out.update(self.measures)
        return out

    def param_notes(self) -> dict[str, str]:
        """``"SECTION.KEY"`` -> where the value came from, for ``params.toml``."""
        notes = {}
        p = self.params
        for k, v in self.param_origin.items():
            if v == "derived" and self.space is not None and p is not None:
                field_key = f"{p.section_aliases.get(k.split('.')[0], k.split('.')[0])}." \
                            f"{k.split('.', 1)[1]}"
                j = self.space
                notes[k] = (f"derived from this {self.joint.name}: "
                            f"{DERIVED.get(field_key, 'its joint space')} "
                            f"(joint space mode {j.mode:.2f}, median {j.median:.2f} mm)")
            elif v == "derived":
                notes[k] = f"derived from this {self.joint.name}"
            else:
                notes[k] = v
        return notes

    def table(self) -> str:
        """A short readable table of the measures."""
        lines = []
        if self.head_measures is not None and self.socket_measures is not None:
            lines.append(format_table([self.head_measures, self.socket_measures],
                                      self.contact_area, self.min_bone_distance))
        if self.space is not None and self.params is not None:
            j = self.space
            lines.append(f"joint space: median {j.median:.2f} mm (5-95 %: {j.q05:.2f}-"
                         f"{j.q95:.2f} mm), distance filter {self.params.head.delta:.2f} mm")
        if self.translation is not None and self.params is not None:
            lines.append(f"{self.joint.head.bone} translated "
                         f"{float(np.linalg.norm(self.translation)):.2f} mm along the joint "
                         "axis to a median joint space of "
                         f"{self.params.joint_space.target_gap:g} mm")
        if self.repair is not None and self.repair.changed:
            for r in self.repair.reports:
                if r.changed:
                    lines.append(f"repaired under the cartilage: {r.summary()}")
        for g in self.gap.values():
            lines.append(g.measures.table())
        return "\n".join(lines)


def check_bone_overlap(pair: BonePair, reach: float = 10.0) -> float:
    """Minimum distance between the head's bone and the socket's (mm); raises when the
    bones interpenetrate.

    Raises
    ------
    InputError
        With the number of the head bone's vertices inside the other bone and how deep they
        are.
    """
    hb, sb = pair.head, pair.socket
    cand = np.flatnonzero(within_reach(hb.points, sb.points, reach))
    if len(cand) == 0:
        return float(pair.to_socket(hb.points[::max(1, hb.n_points // 2000)])[0].min())
    q = hb.points[cand]
    d, _, _ = pair.to_socket(q)
    inside = inside_mask(sb, q, distance=pair.to_socket,
                         winding=lambda x: pair.winding(sb, x))
    if inside.any():
        raise InputError(
            f"{hb.name} and {sb.name} overlap: {int(inside.sum())} vertices of {hb.name} lie "
            f"inside {sb.name}, up to {float(d[inside].max()):.2f} mm deep; the bones must not "
            "interpenetrate (check the segmentation and the relative position)")
    return float(d.min())


def _without_faces(pair: BonePair, side: Side, c: Cartilage, drop: np.ndarray,
                   params: CartilageParams, space: JointSpace) -> Cartilage:
    """The layer of ``side`` built again on its footprint less the faces ``drop`` (made
    manifold again, its largest part), its thickness and taper from the new rim."""
    bone = c.bone
    mask = np.zeros(bone.n_faces, dtype=bool)
    mask[c.footprint] = True
    mask[drop] = False
    mask = manifold_region(bone, largest_component(bone, mask), mode="drop")
    if not mask.any():
        raise CartilageError(f"{c.name} cartilage: no footprint left where the bone does not "
                             "fold under it")
    source = np.zeros(bone.n_faces, dtype=bool)
    source[c.info["source_faces"]] = True
    info = {k: v for k, v in c.info.items() if k != "source_faces"}
    return cartilage_on(pair, side, mask, source & mask, params, space, info)


def generate_cartilage(head: Surface, socket: Surface, params: CartilageParams | None = None,
                       *, joint: str | Joint | None = None) -> JointCartilage:
    """Generate both cartilages of a joint with a non-penetrating interface.

    Parameters
    ----------
    head, socket : Surface
        The head's bone and the socket's bone (:attr:`cargen_fe.joints.Joint.bones`), cleaned and
        closed, in mm (see :func:`cargen_fe.io.read_surface`).
    params : CartilageParams, optional
        Default: the joint's preset (distance filters from the joint space, the taper
        thickness model; :meth:`CartilageParams.paper` for the paper's method).
    joint : str or Joint, optional
        The joint preset; default ``params.joint`` (the hip).

    Returns
    -------
    JointCartilage

    Raises
    ------
    InputError
        Overlapping bones, bones touching over a large area, a joint space wider than any
        healthy joint, an unreachable ``joint_space.target_gap``, parameters for another
        joint.
    CartilageError
        A step left nothing, or a closed surface intersects itself.

    Examples
    --------
    >>> from cargen_fe.phantom import hip_phantom
    >>> ph = hip_phantom(2.0)
    >>> jc = generate_cartilage(ph.head, ph.socket)
    >>> round(jc.space.median, 1), jc.head_measures.thin_fraction
    (2.0, 0.0)

    The shoulder's preset:

    >>> from cargen_fe.phantom import shoulder_phantom
    >>> sh = shoulder_phantom(2.0)
    >>> jc = generate_cartilage(sh.humerus, sh.scapula, joint="shoulder")
    >>> round(jc.head.info["head_radius"]), jc.socket_measures.rim_loops
    (24, 1)
    """
    j = get_joint(joint if joint is not None else (params.joint if params else "hip"))
    p = params or CartilageParams.for_joint(j.name)
    if p.joint != j.name:
        raise InputError(f"parameters for the {p.joint} given for a {j.name}")
    pj = p.joint_space
    tm: dict[str, float] = {}
    pair = BonePair(head, socket, j, tm)
    translation = None
    if pj.target_gap is not None and pj.sample != "head_facing":
        raise InputError(f"joint_space.target_gap (--joint-space) moves the {j.head.bone} by "
                         "the joint space of the head's facing faces; it is not available "
                         f"with joint_space.sample = {pj.sample!r} (the {j.name}'s preset)")
    if pj.target_gap is not None:
        with pair.timed("rest position"):
            moved, translation, js = rest_position(
                head, socket, pair.to_socket, pj.target_gap, pair.head_normals,
                pair.socket_normals, reach=pj.reach, facing_angle=pj.facing_angle,
                bandwidth=pj.bandwidth, valley_fraction=pj.valley_fraction,
                touch_gap=pj.touch_gap)
            log.info("%s translated by %s mm (%.3f mm) to a median joint space of %.3f mm",
                     j.head.bone, np.round(translation, 3).tolist(),
                     float(np.linalg.norm(translation)), js.median)
            pair = BonePair(moved, socket, j, tm)
    with pair.timed("overlap check"):
        min_gap = check_bone_overlap(pair)
    repair: JointRepair | None = None
    for _ in range(REPAIR_ROUNDS):
        js = joint_space(pair, p)
        warnings = check_joint_space(js, max_gap=pj.max_gap, touch_gap=pj.touch_gap,
                                     max_touch_fraction=pj.max_touch_fraction,
                                     names=(pair.head.name, pair.socket.name), joint=j.name,
                                     rest_position=pj.sample == "head_facing")
        resolved, origin = p.resolve({"head.delta": js.valley, "socket.delta": js.valley})
        log.info("%s cartilage ...", j.head.cartilage)
        hc = side_cartilage(pair, j.head, resolved, js)
        log.info("%s cartilage ...", j.socket.cartilage)
        sc = side_cartilage(pair, j.socket, resolved, js)
        if not p.repair.enabled:
            break
        with pair.timed("bone repair"):
            rep = repair_joint_bones(pair.head, pair.socket, hc.footprint, sc.footprint,
                                     p.repair, known_clean=repair, names=j.bones)
        if not rep.changed:
            repair = repair if repair is not None else rep
            break
        # report what was found on the input bones; build again on the repaired ones (the
        # zone repaired now is not checked again)
        repair = rep if repair is None else JointRepair(rep.head, rep.socket,
                                                        repair.head_report,
                                                        repair.socket_report,
                                                        rep.head_zone, rep.socket_zone,
                                                        j.bones)
        pair = BonePair(rep.head, rep.socket, j, tm)
        min_gap = check_bone_overlap(pair)
    else:
        raise CartilageError(f"bone repair under the cartilage did not settle in "
                             f"{REPAIR_ROUNDS} rounds")
    for w in warnings:
        log.warning("%s", w)
    if p.rim.smooth:
        log.info("smooth rims ...")
        pair, hc, sc = smooth_rims(pair, hc, sc, resolved, js)
    with pair.timed("interface"):
        log.info("cartilage-cartilage interface ...")
        split = None
        if p.thickness.model == "congruent":
            centre, radius, _ = congruent_sphere(pair, resolved, js)
            split = (centre, radius)
        hc, sc, irep = resolve_interface(hc, sc, pair, p.interface, split)
    with pair.timed("folds"):
        folds: dict[str, dict] = {}
        # over a bone left unrepaired a fold may be the bone's own: the exact check names it
        for _ in range(FOLD_ROUNDS if p.repair.enabled else 0):
            changed = False
            built = []
            for side, c in ((j.head, hc), (j.socket, sc)):
                c, frep, drop = resolve_folds(c)
                if frep.pairs_before:
                    changed = True
                    folds[c.name] = frep.to_dict()
                if len(drop):
                    # no offset over these faces (a sharp overhang): the layer without them
                    c = _without_faces(pair, side, c, drop, resolved, js)
                built.append(c)
            hc, sc = built
            if not changed:
                break
            # the articulating surface turned, lowered or rebuilt: the interface again on it
            hc, sc, irep = resolve_interface(hc, sc, pair, p.interface, split)
        hc, sc = (c.with_thickness(c.thickness, folds=folds[c.name]) if c.name in folds
                  else c for c in (hc, sc))
    with pair.timed("exact check"):
        for c in (hc, sc):
            # the bone under a footprint cut along its smooth rim was not checked as such
            check_closed_surface(c, base_checked=p.repair.enabled and not p.rim.smooth)
    with pair.timed("measures"):
        band = p.thickness.rim_width
        mh = cartilage_measures(hc, rim_band=band, to_bone=pair.to_head)
        ms = cartilage_measures(sc, rim_band=band, to_bone=pair.to_socket)
        ca = contact_area(hc, sc, p.interface.contact_tolerance)
    return JointCartilage(
        joint_layout(j), {j.head.bone: pair.head, j.socket.bone: pair.socket},
        {hc.name: hc, sc.name: sc}, params=resolved, head_measures=mh, socket_measures=ms,
        contact_area=ca, min_bone_distance=min_gap, interface=irep, timings=dict(tm),
        space=js, param_origin=origin, repair=repair, translation=translation,
        warnings=tuple(warnings))


def with_gap_layer(jc: JointCartilage, result: GapResult) -> JointCartilage:
    """``jc`` with a gap layer added (made on one of its bones; its secondary bone joins the
    model).

    Raises
    ------
    InputError
        The layer does not belong with the joint, or was not made on this joint's bone.
    """
    gl = result.layer
    spec = jc.joint.gap_layer(gl.name)
    mine = jc.bones[spec.primary]
    if (gl.primary.faces.shape != mine.faces.shape or gl.primary.points.shape
            != mine.points.shape or not np.array_equal(gl.primary.faces, mine.faces)
            or not np.array_equal(gl.primary.points, mine.points)):
        raise InputError(f"the {gl.name} layer was not made on this {jc.joint.name}'s "
                         f"{spec.primary} (the cleaned surfaces differ); generate both from "
                         "the same files")
    names = [g for g in jc.layout.layers if g.kind == "gap"]
    layout = joint_layout(jc.joint, [*(g.name for g in names), gl.name])
    return replace(jc, layout=layout, bones={**jc.bones, spec.secondary: gl.secondary},
                   layers={**jc.layers, gl.name: gl}, gap={**jc.gap, gl.name: result})


def gap_layer_cartilage(result: GapResult, measures: Mapping[str, Any] | None = None
                        ) -> JointCartilage:
    """A gap layer on its own as a :class:`JointCartilage` (bones ``primary`` and
    ``secondary``)."""
    gl = result.layer
    return JointCartilage(gap_layout(gl.name), {PRIMARY: gl.primary, SECONDARY: gl.secondary},
                          {gl.name: gl}, dict(measures or {}), gap={gl.name: result})
