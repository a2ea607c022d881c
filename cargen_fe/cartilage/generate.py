"""Hip cartilage generation, end to end: two cleaned bones in, both cartilages out.

1. Distance trees, the optional rest-position correction (``joint.target_gap``), the
   overlap check.
2. The joint space (:func:`~.hip.joint_space`); hips outside what the method handles are
   refused here (:func:`~.joint.check_joint_space`); the values left to the hip are
   derived from it (:meth:`~.params.HipParams.resolve`).
3. Both cartilages (:mod:`.hip`), then the local repair of the bones over their footprints
   and two rings (:mod:`.bone_repair`); when the repair moved a vertex, steps 2-3 are redone
   on the repaired bones (at most three rounds).
4. The non-penetrating interface, an exact self-intersection test of both closed surfaces,
   the measures.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import CartilageError, InputError
from ..geometry.distance import within_reach
from ..geometry.exact import confirm_pairs
from ..geometry.intersect import intersecting_pairs
from ..surface import Surface
from .bone_repair import JointRepair, repair_joint_bones
from .hip import BonePair, acetabular_cartilage, femoral_cartilage, joint_space
from .interface import InterfaceReport, resolve_interface
from .joint import JointSpace, check_joint_space, rest_position
from .measures import CartilageMeasures, cartilage_measures, contact_area, format_table
from .model import Cartilage
from .params import DERIVED, HipParams

__all__ = ["HipCartilage", "generate_hip_cartilage", "check_bone_overlap",
           "check_closed_surface"]

log = logging.getLogger(__name__)

#: Rounds of region finding and bone repair (the second normally confirms the first).
REPAIR_ROUNDS = 3


@dataclass(frozen=True, eq=False)
class HipCartilage:
    """Both cartilages with the bones they sit on, their measures and the parameters used.

    ``femur`` and ``pelvis`` are the bones the cartilage was built on - repaired under the
    cartilage and, with ``joint.target_gap``, the femur translated - and so the bones to
    write and mesh. ``params`` has the derived values filled in; ``param_origin`` says for
    every ``"SECTION.KEY"`` whether it is the ``default``, ``derived`` from this hip, or set
    by the ``user``.
    """

    femur: Surface
    pelvis: Surface
    femoral: Cartilage
    acetabular: Cartilage
    params: HipParams
    femoral_measures: CartilageMeasures
    acetabular_measures: CartilageMeasures
    contact_area: float
    min_bone_distance: float
    interface: InterfaceReport
    timings: dict[str, float] = field(default_factory=dict)
    joint: JointSpace | None = None
    param_origin: dict[str, str] = field(default_factory=dict)
    repair: JointRepair | None = None
    translation: np.ndarray | None = None
    warnings: tuple[str, ...] = ()

    def measures_dict(self) -> dict:
        out = {
            "femoral": self.femoral_measures.to_dict(),
            "acetabular": self.acetabular_measures.to_dict(),
            "contact_area": self.contact_area,
            "contact_tolerance": self.params.interface.contact_tolerance,
            "min_bone_distance": self.min_bone_distance,
            "interface": self.interface.to_dict(),
            "thickness_model": self.params.thickness.model,
        }
        if self.joint is not None:
            out["joint_space"] = self.joint.to_dict()
        out["derived_parameters"] = {k: _value(self.params, k)
                                     for k, v in self.param_origin.items() if v == "derived"}
        out["user_parameters"] = {k: _value(self.params, k)
                                  for k, v in self.param_origin.items() if v == "user"}
        if self.repair is not None:
            out["bone_repair"] = self.repair.to_dict()
        if self.translation is not None:
            t = np.asarray(self.translation, dtype=float)
            out["rest_position"] = {"translation": t.tolist(),
                                    "distance": float(np.linalg.norm(t)),
                                    "target_gap": self.params.joint.target_gap}
        out["warnings"] = list(self.warnings)
        out["timings_s"] = dict(self.timings)
        out["units"] = {"length": "mm", "area": "mm^2", "volume": "mm^3", "angle": "deg"}
        return out

    def param_notes(self) -> dict[str, str]:
        """``"SECTION.KEY"`` -> where the value came from, for ``params.toml``."""
        notes = {}
        for k, v in self.param_origin.items():
            if v == "derived" and self.joint is not None:
                j = self.joint
                notes[k] = (f"derived from this hip: {DERIVED.get(k, 'its joint space')} "
                            f"(joint space mode {j.mode:.2f}, median {j.median:.2f} mm)")
            elif v == "derived":
                notes[k] = "derived from this hip"
            else:
                notes[k] = v
        return notes

    def table(self) -> str:
        text = format_table([self.femoral_measures, self.acetabular_measures],
                            self.contact_area, self.min_bone_distance)
        if self.joint is not None:
            j = self.joint
            text += (f"\njoint space: median {j.median:.2f} mm (5-95 %: {j.q05:.2f}-"
                     f"{j.q95:.2f} mm), distance filter {self.params.femoral.delta:.2f} mm")
        if self.translation is not None:
            text += (f"\nfemur translated {float(np.linalg.norm(self.translation)):.2f} mm "
                     f"along the joint axis to a median joint space of "
                     f"{self.params.joint.target_gap:g} mm")
        if self.repair is not None and self.repair.changed:
            for r in (self.repair.femur_report, self.repair.pelvis_report):
                if r.changed:
                    text += f"\nrepaired under the cartilage: {r.summary()}"
        return text


def _value(params: HipParams, key: str) -> object:
    section, name = key.split(".", 1)
    return getattr(getattr(params, section), name)


def check_bone_overlap(pair: BonePair, reach: float = 10.0) -> float:
    """Minimum femur-to-pelvis distance (mm); raises when the bones interpenetrate.

    Raises
    ------
    InputError
        With the number of femur vertices inside the pelvis and how deep they are.
    """
    fe, pe = pair.femur, pair.pelvis
    cand = np.flatnonzero(within_reach(fe.points, pe.points, reach))
    if len(cand) == 0:
        return float(pair.to_pelvis(fe.points[::max(1, fe.n_points // 2000)])[0].min())
    from .interface import inside_mask

    q = fe.points[cand]
    d, _, _ = pair.to_pelvis(q)
    inside = inside_mask(pe, q, distance=pair.to_pelvis,
                         winding=lambda x: pair.winding(pe, x))
    if inside.any():
        raise InputError(
            f"{fe.name} and {pe.name} overlap: {int(inside.sum())} femur vertices lie inside "
            f"the pelvis, up to {float(d[inside].max()):.2f} mm deep; the bones must not "
            "interpenetrate (check the segmentation and the relative position)")
    return float(d.min())


def check_closed_surface(c: Cartilage, *, base_checked: bool = False) -> None:
    """Exact test that a closed cartilage surface does not intersect itself.

    Uses the orientation-determinant tests of :mod:`cargen_fe.geometry.intersect`, with
    contacts beyond a shared vertex or edge (folds) included, and confirms what they flag in
    exact rational arithmetic (:mod:`cargen_fe.geometry.exact`). With ``base_checked`` (the
    bone under the footprint is known to be free of intersections) only pairs involving an
    articulating or rim-wall face are tested.

    Raises
    ------
    CartilageError
        Naming the cartilage, the number of pairs and where the first one is.
    """
    s = c.closed_surface
    only = np.arange(len(c.faces), s.n_faces) if base_checked else None
    pairs = intersecting_pairs(s.points, s.faces, exclude_shared=False, only=only)
    if len(pairs):  # the float test's verdicts, confirmed in exact arithmetic
        pairs = pairs[confirm_pairs(s.points, s.faces, pairs)]
    if len(pairs):
        where = np.round(s.points[s.faces[pairs[0]]].reshape(-1, 3).mean(axis=0), 1)
        raise CartilageError(
            f"{c.name} cartilage: the closed surface intersects itself ({len(pairs)} face "
            f"pairs, the first near {where.tolist()} mm); the bone under it may fold "
            "(repair.enabled = true repairs it)")


def generate_hip_cartilage(femur: Surface, pelvis: Surface, params: HipParams | None = None
                           ) -> HipCartilage:
    """Generate femoral and acetabular cartilage with a non-penetrating interface.

    Parameters
    ----------
    femur, pelvis : Surface
        Cleaned, closed bone surfaces in mm (see :func:`cargen_fe.io.read_surface`).
    params : HipParams, optional
        Defaults: distance filters from the hip's joint space, the taper thickness model
        (:meth:`HipParams.paper` for the paper's method).

    Returns
    -------
    HipCartilage

    Raises
    ------
    InputError
        Overlapping bones, bones touching over a large area, a joint space wider than any
        healthy hip, an unreachable ``joint.target_gap``.
    CartilageError
        A step left nothing, or a closed surface intersects itself.

    Examples
    --------
    >>> from cargen_fe.phantom import hip_phantom
    >>> ph = hip_phantom(2.0)
    >>> hip = generate_hip_cartilage(ph.femur, ph.pelvis)
    >>> round(hip.joint.median, 1), hip.femoral_measures.thin_fraction
    (2.0, 0.0)
    """
    p = params or HipParams()
    pj = p.joint
    tm: dict[str, float] = {}
    pair = BonePair(femur, pelvis, tm)
    translation = None
    if pj.target_gap is not None:
        t0 = time.perf_counter()
        moved, translation, js = rest_position(
            femur, pelvis, pair.to_pelvis, pj.target_gap, pair.femur_normals,
            pair.pelvis_normals, reach=pj.reach, facing_angle=pj.facing_angle,
            bandwidth=pj.bandwidth, valley_fraction=pj.valley_fraction,
            touch_gap=pj.touch_gap)
        log.info("femur translated by %s mm (%.3f mm) to a median joint space of %.3f mm",
                 np.round(translation, 3).tolist(), float(np.linalg.norm(translation)),
                 js.median)
        pair = BonePair(moved, pelvis, tm)
        tm["rest position"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    min_gap = check_bone_overlap(pair)
    tm["overlap check"] = time.perf_counter() - t0
    repair: JointRepair | None = None
    for _ in range(REPAIR_ROUNDS):
        js = joint_space(pair, pj)
        warnings = check_joint_space(js, max_gap=pj.max_gap, touch_gap=pj.touch_gap,
                                     max_touch_fraction=pj.max_touch_fraction,
                                     names=(pair.femur.name, pair.pelvis.name))
        resolved, origin = p.resolve({"femoral.delta": js.valley,
                                      "acetabular.delta": js.valley})
        log.info("femoral cartilage ...")
        fem = femoral_cartilage(pair, resolved, js)
        log.info("acetabular cartilage ...")
        ace = acetabular_cartilage(pair, resolved, js)
        if not p.repair.enabled:
            break
        t0 = time.perf_counter()
        rep = repair_joint_bones(pair.femur, pair.pelvis, fem.footprint, ace.footprint,
                                 p.repair, known_clean=repair)
        tm["bone repair"] = tm.get("bone repair", 0.0) + time.perf_counter() - t0
        if not rep.changed:
            repair = repair if repair is not None else rep
            break
        # report what was found on the input bones; build again on the repaired ones (the
        # zone repaired now is not checked again)
        repair = rep if repair is None else JointRepair(rep.femur, rep.pelvis,
                                                        repair.femur_report,
                                                        repair.pelvis_report,
                                                        rep.femur_zone, rep.pelvis_zone)
        pair = BonePair(rep.femur, rep.pelvis, tm)
        min_gap = check_bone_overlap(pair)
    else:
        raise CartilageError(f"bone repair under the cartilage did not settle in "
                             f"{REPAIR_ROUNDS} rounds")
    for w in warnings:
        log.warning("%s", w)
    t0 = time.perf_counter()
    log.info("cartilage-cartilage interface ...")
    fem, ace, irep = resolve_interface(fem, ace, pair, p.interface)
    tm["interface"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for c in (fem, ace):
        check_closed_surface(c, base_checked=p.repair.enabled)
    tm["exact check"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    band = p.thickness.rim_width
    mf = cartilage_measures(fem, rim_band=band, to_bone=pair.to_femur)
    ma = cartilage_measures(ace, rim_band=band, to_bone=pair.to_pelvis)
    ca = contact_area(fem, ace, p.interface.contact_tolerance)
    tm["measures"] = time.perf_counter() - t0
    return HipCartilage(pair.femur, pair.pelvis, fem, ace, resolved, mf, ma, ca, min_gap, irep,
                        dict(tm), js, origin, repair, translation, tuple(warnings))
