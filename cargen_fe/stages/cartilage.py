"""The cartilage stage (``1_cartilage``): bones -> the joint's cartilages (and gap layers).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..bones.read import read_bones
from ..cartilage.checks import gap_checks, require_gap_checks
from ..cartilage.gap import generate_gap_cartilage
from ..cartilage.generate import (
    GapResult,
    JointCartilage,
    generate_cartilage,
    with_gap_layer,
)
from ..cartilage.measures import gap_measures
from ..cartilage.params import CartilageParams, GapParams
from ..cartilage.store import layer_files, write_cartilage_dir
from ..joints import get_joint
from ..surface import Surface
from .bones import BoneFiles
from .output import Progress, StageOutput, quiet

__all__ = ["CartilageOptions", "cartilage_stage", "gap_result"]


@dataclass(frozen=True)
class CartilageOptions:
    """Choices of the cartilage stage.

    Attributes
    ----------
    params : CartilageParams
        Cartilage parameters; ``params.joint`` is the joint.
    units : {"auto", "mm", "cm", "m"}
        Units of the bone files (``auto``: mm, or metres with a warning for a bone smaller
        than 1 unit across).
    picture : bool
        Also render ``cartilage.png``.
    gap_params : GapParams
        Parameters of the gap layers (used when a gap layer's secondary bone is given).
    """

    params: CartilageParams = field(default_factory=CartilageParams)
    units: str = "auto"
    picture: bool = False
    gap_params: GapParams = field(default_factory=GapParams)


def gap_result(primary: Surface, secondary: Surface, layer: str, params: GapParams,
               read_seconds: float = 0.0) -> GapResult:
    """Generate, check (raising on a failed check) and measure a gap layer."""
    gc = generate_gap_cartilage(primary, secondary, layer, params)
    checks = gap_checks(gc)
    require_gap_checks(gc, checks)
    gc.info.setdefault("timings_s", {})["checks"] = checks.seconds
    if read_seconds:
        gc.info["timings_s"]["read and clean"] = read_seconds
    return GapResult(gc, gap_measures(gc), checks, params)


def _stale(joint: str) -> tuple[str, ...]:
    """Files of a folder of this joint that a run without its gap layers does not write."""
    j = get_joint(joint)
    return tuple(f for g in j.gap_layers for f in (*layer_files(g.name), f"{g.secondary}.ply"))


def cartilage_stage(bones: BoneFiles, outdir: str | os.PathLike[str],
                    options: CartilageOptions | None = None, *,
                    progress: Progress | None = None,
                    labels: Mapping[str, str] | None = None) -> StageOutput[JointCartilage]:
    """Read and clean the bones, generate the joint's cartilages, write the cartilage folder.

    The bones are used as given: in a run they are the bones stage's (``0_bones``, adapted
    to their joints by :func:`~cargen_fe.stages.bones.bones_stage`); the cleaned (and, under
    the cartilage, repaired) bones are written out and are *the* bones of the mesh stage.
    A gap layer's secondary bone among ``bones`` (the hip's ``sacrum``) adds that layer (on
    the repaired primary bone).

    Parameters
    ----------
    bones : mapping or sequence of path-like
        The bone files by the joint's bone names or roles, or the head's and the socket's
        bone in that order (see :func:`~cargen_fe.stages.bones.bones_stage`).
    outdir : path-like
        The cartilage folder (see :mod:`cargen_fe.cartilage.store`).
    options : CartilageOptions, optional
    progress : callable, optional
        Receives one line per step.
    labels : mapping, optional
        Labels of the bones in messages (default the file names): a run gives the names of
        the files the bones stage read.

    Returns
    -------
    StageOutput
        ``value`` the :class:`~cargen_fe.cartilage.generate.JointCartilage`; ``summary`` its
        measures (a gap layer's under its name).
    """
    opt = options or CartilageOptions()
    say = progress or quiet
    j = get_joint(opt.params.joint)
    files = {k: Path(v) for k, v in j.order_bones(bones).items()}
    outdir = Path(outdir)
    read = read_bones(files, opt.units, labels=labels, progress=say)
    say("generating cartilage ...")
    jc = generate_cartilage(read[j.head.bone], read[j.socket.bone], opt.params, joint=j)
    jc.timings["read and clean"] = read.seconds
    for g in j.layers_for(files):
        say(f"generating the {g.name} layer ...")
        jc = with_gap_layer(jc, gap_result(jc.bones[g.primary], read[g.secondary], g.name,
                                           opt.gap_params))
    written = write_cartilage_dir(outdir, jc, extra={
        "inputs": {k: str(v) for k, v in files.items()},
        "cleaning": {k: rep.to_dict() for k, rep in read.cleaning.items()}},
        stale=_stale(j.name))
    if opt.picture:
        from ..cartilage.picture import cartilage_picture

        written.append(cartilage_picture(jc, outdir / "cartilage.png"))
    return StageOutput(jc, tuple(written), jc.measures_dict())
