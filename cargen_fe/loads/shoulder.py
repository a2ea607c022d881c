"""The shoulder's frames from the shape: the scapula's glenoid frame and the humerus's.

**Scapula** (:func:`scapula_frame`), origin the glenoid's centre (the centroid of the glenoid
cartilage's footprint):

* *lateral*: the normal of the plane fitted to the glenoid face (its smallest principal
  axis), turned away from the scapula's surface centroid (the body lies medial);
* *superior*: the glenoid face's long axis (its largest principal axis in the plane: the
  face is pear-shaped, longer superior-inferior), turned away from the bone's point
  farthest from the glenoid (the inferior angle). Where the face is nearly round (axes
  within :data:`ROUND_GLENOID` of each other) the direction away from that farthest point,
  in the glenoid's plane, is superior;
* *anterior*: across both, on the side where the scapula is not: its surface (the spine,
  the acromion, the body behind the glenoid) lies posterior of the glenoid centre. That
  offset, at least :data:`MIN_POSTERIOR` mm, tells a right scapula from a left one. Below
  it the side is not known: the frame is a right one with ``details["side_assumed"]``, and
  a load with an anterior component in it is refused (:func:`~.joint_load.resolve_load`);
  the compression cases, along the lateral axis, do not depend on the side.

This is the glenoid frame the OrthoLoad shoulder data are given in ("Xg forward, Yg upward,
Zg lateral", Bergmann et al. 2011, J Biomech 44:1543), in the project's axis order
(lateral, anterior, superior). How far it lies from the ISB scapula frame (Wu et al. 2005,
J Biomech 38:981: root of the spine to the acromial angle) built from a specimen's landmarks
is measured in the shoulder tutorial (``tests/test_real_shoulder.py``).

**Humerus** (:func:`humerus_frame`): origin the head's centre (a robust sphere fit of the
humeral cartilage's footprint); *superior* the humerus's long axis (its principal axis,
turned toward the head); *lateral* the scapula's lateral axis across the shaft (the arm as
scanned); *anterior* across both with the scapula's handedness. The ISB humerus frame needs
the epicondyles, which a shoulder scan often does not hold; the shoulder's load cases are
given in the scapula's frame, so the humerus frame is reported, not used for the force.
"""

from __future__ import annotations

import logging

import numpy as np

from ..errors import GeometryError, InputError
from ..geometry.fitting import unit
from ..geometry.sphere import fit_sphere
from ..surface import Surface
from .frame import Frame, area_centroid, principal_axis
from .frame_rules import FrameRule

log = logging.getLogger(__name__)

__all__ = ["scapula_frame", "humerus_frame", "ROUND_GLENOID", "MIN_POSTERIOR", "MIN_LENGTH",
           "RULES"]

#: A glenoid whose long axis is less than this factor longer than its short one is treated
#: as round (its long axis does not tell superior).
ROUND_GLENOID = 1.15
#: The scapula's surface centroid must lie at least this far (mm) posterior of the glenoid
#: centre to tell the side (``details["posterior_offset_mm"]`` reports it).
MIN_POSTERIOR = 2.0
#: The humerus must reach at least this many head radii from the head's centre along its
#: axis for a long axis.
MIN_LENGTH = 2.5


def scapula_frame(bone: Surface, socket_points: np.ndarray, name: str = "scapula") -> Frame:
    """The scapula's glenoid frame from its shape (see the module docstring).

    Parameters
    ----------
    bone : Surface
        The scapula (mm).
    socket_points : (n, 3) float
        Points on the glenoid face (its cartilage footprint's vertices).
    name : str
        The bone's name for the frame and messages.

    Returns
    -------
    Frame
        ``details`` holds the glenoid's extents (along its long and short axes), the
        farthest point's distance, the posterior offset and how superior was found.

    Raises
    ------
    GeometryError
        Too few glenoid points, or superior cannot be found.
    """
    g = np.asarray(socket_points, dtype=np.float64)
    if len(g) < 10:
        raise GeometryError(f"{bone.name}: {len(g)} points on the glenoid face; the {name} "
                            "frame needs its face")
    origin = g.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov((g - origin).T))
    lateral = vecs[:, 0]
    centroid = area_centroid(bone)
    if lateral @ (centroid - origin) > 0:
        lateral = -lateral
    far = bone.points[np.argmax(np.linalg.norm(bone.points - origin, axis=1))]
    to_far = far - origin
    ext = np.sqrt(np.maximum(vals, 0.0))
    span = [float(np.ptp((g - origin) @ vecs[:, k])) for k in (2, 1)]
    if ext[2] >= ROUND_GLENOID * ext[1]:
        long = unit(vecs[:, 2] - (vecs[:, 2] @ lateral) * lateral)
        superior = -long if long @ to_far > 0 else long
        how = "the glenoid's long axis, away from the bone's farthest point"
    else:
        across = to_far - (to_far @ lateral) * lateral
        if np.linalg.norm(across) < 1e-6 * max(float(np.linalg.norm(to_far)), 1.0):
            raise GeometryError(f"{bone.name}: the glenoid is round and the bone's farthest "
                                "point lies on its axis: superior cannot be found")
        superior = -unit(across)
        how = "away from the bone's farthest point, in the glenoid's plane (a round glenoid)"
    right_anterior = np.cross(superior, lateral)
    offset = float((centroid - origin) @ right_anterior)
    assumed = abs(offset) < MIN_POSTERIOR
    # the bone lies posterior: a right scapula has it on -right_anterior
    anterior = right_anterior if offset < 0 or assumed else -right_anterior
    side = "right" if offset < 0 or assumed else "left"
    if assumed:
        cue = (f"assumed right: the surface lies {abs(offset):.1f} mm in front of or behind "
               f"the glenoid centre (at least {MIN_POSTERIOR:g} mm tells the side)")
        log.warning("%s: the %s's side cannot be told from its shape (%s); loads with an "
                    "anterior component are refused", bone.name, name, cue)
        how_a = "anterior for a right scapula (the side is not known)"
    else:
        cue = f"{side} (the surface lies {abs(offset):.1f} mm posterior)"
        how_a = "anterior away from the bone (it lies posterior of the glenoid)"
    axes = np.vstack([lateral, anterior, superior])
    return Frame(name, origin, axes,
                 method=(f"{name} from its shape: origin the glenoid's centre, lateral the "
                         f"glenoid face's normal, superior {how}, {how_a}"),
                 details={"glenoid_extent_mm": [round(e, 1) for e in span],
                          "farthest_point_mm": round(float(np.linalg.norm(to_far)), 1),
                          "posterior_offset_mm": round(abs(offset), 1),
                          "superior": how, "side_cue": cue, "side_assumed": assumed})


def humerus_frame(bone: Surface, head_points: np.ndarray, socket_frame: Frame | None,
                  opening: np.ndarray | None = None, name: str = "humerus") -> Frame:
    """The humerus's frame from its shape and the scapula's (see the module docstring).

    Parameters
    ----------
    bone : Surface
        The humerus (mm).
    head_points : (n, 3) float
        Points on the humeral head (its cartilage footprint's vertices).
    socket_frame : Frame
        The scapula's frame: its lateral axis across the shaft is the humerus's lateral,
        its handedness the side.
    opening : (3,) float, optional
        Unused (the rule's common signature).
    name : str
        The bone's name for the frame and messages.

    Raises
    ------
    InputError
        Too little humerus segmented for a long axis.
    GeometryError
        No scapula frame, or the shaft is parallel to the glenoid's axis.
    """
    if socket_frame is None:
        raise GeometryError(f"the {name} frame needs the scapula's")
    head = fit_sphere(head_points)
    c, r = head.centre, head.radius
    axis = principal_axis(bone, c)
    reach = float(((c - bone.points) @ axis).max())
    if reach < MIN_LENGTH * r:
        raise InputError(f"{bone.name}: the {name} reaches {reach:.0f} mm from its head's "
                         f"centre along its axis; its frame needs at least {MIN_LENGTH:g} "
                         f"head radii ({MIN_LENGTH * r:.0f} mm) - segment more of the shaft")
    lat = socket_frame.axes[0] - (socket_frame.axes[0] @ axis) * axis
    if np.linalg.norm(lat) < 0.1:
        raise GeometryError(f"{bone.name}: the {name}'s axis is parallel to the glenoid's "
                            "axis; its lateral direction cannot be found")
    lateral = unit(lat)
    anterior = np.cross(axis, lateral)
    if socket_frame.side == "left":
        anterior = -anterior
    axes = np.vstack([lateral, anterior, axis])
    return Frame(name, c, axes,
                 method=(f"{name} from its shape: origin the head's centre (sphere fit), "
                         "superior its long axis, lateral the scapula's lateral across it"),
                 details={"head_radius_mm": round(float(r), 2),
                          "head_fit_sigma_mm": round(float(head.sigma), 3),
                          "length_from_head_mm": round(reach, 1),
                          "side_cue": f"the scapula's ({socket_frame.side})"})


#: The shoulder's frame rules by name (:attr:`cargen_fe.joints.Joint.frames`): from the
#: shape only.
RULES = {"scapula": FrameRule(scapula_frame), "humerus": FrameRule(humerus_frame)}
