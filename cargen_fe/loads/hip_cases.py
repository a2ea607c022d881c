"""The hip's load cases: published in-vivo hip contact forces, each with its sources.

Each :class:`~.case.LoadCase` is the force on the femoral head, in % body weight, in the
femur's frame (:mod:`.hip_femur`: x lateral, y anterior, z superior; right-side convention -
a left bone's frame is mirrored, so the same components apply). Where each number of
:data:`HIP_CASES` comes from:

* Bergmann et al. 2016, "Standardized Loads Acting in Hip Implants", PLoS ONE 11:e0155612:
  10 subjects with instrumented implants (OrthoLoad "Hip Joint III"). Per-subject peak-phase
  forces are in RWTHmediTEC/HipJointForceModel, ``data/OrthoLoad/Forces/H{1-10}{L,R}_{LW,OLS,
  SU}.xml`` (``HJF_pBW``, the force on the femur in Bergmann's frame, right side; made by its
  ``createOrthoLoadForceData.m``: level walking the mean over +-2.5 % of the cycle around
  both force peaks, one-leg stance the median +-25 % of the plateau, standing up +-2.5 %
  around the maximum). The components below are the means over the subjects, computed for
  this project from those files (walking and one-leg stance 10 subjects, standing up 9).
* Bergmann et al. 2001, "Hip contact forces and gait patterns from routine activities",
  J Biomech 34:859 (abstract): the average patient's peak force walking at about 4 km/h
  238 % BW, one-leg stance "slightly less", stair up 251 % BW, stair down 260 % BW.
* Harris et al. 2012, J Orthop Res 30:1133 (abstract): the Bergmann 2001 instants they
  loaded their FE hips with include heel strike while walking (233 % BW) and heel strike
  descending stairs (261 % BW).
* Bergmann et al. 1993, J Biomech 26:969 (abstract): "the direction of the peak force in the
  frontal plane changed only slightly when the force magnitude was high" - the reason the
  cases whose direction is not published here take the walking peak's direction; the same
  abstract notes that "the component from ventral to dorsal increased at higher force
  magnitudes", so their anterior-posterior component is the uncertain one.

The hip angles of these instants are not in the data read for this project (the 2016
peak-phase forces are averages over parts of the cycle, and the 2001 tables were not
available), so no case carries them: the model applies the force with the femur as
scanned (see :mod:`.joint_load`).

Mid-stance and toe-off of walking have no case: their magnitudes and directions are in
Bergmann et al. 2001's tables and on its data CD (HIP98), which were not available here. A
user who has them adds them with a load file (:func:`read_load_cases`).
"""

from __future__ import annotations

from .case import LoadCase, scaled
from .reference import Reference

__all__ = ["HIP_CASES", "WALKING_DIRECTION", "HIP_REFERENCES"]


_B2016 = ("Bergmann et al. 2016, PLoS ONE 11:e0155612 (OrthoLoad Hip Joint III); mean of the "
          "subjects' peak-phase forces in RWTHmediTEC/HipJointForceModel "
          "data/OrthoLoad/Forces/H*_{}.xml")
#: The walking peak's direction (Bergmann 2016 level walking, the subjects' mean).
WALKING_DIRECTION = (67.7, -23.6, -235.8)
_SAME_DIR = ("the walking peak's direction (Bergmann 2016, level walking); Bergmann et al. "
             "1993, J Biomech 26:969: the frontal-plane direction of high forces changes "
             "only slightly between activities")

HIP_CASES: tuple[LoadCase, ...] = (
    LoadCase("walking", "hip", "level walking, the force peaks (+-2.5 % of the cycle around "
             "both)", WALKING_DIRECTION, _B2016.format("LW") + " (10 subjects; 247 +- 20 % BW)",
             _B2016.format("LW")),
    LoadCase("walking-heel-strike", "hip", "level walking, heel strike",
             scaled(WALKING_DIRECTION, 233.0),
             "Harris et al. 2012, J Orthop Res 30:1133, abstract: heel strike while walking, "
             "233 % BW (from Bergmann et al. 2001)", _SAME_DIR,
             note="the direction is the walking peaks' mean, not the heel-strike instant's"),
    LoadCase("one-leg-stance", "hip", "standing on one leg, the plateau (median +-25 % of "
             "the cycle)", (73.6, -15.0, -248.8),
             _B2016.format("OLS") + " (10 subjects; 261 +- 29 % BW)", _B2016.format("OLS")),
    LoadCase("stand-up", "hip", "standing up from a chair, the force maximum",
             (86.1, -23.4, -194.5), _B2016.format("SU") + " (9 subjects; 215 +- 69 % BW)",
             _B2016.format("SU"), note="the hip is flexed at this instant; the femur is not "
             "posed"),
    LoadCase("stairs-up", "hip", "walking up stairs, the force peak",
             scaled(WALKING_DIRECTION, 251.0),
             "Bergmann et al. 2001, J Biomech 34:859, abstract: stair up 251 % BW",
             _SAME_DIR, note="the direction is the walking peaks'"),
    LoadCase("stairs-down", "hip", "walking down stairs, the force peak",
             scaled(WALKING_DIRECTION, 260.0),
             "Bergmann et al. 2001, J Biomech 34:859, abstract: stair down 260 % BW",
             _SAME_DIR, note="the direction is the walking peaks'"),
    LoadCase("stairs-down-heel-strike", "hip", "walking down stairs, heel strike",
             scaled(WALKING_DIRECTION, 261.0),
             "Harris et al. 2012, J Orthop Res 30:1133, abstract: heel strike descending "
             "stairs, 261 % BW (from Bergmann et al. 2001)", _SAME_DIR,
             note="the direction is the walking peaks'"),
)


#: Published hip contact results: the study of an instant (Harris 2012) and Anderson 2008
#: (walking and stairs loads) for every walking or stair case.
HIP_REFERENCES: tuple[Reference, ...] = (
    Reference("Harris 2012", ("walking-heel-strike",), (7.52 - 2.11, 7.52 + 2.11), None, None,
              0.34, "FE, 10 normal hips, rigid bones: peak 7.52 +- 2.11 MPa at walking heel "
              "strike (233 % BW); contact area 34 % of the acetabular cartilage (average over "
              "activities)", "Harris et al. 2012, J Orthop Res 30:1133, abstract"),
    Reference("Harris 2012", ("stairs-down-heel-strike",), (8.66 - 3.01, 8.66 + 3.01), None, None,
              0.34, "FE, 10 normal hips: peak 8.66 +- 3.01 MPa at heel strike descending "
              "stairs (261 % BW)", "Harris et al. 2012, J Orthop Res 30:1133, abstract"),
    Reference("Anderson 2008 (FE)", ("walking*", "stairs*"), (10.8, 12.7), (5.1, 6.2),
              (304.0, 366.0), None,
              "FE of one cadaver hip under walking, stair-up and stair-down loads: peak "
              "10.8-12.7 MPa, mean 5.1-6.2 MPa, area 304-366 mm^2",
              "Anderson et al. 2008, J Biomech Eng 130:051008"),
    Reference("Anderson 2008 (film)", ("walking*", "stairs*"), (10.0, 10.0), (4.4, 5.0),
              (322.0, 425.0), None, "pressure film, same hip: peak 10.0 MPa (the film's "
              "limit), mean 4.4-5.0 MPa, area 322-425 mm^2",
              "Anderson et al. 2008, J Biomech Eng 130:051008"),
)
