"""Hip cartilage generation, end to end: two cleaned bones in, both cartilages out."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..surface import Surface
from .hip import BonePair, acetabular_cartilage, femoral_cartilage
from .interface import InterfaceReport, resolve_interface
from .measures import CartilageMeasures, cartilage_measures, contact_area, format_table
from .model import Cartilage
from .params import HipParams

__all__ = ["HipCartilage", "generate_hip_cartilage", "check_bone_overlap"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class HipCartilage:
    """Both cartilages with the bones they sit on, their measures and the parameters used."""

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

    def measures_dict(self) -> dict:
        return {
            "femoral": self.femoral_measures.to_dict(),
            "acetabular": self.acetabular_measures.to_dict(),
            "contact_area": self.contact_area,
            "contact_tolerance": self.params.interface.contact_tolerance,
            "min_bone_distance": self.min_bone_distance,
            "interface": self.interface.to_dict(),
            "timings_s": dict(self.timings),
            "units": {"length": "mm", "area": "mm^2", "volume": "mm^3"},
        }

    def table(self) -> str:
        return format_table([self.femoral_measures, self.acetabular_measures],
                            self.contact_area, self.min_bone_distance)


def check_bone_overlap(pair: BonePair, reach: float = 10.0) -> float:
    """Minimum femur-to-pelvis distance (mm); raises when the bones interpenetrate.

    Raises
    ------
    InputError
        With the number of femur vertices inside the pelvis and how deep they are.
    """
    fe, pe = pair.femur, pair.pelvis
    dv, _ = cKDTree(pe.points).query(fe.points, distance_upper_bound=reach)
    cand = np.flatnonzero(np.isfinite(dv))
    if len(cand) == 0:
        return float(cKDTree(pe.points).query(fe.points)[0].min())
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


def generate_hip_cartilage(femur: Surface, pelvis: Surface, params: HipParams | None = None
                           ) -> HipCartilage:
    """Generate femoral and acetabular cartilage with a non-penetrating interface.

    Parameters
    ----------
    femur, pelvis : Surface
        Cleaned, closed bone surfaces in mm (see :func:`cargen_fe.io.read_surface`).
    params : HipParams, optional
        Defaults: the paper's values in mm.

    Returns
    -------
    HipCartilage

    Examples
    --------
    >>> from cargen_fe.phantom import hip_phantom
    >>> ph = hip_phantom(2.0)
    >>> hip = generate_hip_cartilage(ph.femur, ph.pelvis)
    >>> 0.9 < hip.femoral_measures.max_thickness < 1.3
    True
    """
    p = params or HipParams()
    pair = BonePair(femur, pelvis)
    t0 = time.perf_counter()
    min_gap = check_bone_overlap(pair, reach=max(p.femoral.delta, p.acetabular.delta) + 5.0)
    pair.timings["overlap check"] = time.perf_counter() - t0
    log.info("femoral cartilage ...")
    fem = femoral_cartilage(pair, p.femoral)
    log.info("acetabular cartilage ...")
    ace = acetabular_cartilage(pair, p.acetabular)
    t0 = time.perf_counter()
    log.info("cartilage-cartilage interface ...")
    fem, ace, rep = resolve_interface(fem, ace, pair, p.interface)
    pair.timings["interface"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mf, ma = cartilage_measures(fem), cartilage_measures(ace)
    ca = contact_area(fem, ace, p.interface.contact_tolerance)
    pair.timings["measures"] = time.perf_counter() - t0
    return HipCartilage(femur, pelvis, fem, ace, p, mf, ma, ca, min_gap, rep,
                        dict(pair.timings))
