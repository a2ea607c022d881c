"""The shoulder's load cases: cadaver glenohumeral compression loads, with their sources.

Each :class:`~.case.LoadCase` is the force on the humeral head in N, in the scapula's glenoid
frame (:mod:`.shoulder`).
"""

from __future__ import annotations

from .case import LoadCase
from .reference import Reference

__all__ = ["SHOULDER_CASES", "SHOULDER_REFERENCES"]


_WARNER = ("Warner et al. 1998, J Shoulder Elbow Surg 7:381, abstract: contact patterns of "
           "normal cadaver glenohumeral joints (Fuji film) under {} N of joint compressive "
           "load, the humerus in 0, 45 and 90 deg of scapular-plane abduction")
_WARNER_DIR = ("the glenoid's axis (a compressive load; Warner et al. 1998): the humeral head "
               "pushed straight into the glenoid")
_SHOULDER_NOTE = ("a cadaver study's applied load, not an in-vivo force: in-vivo glenohumeral "
                  "forces reach 238 % BW in straight-arm abduction and flexion (Bergmann et "
                  "al. 2011, J Biomech 44:1543, abstract); at the force peaks of one "
                  "OrthoLoad subject (S8R, 2.4 kg in the hand) they lie 22 deg (abduction) "
                  "and 35 deg (forward flexion) from the glenoid's axis (computed for this "
                  "project from imihasan/customized-rmr-solver ExperimentalData/S8R)")

#: The shoulder's cases (the glenohumeral joint), in the scapula's glenoid frame
#: (:mod:`.shoulder`): the force the glenoid exerts on the humeral head (lateral).
SHOULDER_CASES: tuple[LoadCase, ...] = (
    LoadCase("compression-444", "shoulder", "glenohumeral compression, the higher cadaver "
             "load", (444.0, 0.0, 0.0), _WARNER.format("222 and 444") + "; the higher",
             _WARNER_DIR, note=_SHOULDER_NOTE, units="N", frame="socket"),
    LoadCase("compression-222", "shoulder", "glenohumeral compression, the lower cadaver "
             "load", (222.0, 0.0, 0.0), _WARNER.format("222 and 444") + "; the lower",
             _WARNER_DIR, note=_SHOULDER_NOTE, units="N", frame="socket"),
)


#: Glenohumeral contact in normal cadaver shoulders. Neither study loaded the joint as the
#: compression cases do (a pure compressive load), so they bracket, not match.
SHOULDER_REFERENCES: tuple[Reference, ...] = (
    Reference("Soslowsky 1992", ("compression*",), None, None, (251.0, 507.0), None,
              "stereophotogrammetry, normal cadaver shoulders under simulated rotator cuff "
              "and deltoid forces through the range of motion: contact area up to 5.07 cm^2 "
              "(120 deg elevation), 2.51-2.59 cm^2 at 180 deg",
              "Soslowsky et al. 1992, J Orthop Res 10:524, abstract"),
    Reference("Conzen and Eckstein 2000", ("compression*",), (5.1, 5.1), None, None, None,
              "pressure film, 10 cadaver shoulders: the largest maximal pressure 5.1 MPa at "
              "90 deg abduction with 90 deg external rotation",
              "Conzen and Eckstein 2000, J Shoulder Elbow Surg, doi "
              "10.1016/S1058-2746(00)90055-7, as cited in a later paper's introduction "
              "(scite.ai citation statement; the abstract read gives no number)"),
)
