"""Cartilage generation parameters: frozen dataclasses with the paper's defaults, in mm.

The paper counts its trimming in triangle layers and its curvature neighbourhood in rings,
which mean different widths on bones meshed at different resolutions. Here every width is
in millimetres, measured along the bone surface. The defaults were calibrated on the shared
hip (edges about 1 mm on the femur and 1.5 mm on the pelvis) so that coverage area and mean
thickness match what the research code produces there with the paper's parameters (femoral
5891 mm^2 / 0.84 mm, acetabular 3122 mm^2 / 0.99 mm); being widths, they then mean the same
on a bone meshed at 0.5 mm or 2.4 mm. (The acetabular trim is 0 mm: the research code's
two-layer trim combined with its distance filter yields a region as large as our untrimmed
distance-filtered one.)
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar

from ..config import load_toml_overrides, override, to_toml
from ..errors import InputError

__all__ = ["FemoralParams", "AcetabularParams", "InterfaceParams", "HipParams",
           "load_params", "params_to_toml", "SECTIONS"]

_POSITIVE = {"delta", "curvature_radius", "thickness_factor", "growth_limit"}
_NON_NEGATIVE = {"trim_width", "extrusion_trim_width", "rim_thickness", "clearance",
                 "contact_tolerance"}


def _check(obj: Any) -> None:
    """Range checks shared by the parameter sections (raise InputError naming the value)."""
    section = obj.SECTION
    for f in fields(obj):
        v = getattr(obj, f.name)
        where = f"parameter {section}.{f.name}"
        if isinstance(v, float) and math.isnan(v):
            raise InputError(f"{where} is NaN")
        if f.name in _POSITIVE and v <= 0:
            raise InputError(f"{where} must be positive, got {v}")
        if f.name in _NON_NEGATIVE and v < 0:
            raise InputError(f"{where} must be >= 0, got {v}")
        if f.name == "blend_order" and v not in (1, 2, 3):
            raise InputError(f"{where} must be 1, 2 or 3, got {v}")
        if f.name == "curvature_measure" and v not in ("mean", "gaussian", "max", "min"):
            raise InputError(f"{where} must be mean, gaussian, max or min, got {v!r}")
        if f.name == "max_iterations" and v < 1:
            raise InputError(f"{where} must be at least 1, got {v}")


@dataclass(frozen=True)
class _Section:
    """A parameter section: its values are range-checked when it is made."""

    SECTION: ClassVar[str] = ""

    def __post_init__(self) -> None:
        _check(self)


@dataclass(frozen=True)
class _Layer(_Section):
    """What both hip cartilages take: the attached region and the thickness."""

    delta: float = 3.0
    trim_width: float = 0.0
    thickness_factor: float = 0.5
    blend_order: int = 2
    rim_thickness: float = 0.1


@dataclass(frozen=True)
class FemoralParams(_Layer):
    """Femoral cartilage (primary bone: femur; secondary: pelvis).

    Attributes
    ----------
    delta : float
        Distance filter (mm): femur faces whose barycentre lies within ``delta`` of the pelvis
        start the region (paper: 4.2).
    trim_width : float
        Band removed along the region's rim (mm, along the surface); paper: 7 triangle layers
        (calibrated equivalent on the shared hip: 5 mm).
    curvature_radius : float
        Neighbourhood of the quadric curvature fit (mm); paper: 20 rings (about 18 mm on
        the shared hip's 1 mm edges).
    curvature_measure : str
        ``mean`` (default), ``gaussian``, ``max`` or ``min``.
    kappa_min, kappa_max : float
        Faces whose curvature lies in this range (1/mm) are added by region growing
        (paper: 0.026 and inf).
    growth_limit : float
        Safeguard: growth never reaches farther than this (mm) from the initial region.
    thickness_factor : float
        Thickness = factor x distance to the pelvis (0.5: each side takes half the gap).
    blend_order : int
        1 harmonic, 2 biharmonic blending to the rim (paper: 2).
    rim_thickness : float
        The rim is blunted to this minimum thickness (mm) instead of a knife edge, so that
        volumetric meshes have no slivers there.
    """

    SECTION: ClassVar[str] = "femoral"

    delta: float = 4.2
    trim_width: float = 5.0
    curvature_radius: float = 18.0
    curvature_measure: str = "mean"
    kappa_min: float = 0.026
    kappa_max: float = math.inf
    growth_limit: float = 35.0


@dataclass(frozen=True)
class AcetabularParams(_Layer):
    """Acetabular (pelvic) cartilage (primary bone: pelvis; secondary: femur).

    Attributes
    ----------
    delta : float
        Distance filter (mm) (paper: 3).
    trim_width : float
        Band removed along the rim of the bone-attached region (mm); paper: 2 layers
        (calibrated equivalent on the shared hip: 0 mm, see the module notes).
    extrusion_trim_width : float
        Further band removed to get the extruded part (mm); research code: 2 more layers.
        Between it and the rim the thickness is blended to zero.
    thickness_factor, blend_order, rim_thickness
        As for :class:`FemoralParams`.
    """

    SECTION: ClassVar[str] = "acetabular"

    extrusion_trim_width: float = 1.5


@dataclass(frozen=True)
class InterfaceParams(_Section):
    """Cartilage-cartilage interface.

    Attributes
    ----------
    clearance : float
        Minimum gap kept between the two cartilages (mm); 0 lets them touch but never
        interpenetrate.
    contact_tolerance : float
        Faces of one articulating surface within this distance of the other count as
        contact area (mm).
    max_iterations : int
        Rounds of the exact triangle-level check and fix.
    """

    SECTION: ClassVar[str] = "interface"

    clearance: float = 0.0
    contact_tolerance: float = 0.1
    max_iterations: int = 30


@dataclass(frozen=True)
class HipParams:
    """All parameters of hip cartilage generation (change them with
    :func:`cargen_fe.config.override`, e.g. ``override(HipParams(), {"femoral.delta": 4.5})``)."""

    femoral: FemoralParams = field(default_factory=FemoralParams)
    acetabular: AcetabularParams = field(default_factory=AcetabularParams)
    interface: InterfaceParams = field(default_factory=InterfaceParams)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {f.name: asdict(getattr(self, f.name)) for f in fields(self)}


#: The parameter sections (``--set`` keys starting with one of these are parameters).
SECTIONS = tuple(f.name for f in fields(HipParams))


def load_params(path: str | os.PathLike[str] | None = None, base: HipParams | None = None
                ) -> HipParams:
    """Read parameters from a TOML file with ``[femoral]``, ``[acetabular]``, ``[interface]``
    tables; missing values keep those of ``base`` (default: the defaults)."""
    params = base or HipParams()
    if path is None:
        return params
    values = load_toml_overrides(path)
    try:
        return override(params, values, what="parameter")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def params_to_toml(params: HipParams) -> str:
    """The parameters as TOML text (loadable with :func:`load_params`)."""
    return to_toml(params, "cargen_fe cartilage parameters (mm, 1/mm)")
