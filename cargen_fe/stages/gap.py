"""The gap stage (``cargen-fe gap``): two bones -> the layer of a gap joint on its own.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..bones.read import read_bones
from ..cartilage.generate import JointCartilage, gap_layer_cartilage
from ..cartilage.params import GapParams
from ..cartilage.store import write_cartilage_dir
from ..joints import PRIMARY, SECONDARY, get_gap_layer
from .cartilage import gap_result
from .output import Progress, StageOutput, quiet

__all__ = ["GapOptions", "gap_stage"]


@dataclass(frozen=True)
class GapOptions:
    """Choices of the gap stage (``cargen-fe gap``).

    Attributes
    ----------
    layer : {"sacroiliac", "pubic"}
    params : GapParams
    units : {"auto", "mm", "cm", "m"}
    picture : bool
        Also render ``cartilage.png``.
    """

    layer: str = "sacroiliac"
    params: GapParams = field(default_factory=GapParams)
    units: str = "auto"
    picture: bool = False


def gap_stage(primary: str | os.PathLike[str], secondary: str | os.PathLike[str],
              outdir: str | os.PathLike[str], options: GapOptions | None = None, *,
              progress: Progress | None = None) -> StageOutput[JointCartilage]:
    """Read and clean two bones, generate a gap layer, check it, write the cartilage folder
    (:mod:`cargen_fe.cartilage.store`; bones ``primary`` and ``secondary``).

    Parameters
    ----------
    primary, secondary : path-like
        The layer's bones (:attr:`~cargen_fe.joints.GapLayer.primary_label`,
        :attr:`~cargen_fe.joints.GapLayer.secondary_label`).
    outdir : path-like
    options : GapOptions, optional
    progress : callable, optional

    Returns
    -------
    StageOutput
        ``value`` the :class:`~cargen_fe.cartilage.generate.JointCartilage` of the layer;
        ``summary`` its measures and checks under the layer's name.

    Raises
    ------
    CartilageError
        No joint, bones closer than the minimum thickness, or a failed check (nothing is
        written then).
    """
    opt = options or GapOptions()
    say = progress or quiet
    layer = get_gap_layer(opt.layer).name
    files = {PRIMARY: Path(primary), SECONDARY: Path(secondary)}
    read = read_bones(files, opt.units, progress=say)
    say(f"generating the {layer} layer ...")
    res = gap_result(read[PRIMARY], read[SECONDARY], layer, opt.params, read.seconds)
    jc = gap_layer_cartilage(res)
    outdir = Path(outdir)
    written = write_cartilage_dir(outdir, jc, extra={
        "layer": layer, "primary": read[PRIMARY].name, "secondary": read[SECONDARY].name,
        "inputs": {k: str(v) for k, v in files.items()},
        "cleaning": {k: rep.to_dict() for k, rep in read.cleaning.items()}})
    if opt.picture:
        from ..cartilage.picture import cartilage_picture

        written.append(cartilage_picture(jc, outdir / "cartilage.png"))
    return StageOutput(jc, tuple(written), jc.measures_dict())
