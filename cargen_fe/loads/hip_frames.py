"""The hip's frame rules: the femur's and the hemipelvis's frames from their shape and from
landmarks.

From the shape: the femur's by :func:`~.long_bone.long_bone_frame` (Bergmann et al. 2016),
the hemipelvis's by :func:`~.hip_pelvis.hemipelvis_frame`. From landmarks (the labels of
:attr:`cargen_fe.joints.HIP` ``.landmarks``):

=========  ==========================================  ===================================
label      landmark                                    synonyms
=========  ==========================================  ===================================
HJC        femoral head (hip joint) centre              FHC, HC
P1         femoral mid-line at the neck axis (Bergmann) -
P2         intercondylar notch (Bergmann's P2)          ICN, NOTCH
MPC, LPC   medial / lateral posterior condyle           PMC, PLC
MEC, LEC   medial / lateral epicondyle                  ME, LE, MEPI, LEPI
ASIS       anterior superior iliac spine                -
PSIS       posterior superior iliac spine               -
PT         pubic tubercle                               -
=========  ==========================================  ===================================

The names are those of the RWTH hip tools (RWTHmediTEC/HipJointForceModel's OrthoLoad
landmark files) and of the VSD manual landmarks (Fischer et al. 2019/2020, ``Left Pubic
Tubercle (PT)``).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.fitting import unit
from ..surface import Surface
from .frame import Frame
from .frame_rules import FrameRule
from .hip_femur import long_bone_frame
from .hip_pelvis import hemipelvis_frame
from .landmarks import Landmarks, missing_landmarks

__all__ = ["femur_landmark_frame", "pelvis_landmark_frame", "FEMUR_SETS", "PELVIS_SETS",
           "RULES"]

#: The landmark sets that give a femur frame, in order of preference.
FEMUR_SETS: tuple[tuple[str, ...], ...] = (("P2", "MPC", "LPC"), ("P2", "MEC", "LEC"))
#: The landmark sets that give a pelvis frame (both sides), in order of preference.
PELVIS_SETS: tuple[tuple[str, ...], ...] = (("ASIS_L", "ASIS_R", "PT_L", "PT_R"),
                                            ("ASIS_L", "ASIS_R", "PSIS_L", "PSIS_R"))


def femur_landmark_frame(marks: Landmarks, *, head_centre: np.ndarray,
                         anterior_hint: np.ndarray, p1: np.ndarray | None = None,
                         side: str = "", name: str = "femur") -> Frame:
    """The femur's frame (Bergmann et al. 2016) from landmarks.

    z from P2 (the intercondylar notch) to P1 (or to the head centre when P1 is neither
    given nor found); x along the posterior condyles (MPC to LPC) or, without them, the
    epicondyles (MEC to LEC), across z; the origin the head centre (the HJC landmark, else
    ``head_centre``).

    Parameters
    ----------
    marks : Landmarks
    head_centre : (3,) float
        The fitted head centre, used without an HJC landmark.
    anterior_hint : (3,) float
        A vector pointing anterior (the shape frame's): tells the side.
    p1 : (3,) float, optional
        P1 from the shape, used without a P1 landmark.
    side : str
        ``left`` / ``right`` when the labels carry a side.

    Raises
    ------
    InputError
        No landmark set of :data:`FEMUR_SETS`.
    """
    used = marks.find_set(FEMUR_SETS, side)
    if used is None:
        raise InputError(missing_landmarks(marks, FEMUR_SETS, side, name))
    get = lambda k: marks.get(k, side)  # noqa: E731
    hjc = get("HJC")
    origin = hjc if hjc is not None else np.asarray(head_centre, dtype=np.float64)
    top = get("P1")
    top_src = "P1" if top is not None else ("P1 from the shape" if p1 is not None else "HJC")
    if top is None:
        top = p1 if p1 is not None else origin
    p2, med, lat = (marks.get(k, side) for k in (used[0], used[1], used[2]))
    assert p2 is not None and med is not None and lat is not None
    z = unit(np.asarray(top) - p2)
    x = unit((lat - med) - ((lat - med) @ z) * z)
    y = np.cross(z, x)
    if y @ np.asarray(anterior_hint, dtype=np.float64) < 0:
        y = -y
    labels = tuple(marks.labels.get(k, k) for k in marks.points
                   if k.split("_")[0] in {*used, "HJC", "P1"})
    axis = "posterior condyles" if used[1] == "MPC" else "epicondyles"
    return Frame(bone=name, origin=origin, axes=np.stack([x, y, z]),
                 method=f"landmarks from {marks.path}: z from P2 to {top_src}, x along the "
                        f"{axis}; {marks.note}".rstrip("; "),
                 landmarks=labels, details={"landmark_set": list(used)})


def pelvis_landmark_frame(marks: Landmarks, *, origin: np.ndarray, name: str = "pelvis"
                          ) -> Frame:
    """The pelvis's frame from both sides' landmarks.

    With ``ASIS_L, ASIS_R, PT_L, PT_R``: the anterior pelvic plane (right = ASIS_L to
    ASIS_R; anterior = the plane's normal, away from the acetabulum). With ``ASIS_L, ASIS_R,
    PSIS_L, PSIS_R``: the pelvis frame of Wu et al. 2002 (J Biomech 35:543; right = ASIS_L
    to ASIS_R; anterior across it in the plane of the ASISs and the PSISs' midpoint). The
    lateral axis points to the side of ``origin`` (the acetabulum's centre).

    Raises
    ------
    InputError
        No landmark set of :data:`PELVIS_SETS`.
    """
    used = marks.find_set(PELVIS_SETS)
    if used is None:
        raise InputError(missing_landmarks(marks, PELVIS_SETS, "", name))
    al, ar, bl, br = (marks.points[k] for k in used)
    right = unit(ar - al)
    mid_a = 0.5 * (al + ar)
    if used[2].startswith("PT"):
        n = unit(np.cross(right, 0.5 * (bl + br) - mid_a))
        anterior = n if (np.asarray(origin) - mid_a) @ n < 0 else -n
        how = "the anterior pelvic plane (ASIS and pubic tubercles)"
    else:
        back = 0.5 * (bl + br)
        a = mid_a - back
        anterior = unit(a - (a @ right) * right)
        how = "Wu et al. 2002 (ASIS and PSIS)"
    c = np.asarray(origin, dtype=np.float64)
    lateral = right if (c - mid_a) @ right > 0 else -right
    sup = unit(np.cross(right, anterior))  # (right, anterior, superior) is right-handed
    labels = tuple(marks.labels.get(k, k) for k in used)
    return Frame(bone=name, origin=c, axes=np.stack([lateral, anterior, sup]),
                 method=f"landmarks from {marks.path}: {how}; {marks.note}".rstrip("; "),
                 landmarks=labels, details={"landmark_set": list(used)})


def _sets(sets: tuple[tuple[str, ...], ...]) -> str:
    return " or ".join("+".join(s) for s in sets)


def _femur_shape(bone: Surface, head_points: np.ndarray, socket_frame: Frame | None,
                 opening: np.ndarray | None, name: str) -> Frame:
    return long_bone_frame(bone, head_points, opening=opening, reference=socket_frame,
                           name=name)


def _femur_landmarks(marks: Landmarks, shape: Frame) -> Frame | None:
    if marks.find_set(FEMUR_SETS, shape.side) is None:
        return None
    p1 = shape.details.get("p1")
    return femur_landmark_frame(marks, head_centre=shape.origin, anterior_hint=shape.axes[1],
                                p1=None if p1 is None else np.asarray(p1), side=shape.side,
                                name=shape.bone)


def _pelvis_landmarks(marks: Landmarks, shape: Frame) -> Frame | None:
    if marks.find_set(PELVIS_SETS) is None:
        return None
    return pelvis_landmark_frame(marks, origin=shape.origin, name=shape.bone)


#: The hip's frame rules by name (:attr:`cargen_fe.joints.Joint.frames`).
RULES = {
    "femur": FrameRule(_femur_shape, _femur_landmarks, _sets(FEMUR_SETS)),
    "hemipelvis": FrameRule(hemipelvis_frame, _pelvis_landmarks, _sets(PELVIS_SETS)),
}
