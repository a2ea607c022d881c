"""Published FE and pressure-film results of hip and shoulder contact, to set a model's
answer beside.

Every value carries its source. The ranges are what the papers report; ``None`` where a
paper gives no number for the quantity.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..records import Record

__all__ = ["Reference", "HIP_REFERENCES", "SHOULDER_REFERENCES", "references_for"]


@dataclass(frozen=True)
class Reference(Record):
    """One study's result for one load case.

    Attributes
    ----------
    study : str
    case : str
        The load case it is compared with (:mod:`.cases`).
    peak_mpa, mean_mpa : tuple of (float, float) or None
        The peak and mean contact pressure: (low, high), or (mean - SD, mean + SD).
    area_mm2 : tuple of (float, float) or None
    area_share : float or None
        Contact area as a share of the socket's cartilage area.
    text : str
        The result as the paper states it.
    source : str
    """

    study: str
    case: str
    peak_mpa: tuple[float, float] | None
    mean_mpa: tuple[float, float] | None
    area_mm2: tuple[float, float] | None
    area_share: float | None
    text: str
    source: str


HIP_REFERENCES: tuple[Reference, ...] = (
    Reference("Harris 2012", "walking-heel-strike", (7.52 - 2.11, 7.52 + 2.11), None, None,
              0.34, "FE, 10 normal hips, rigid bones: peak 7.52 +- 2.11 MPa at walking heel "
              "strike (233 % BW); contact area 34 % of the acetabular cartilage (average over "
              "activities)", "Harris et al. 2012, J Orthop Res 30:1133, abstract"),
    Reference("Harris 2012", "stairs-down-heel-strike", (8.66 - 3.01, 8.66 + 3.01), None, None,
              0.34, "FE, 10 normal hips: peak 8.66 +- 3.01 MPa at heel strike descending "
              "stairs (261 % BW)", "Harris et al. 2012, J Orthop Res 30:1133, abstract"),
    Reference("Anderson 2008 (FE)", "walking", (10.8, 12.7), (5.1, 6.2), (304.0, 366.0), None,
              "FE of one cadaver hip under walking, stair-up and stair-down loads: peak "
              "10.8-12.7 MPa, mean 5.1-6.2 MPa, area 304-366 mm^2",
              "Anderson et al. 2008, J Biomech Eng 130:051008"),
    Reference("Anderson 2008 (film)", "walking", (10.0, 10.0), (4.4, 5.0), (322.0, 425.0),
              None, "pressure film, same hip: peak 10.0 MPa (the film's limit), mean "
              "4.4-5.0 MPa, area 322-425 mm^2",
              "Anderson et al. 2008, J Biomech Eng 130:051008"),
)


#: Glenohumeral contact in normal cadaver shoulders. Neither study loaded the joint as the
#: compression cases do (a pure compressive load), so they bracket, not match.
SHOULDER_REFERENCES: tuple[Reference, ...] = (
    Reference("Soslowsky 1992", "compression", None, None, (251.0, 507.0), None,
              "stereophotogrammetry, normal cadaver shoulders under simulated rotator cuff "
              "and deltoid forces through the range of motion: contact area up to 5.07 cm^2 "
              "(120 deg elevation), 2.51-2.59 cm^2 at 180 deg",
              "Soslowsky et al. 1992, J Orthop Res 10:524, abstract"),
    Reference("Conzen and Eckstein 2000", "compression", (5.1, 5.1), None, None, None,
              "pressure film, 10 cadaver shoulders: the largest maximal pressure 5.1 MPa at "
              "90 deg abduction with 90 deg external rotation",
              "Conzen and Eckstein 2000, J Shoulder Elbow Surg, doi "
              "10.1016/S1058-2746(00)90055-7, as cited in a later paper's introduction "
              "(scite.ai citation statement; the abstract read gives no number)"),
)


def references_for(case: str) -> tuple[Reference, ...]:
    """The references for a case: the study of that instant, and Anderson 2008 (walking and
    stairs loads) for any walking or stair case; the shoulder's for its compression cases."""
    if case.startswith("compression"):
        return SHOULDER_REFERENCES
    out = [r for r in HIP_REFERENCES if r.case == case]
    if case.startswith(("walking", "stairs")):
        out += [r for r in HIP_REFERENCES if r.case == "walking" and r not in out]
    return tuple(out)
