"""Parameters of the gap cartilages (sacroiliac joint, pubic symphysis), in mm and degrees.

The paper's gap parameters (supplementary table): sacroiliac delta 4.6 mm, no trimming;
pubic delta 6 mm, one trim layer; thickness factor 1 (the layer fills the gap). Here the
distance filter is **derived from each joint's own gap** by default: a joint space of 1 mm and
one of 5 mm both get the whole articular surface, and moving a bone away moves ``delta``
with it. The trims are widths in mm along the bone surface.

Change values with :func:`cargen_fe.config.override` and dotted keys whose section is the
joint: ``override(GapParams(), {"sacroiliac.delta": 5.0})`` (``--set sacroiliac.delta=5`` on
the command line).
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field, fields
from typing import ClassVar

from ..config import load_toml_overrides, override, to_toml
from ..errors import InputError

__all__ = ["GAP_JOINTS", "GapJointParams", "SacroiliacParams", "PubicParams", "GapParams",
           "GAP_SECTIONS", "load_gap_params", "gap_params_to_toml"]

#: The gap joints and the roles of their bones (primary: the bottom; secondary: the top).
GAP_JOINTS = {"sacroiliac": ("hemipelvis (ilium)", "sacrum"),
              "pubic": ("left hemipelvis", "right hemipelvis")}


@dataclass(frozen=True)
class GapJointParams:
    """One gap joint's parameters.

    Attributes
    ----------
    delta : float
        Distance filter (mm): primary faces facing the secondary within ``delta`` of it form
        the layer's footprint. 0 (default): derived from the joint as ``core gap +
        delta_margin`` (the value used is recorded in ``params.toml``); the core gap is the
        distance within which the closest 100 mm^2 of the primary faces facing the secondary
        lie (robust: spikes and osteophytes cover a few mm^2).
    delta_margin : float
        Added to the joint's core gap to derive ``delta``: 2.3 mm, the paper's sacroiliac
        delta (4.6 mm) minus the core gap (2.27 mm) of the paper's own subject, the shared
        hip's sacroiliac joint.
    trim_width : float
        Band removed along the rim of the distance-filtered region (mm along the surface);
        sacroiliac 0 (paper: no trimming), pubic 1.5 (paper: one layer = 1.5 mm on the shared
        pelvis's triangles).
    max_angle : float
        A primary face belongs to the joint only where its normal makes at most this angle
        (degrees) with the direction to its closest secondary point: faces that merely lie
        near the other bone (rim side walls, the far side of a ridge) would fold the layer.
    min_thickness : float
        The layer is refused where the bones come closer than this (mm): a gap below it is
        below what a CT/MRI segmentation resolves, and the layer there would be degenerate.
    """

    delta: float = 0.0
    delta_margin: float = 2.3
    trim_width: float = 0.0
    #: the section name (the joint), set by the subclasses
    SECTION: ClassVar[str] = ""
    max_angle: float = 60.0
    min_thickness: float = 0.3

    def __post_init__(self) -> None:
        """Range checks, naming the parameter (:class:`~cargen_fe.errors.InputError`)."""
        where = f"parameter {self.SECTION}"
        negative = [k for k, v in asdict(self).items() if not v >= 0]  # NaN is not >= 0 either
        if negative:
            k = negative[0]
            raise InputError(f"{where}.{k} must be a number >= 0, got {getattr(self, k)}")
        zero = [k for k in ("delta_margin", "min_thickness") if getattr(self, k) == 0]
        if zero:
            raise InputError(f"{where}.{zero[0]} must be positive, got 0")
        if not 0 < self.max_angle < 90:
            raise InputError(f"{where}.max_angle must lie in (0, 90) degrees, got "
                             f"{self.max_angle}")

    @property
    def derived_delta(self) -> bool:
        """True when ``delta`` is derived from the joint (``delta == 0``)."""
        return self.delta == 0


@dataclass(frozen=True)
class SacroiliacParams(GapJointParams):
    """Sacroiliac joint: primary the hemipelvis (ilium), secondary the sacrum."""

    SECTION: ClassVar[str] = "sacroiliac"


@dataclass(frozen=True)
class PubicParams(GapJointParams):
    """Pubic symphysis: primary the left hemipelvis, secondary the right one."""

    SECTION: ClassVar[str] = "pubic"

    trim_width: float = 1.5


@dataclass(frozen=True)
class GapParams:
    """The parameters of both gap joints (one section per joint)."""

    sacroiliac: SacroiliacParams = field(default_factory=SacroiliacParams)
    pubic: PubicParams = field(default_factory=PubicParams)

    def joint(self, joint: str) -> GapJointParams:
        """The section of ``joint`` (``"sacroiliac"`` or ``"pubic"``)."""
        if joint not in GAP_JOINTS:
            raise InputError(f"unknown gap joint {joint!r}; use {' or '.join(GAP_JOINTS)}")
        section: GapJointParams = getattr(self, joint)
        return section


#: The gap parameter sections (``--set`` keys starting with one of these).
GAP_SECTIONS = tuple(f.name for f in fields(GapParams))


def load_gap_params(path: str | os.PathLike[str] | None = None, base: GapParams | None = None
                    ) -> GapParams:
    """Read gap parameters from a TOML file with ``[sacroiliac]`` and/or ``[pubic]`` tables
    (other tables are ignored, so one file can hold the hip's parameters too)."""
    params = base or GapParams()
    if path is None:
        return params
    values = {k: v for k, v in load_toml_overrides(path).items()
              if k.split(".", 1)[0] in GAP_SECTIONS}
    try:
        return override(params, values, what="parameter")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def gap_params_to_toml(params: GapParams, joint: str | None = None, delta_used: float | None = None,
                       note: str = "") -> str:
    """The gap parameters as TOML (loadable with :func:`load_gap_params`).

    Parameters
    ----------
    params : GapParams
    joint : str, optional
        The joint a layer was made for; with ``delta_used`` its ``delta`` is written as the
        value used (a derived delta then reads back as that value), ``note`` beside it.
    """
    notes = {}
    if joint is not None and delta_used is not None:
        params = override(params, {f"{joint}.delta": float(delta_used)}, what="parameter")
        if note:
            notes[f"{joint}.delta"] = note
    head = "cargen_fe gap cartilage parameters (mm, degrees)"
    if joint is not None:
        head += f"; this layer: {joint}"
    return to_toml(params, header=head, notes=notes)
