"""The bones stage (``0_bones``): bone files -> cleaned bones, adapted to their joints.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..bones.adapt import adapt_bones
from ..bones.params import BoneMeshParams
from ..bones.read import JointBones, read_bones
from ..bones.store import write_bones_dir
from ..joints import get_joint
from .output import Progress, StageOutput, quiet

__all__ = ["BonesOptions", "bones_stage", "joint_pairs"]

BoneFiles = Mapping[str, str | os.PathLike[str]] | Sequence[str | os.PathLike[str]]


@dataclass(frozen=True)
class BonesOptions:
    """Choices of the bones stage.

    Attributes
    ----------
    joint : str
        The joint preset (:data:`cargen_fe.joints.JOINTS`) that names the bones.
    params : BoneMeshParams
        ``mode`` ``"graded"`` adapts the bones to their joints, ``"full"`` keeps the cleaned
        segmentation; the sizes (see :mod:`cargen_fe.bones.adapt`).
    units : {"auto", "mm", "cm", "m"}
        Units of the bone files.
    """

    joint: str = "hip"
    params: BoneMeshParams = field(default_factory=BoneMeshParams)
    units: str = "auto"


def joint_pairs(joint: str, bones: Sequence[str]) -> list[tuple[str, str]]:
    """The pairs of bones that face each other in a model of ``bones``: the joint's two
    bones, and each gap layer's primary and secondary."""
    j = get_joint(joint)
    return [j.bones, *((g.primary, g.secondary) for g in j.layers_for(bones))]


def bones_stage(bones: BoneFiles, outdir: str | os.PathLike[str],
                options: BonesOptions | None = None, *, progress: Progress | None = None,
                labels: Mapping[str, str] | None = None) -> StageOutput[JointBones]:
    """Read and clean a model's bones and adapt them to their joints: the bones of the model.

    With ``params.mode = "graded"`` each bone is remeshed to a size field set by its joints
    (:func:`~cargen_fe.bones.adapt.adapt_bones`: each bone to every joint and gap layer it is
    part of); with ``"full"`` the cleaned bones
    are kept as segmented. Written to ``outdir`` (see :mod:`cargen_fe.bones.store`) for the
    cartilage stage.

    Parameters
    ----------
    bones : mapping or sequence of path-like
        The bone files by the joint's bone names or roles (``{"humerus": ..., "scapula":
        ...}``, ``{"head": ..., "socket": ...}``), or the head's and the socket's
        bone in that order.
    outdir : path-like
        The bones folder.
    options : BonesOptions, optional
    progress : callable, optional
        Receives one line per step.
    labels : mapping, optional
        Bone name -> label in messages (default: the file names).

    Returns
    -------
    StageOutput
        ``value`` the :class:`~cargen_fe.bones.read.JointBones`; ``summary``
        ``{"joint", "bone_mesh": {"mode", "<bone>": report, ...}, "faces": {...},
        "seconds": {...}}``.
    """
    opt = options or BonesOptions()
    say = progress or quiet
    j = get_joint(opt.joint)
    files = {k: Path(v) for k, v in j.order_bones(bones).items()}
    read = read_bones(files, opt.units, labels=labels, progress=say)
    bm = opt.params
    adapted: dict[str, Any] = {"mode": bm.mode}
    out = read
    t_adapt = 0.0
    if bm.mode == "graded":
        say(f"adapting the bones: {bm.joint_size:g} mm in the joint, up to {bm.far_size:g} mm "
            "away from it ...")
        t1 = time.perf_counter()
        out = adapt_bones(read, bm, joint_pairs(j.name, list(files)), progress=say)
        t_adapt = time.perf_counter() - t1
        adapted.update({k: r.to_dict() for k, r in out.adaptation.items()})
    seconds = {"read and clean": round(read.seconds, 3), "adapt": round(t_adapt, 3)}
    record = {"joint": j.name, "inputs": {k: str(v) for k, v in files.items()},
              "cleaning": {k: rep.to_dict() for k, rep in read.cleaning.items()},
              "bone_mesh": adapted, "seconds": seconds}
    written = write_bones_dir(outdir, out.bones, record)
    return StageOutput(out, tuple(written), {"joint": j.name, "bone_mesh": adapted,
                                             "faces": out.faces, "seconds": seconds})
