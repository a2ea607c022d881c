"""How a joint's bones get their anatomical frames: a :class:`FrameRule` per bone.

A joint names one rule for its head's bone and one for its socket's
(:attr:`cargen_fe.joints.Joint.frames`); the rules live with the joint's anatomy (the hip's
in :mod:`.hip_frames`, the shoulder's in :mod:`.shoulder`) and are looked up by
:data:`~.joint_load.FRAME_RULES`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .frame import Frame
from .landmarks import Landmarks

__all__ = ["FrameRule"]


@dataclass(frozen=True)
class FrameRule:
    """How one bone's frame is found.

    Attributes
    ----------
    shape : callable
        The frame from the bone's shape. A socket bone's rule is called as
        ``shape(bone, socket_points, name=bone_name)``; a head bone's as
        ``shape(bone, head_points, socket_frame, socket_opening, bone_name)``.
    landmarks : callable or None
        ``landmarks(marks, shape_frame) -> Frame or None``: the frame from landmarks (placed
        on the bones), the shape's frame giving the side, the origin and whatever the
        landmarks leave open; None when the file has no complete set. None when the bone
        has no landmark frame.
    needs : str
        The landmark sets the landmark frame takes, for messages (``"P2+MPC+LPC or ..."``).
    """

    shape: Callable[..., Frame]
    landmarks: Callable[[Landmarks, Frame], Frame | None] | None = None
    needs: str = ""
