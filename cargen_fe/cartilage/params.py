"""Cartilage generation parameters: frozen dataclasses, in mm and degrees.

Every width is in millimetres measured along the bone surface, so it means the same on a
bone meshed at 0.5 mm or 2.4 mm (the paper counts trimming in triangle layers and the
curvature neighbourhood in rings). The distance filters are not fixed numbers: by default
they are derived from each hip's own joint space (:mod:`.joint`), so a hip with a 1 mm
joint space and one with 4.5 mm both get their whole articulating region; a value the user
sets always wins. :meth:`HipParams.resolve` fills in the derived values and says where each
value came from (``default``, ``derived`` from this hip, or ``user``); ``params.toml``
records both.

:meth:`HipParams.paper` is the method of the paper (and of its research code) in mm: fixed
distance filters without the facing test, the paper's thickness blend. Its widths were
calibrated on the shared hip (edges about 1 mm on the femur and 1.5 mm on the pelvis) so that
coverage area and mean thickness match the research code's there (femoral 5891 mm^2 /
0.84 mm, acetabular 3122 mm^2 / 0.99 mm). (Its acetabular trim is 0 mm: the research code's
two-layer trim combined with its distance filter yields a region as large as our untrimmed
distance-filtered one.)
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, ClassVar

from ..config import load_toml_overrides, override, to_toml
from ..errors import InputError

__all__ = ["FemoralParams", "AcetabularParams", "ThicknessParams", "JointParams",
           "RepairParams", "InterfaceParams", "BoneMeshParams", "HipParams", "load_params",
           "params_to_toml", "SECTIONS", "PRESETS", "THICKNESS_MODELS", "BONE_MESH_MODES"]

#: Thickness models (see :mod:`cargen_fe.cartilage.thickness`).
THICKNESS_MODELS = ("taper", "paper")
#: ``bone_mesh.mode`` values: adapt the bones to a size field, or keep the segmentation's.
BONE_MESH_MODES = ("graded", "full")

_POSITIVE = {"delta", "curvature_radius", "thickness_factor", "growth_limit", "reach",
             "bandwidth", "max_gap", "target_gap", "max_move", "joint_size", "far_size",
             "growth", "tolerance"}
_NON_NEGATIVE = {"trim_width", "extrusion_trim_width", "rim_thickness", "clearance",
                 "contact_tolerance", "rim_width", "touch_gap", "rings", "joint_distance"}
_ANGLES = {"facing_angle", "sliver_angle"}
_FRACTIONS = {"valley_fraction", "max_touch_fraction"}


def _check(obj: Any) -> None:
    """Range checks shared by the parameter sections (raise InputError naming the value)."""
    section = obj.SECTION
    for f in fields(obj):
        v = getattr(obj, f.name)
        where = f"parameter {section}.{f.name}"
        if v is None:
            continue
        if isinstance(v, float) and math.isnan(v):
            raise InputError(f"{where} is NaN")
        if f.name in _POSITIVE and v <= 0:
            raise InputError(f"{where} must be positive, got {v}")
        if f.name in _NON_NEGATIVE and v < 0:
            raise InputError(f"{where} must be >= 0, got {v}")
        if f.name in _ANGLES and not 0 < v <= 180:
            raise InputError(f"{where} must be in (0, 180] degrees, got {v}")
        if f.name in _FRACTIONS and not 0 < v < 1:
            raise InputError(f"{where} must lie between 0 and 1, got {v}")
        if f.name == "blend_order" and v not in (1, 2, 3):
            raise InputError(f"{where} must be 1, 2 or 3, got {v}")
        if f.name == "curvature_measure" and v not in ("mean", "gaussian", "max", "min"):
            raise InputError(f"{where} must be mean, gaussian, max or min, got {v!r}")
        if f.name == "model" and v not in THICKNESS_MODELS:
            raise InputError(f"{where} must be one of {', '.join(THICKNESS_MODELS)}, got {v!r}")
        if f.name == "max_iterations" and v < 1:
            raise InputError(f"{where} must be at least 1, got {v}")
        if f.name == "mode" and v not in BONE_MESH_MODES:
            raise InputError(f"{where} must be {' or '.join(BONE_MESH_MODES)}, got {v!r}")


@dataclass(frozen=True)
class _Section:
    """A parameter section: its values are range-checked when it is made."""

    SECTION: ClassVar[str] = ""

    def __post_init__(self) -> None:
        _check(self)


@dataclass(frozen=True)
class _Layer(_Section):
    """What both hip cartilages take: the attached region and the thickness."""

    delta: float | None = None
    facing_angle: float = 20.0
    trim_width: float = 0.0
    thickness_factor: float = 0.5
    blend_order: int = 2
    rim_thickness: float = 0.1


@dataclass(frozen=True)
class FemoralParams(_Layer):
    """Femoral cartilage (primary bone: femur; secondary: pelvis).

    Attributes
    ----------
    delta : float or None
        Distance filter (mm): femur faces whose barycentre lies within ``delta`` of the pelvis
        (and that face it, see ``facing_angle``) start the region. ``None`` (default): derived
        from the hip, the upper end of its joint space (:attr:`JointSpace.valley`). The
        paper: 4.2.
    facing_angle : float
        Facing test (degrees): a face is kept only when its smoothed normal and the pelvis's
        at the nearest point both lie within this angle of the gap direction, i.e. where the
        bones face each other. 180 switches it off (the paper).
    trim_width : float
        Band removed along the region's rim (mm, along the surface). 0 by default: with the
        derived filter and the facing test there is no band of diverging bones to remove
        (the paper, with its fixed 4.2 mm filter, trims 7 triangle layers: 5 mm here).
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
        Thickness = factor x distance to the pelvis where the bones face each other (0.5:
        each side takes half the gap).
    blend_order : int
        ``thickness.model = "paper"`` only: 1 harmonic, 2 biharmonic blending to the rim.
    rim_thickness : float
        The rim is blunted to this thickness (mm) instead of a knife edge, so that
        volumetric meshes have no slivers there.
    """

    SECTION: ClassVar[str] = "femoral"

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
    delta : float or None
        Distance filter (mm); ``None`` (default): derived from the hip's joint space, as for
        the femur. The paper: 3.
    facing_angle : float
        Facing test (degrees), as for the femur; it ends the region at the acetabular rim,
        where the socket turns away from the head. 180 switches it off (the paper).
    trim_width : float
        Band removed along the rim of the bone-attached region (mm). 0 (the paper's
        two-layer trim combined with its distance filter yields a region as large as the
        untrimmed distance-filtered one here).
    extrusion_trim_width : float
        ``thickness.model = "paper"`` only: a further band removed to get the extruded part
        (mm; research code: 2 more layers). Between it and the rim the thickness is blended
        to zero.
    thickness_factor, blend_order, rim_thickness
        As for :class:`FemoralParams`.
    """

    SECTION: ClassVar[str] = "acetabular"

    extrusion_trim_width: float = 1.5


@dataclass(frozen=True)
class ThicknessParams(_Section):
    """The thickness model (see :mod:`cargen_fe.cartilage.thickness`).

    Attributes
    ----------
    model : {"taper", "paper"}
        ``taper`` (default): half the gap where the bones face each other, a harmonic
        extension that does not decay over the rest of the region, and a smooth taper to
        the rim thickness confined to the rim band. ``paper``: the paper's (bi)harmonic
        blend to zero over the whole region outside the extruded part.
    rim_width : float
        Width of the rim band (mm along the surface) over which the taper model goes from
        ``rim_thickness`` to the full thickness; also the band the thin-area measure leaves
        out. 3 mm: the narrowest band at which the rim wedges are as good as with a wider
        one (scaled Jacobian on the shared hip 0.38 at 2 mm, 0.52 at 3 mm, 0.54 at 4 mm);
        the steepest slope of the taper, 1.5 t / rim_width, is then about 30 degrees for
        the typical 1.2 mm; and it spans a triangle row on a 2.4 mm segmentation.
    """

    SECTION: ClassVar[str] = "thickness"

    model: str = "taper"
    rim_width: float = 3.0


@dataclass(frozen=True)
class JointParams(_Section):
    """The estimate of the hip's joint space, the hips accepted, the rest-position correction.

    Attributes
    ----------
    reach : float
        Femur faces within this distance of the pelvis (mm) are sampled.
    facing_angle : float
        A sampled face counts when both smoothed normals lie within this angle (degrees) of
        the gap direction.
    bandwidth : float
        Kernel width of the gap density (mm).
    valley_fraction : float
        The joint space ends at the first gap above the density's peak where the density
        falls below this fraction of the peak.
    target_gap : float or None
        Rest-position correction (``--joint-space MM``): before the cartilage is built the
        femur is translated along the joint axis until the median joint space is this (mm).
        ``None`` (default): the bones stay as given.
    touch_gap, max_touch_fraction : float
        A hip whose articulating area has more than ``max_touch_fraction`` of it closer than
        ``touch_gap`` mm is refused (bones touching: no joint space to take cartilage from).
    max_gap : float
        A hip whose median joint space exceeds this (mm) is refused: wider than any healthy
        hip (healthy adults: about 1-5 mm between the bones).
    """

    SECTION: ClassVar[str] = "joint"

    reach: float = 15.0
    facing_angle: float = 25.0
    bandwidth: float = 0.15
    valley_fraction: float = 0.05
    target_gap: float | None = None
    touch_gap: float = 0.25
    max_touch_fraction: float = 0.10
    max_gap: float = 6.0


@dataclass(frozen=True)
class RepairParams(_Section):
    """Local repair of the bones under and around the cartilage, before it is built.

    Attributes
    ----------
    enabled : bool
        Repair (default) or build on the bone as it is (the closed surfaces are still
        checked exactly, and a fold copied from the bone is then an error).
    rings : int
        Face rings around the footprint included in the checked zone (the meshing stage
        leaves the footprint and one ring untouched).
    sliver_angle : float
        Triangles of the zone with a smaller angle (degrees) are improved.
    max_move : float
        No bone vertex is moved farther than this (mm); a defect that needs more (a sheet
        through the bone) is refused, naming where.
    """

    SECTION: ClassVar[str] = "repair"

    enabled: bool = True
    rings: int = 2
    sliver_angle: float = 10.0
    max_move: float = 3.0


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


#: Values derived from the hip when not set: key -> what they are derived from.
DERIVED = {
    "femoral.delta": "the upper end of this hip's joint space",
    "acetabular.delta": "the upper end of this hip's joint space",
}


@dataclass(frozen=True)
class BoneMeshParams(_Section):
    """How the bones are meshed: adapted to a size field once, before the cartilage is made
    (:mod:`cargen_fe.meshing.adapt`), or kept at the segmentation's resolution.

    Attributes
    ----------
    mode : {"graded", "full"}
        ``graded`` (default): each cleaned bone is remeshed to ``joint_size`` near the other
        bone, growing to ``far_size`` away from it; the cartilage, its footprint and the
        volumetric mesh are all made on the adapted bone. ``full``: the cleaned bone as
        segmented (every triangle of the segmentation is kept, as before issue 13).
    joint_size : float
        Edge length (mm) in the joint: the bone within ``joint_distance`` of the closest
        approach of the two bones. The cartilage's wedges follow these triangles.
    far_size : float
        Largest edge length (mm), far from the joint. 3 mm: with 6 mm the coarse linear tets
        of the far field (pelvis between the acetabulum and the driven iliac crest) made the
        shared hip's bones too stiff, and its reaction force 8.8 % above the full-resolution
        model's; with 3 mm it is within 3-4 % (docs/bone_meshing.md, convergence study).
    joint_distance : float
        The joint reaches this far (mm) beyond the bones' closest approach: the bone whose
        distance to the other bone is at most (minimum distance + ``joint_distance``).
    growth : float
        Beyond the joint the edge length grows by this many mm per mm of distance to the
        other bone, up to ``far_size``.
    tolerance : float
        Target largest distance (mm) between the adapted and the segmented bone: the size
        is also limited by curvature (chord error ``tolerance / 2``) and by the local wall
        thickness, and refined where the adapted bone strays farther. Sharp creases (a
        distal cut) can stay up to about a millimetre off; the distances are reported.
    """

    SECTION: ClassVar[str] = "bone_mesh"

    mode: str = "graded"
    # the size field (mm)
    joint_size: float = 1.2
    far_size: float = 3.0
    joint_distance: float = 3.5
    growth: float = 0.2
    # faithfulness to the segmented bone (mm)
    tolerance: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.far_size < self.joint_size:
            raise InputError(f"parameter {self.SECTION}.far_size ({self.far_size}) must be at "
                             f"least joint_size ({self.joint_size}); set both (e.g. --set "
                             f"{self.SECTION}.far_size={max(6.0, self.joint_size):g})")


@dataclass(frozen=True)
class HipParams:
    """All parameters of hip cartilage generation (change them with
    :func:`cargen_fe.config.override`, e.g. ``override(HipParams(), {"femoral.delta": 4.5})``)."""

    femoral: FemoralParams = field(default_factory=FemoralParams)
    acetabular: AcetabularParams = field(default_factory=AcetabularParams)
    thickness: ThicknessParams = field(default_factory=ThicknessParams)
    joint: JointParams = field(default_factory=JointParams)
    repair: RepairParams = field(default_factory=RepairParams)
    interface: InterfaceParams = field(default_factory=InterfaceParams)
    bone_mesh: BoneMeshParams = field(default_factory=BoneMeshParams)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {f.name: asdict(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def paper(cls) -> HipParams:
        """The paper's method in mm: fixed filters (4.2 / 3 mm), no facing test, the femoral
        5 mm trim, the paper's thickness blend (compare with the research code)."""
        return cls(femoral=FemoralParams(delta=4.2, facing_angle=180.0, trim_width=5.0),
                   acetabular=AcetabularParams(delta=3.0, facing_angle=180.0),
                   thickness=ThicknessParams(model="paper"))

    def resolve(self, derived: Mapping[str, float]) -> tuple[HipParams, dict[str, str]]:
        """Fill in the values left to the hip; say where every value came from.

        Parameters
        ----------
        derived : mapping
            ``"SECTION.KEY"`` -> the value derived from the hip, used where this tree has
            ``None``.

        Returns
        -------
        params : HipParams
            With the derived values in place.
        origin : dict
            ``"SECTION.KEY"`` -> ``"default"``, ``"derived"`` or ``"user"`` (a value that
            differs from the default) for every parameter.
        """
        default = HipParams()
        origin: dict[str, str] = {}
        changes: dict[str, Any] = {}
        for f in fields(self):
            sec, dsec = getattr(self, f.name), getattr(default, f.name)
            new = {}
            for g in fields(sec):
                key = f"{f.name}.{g.name}"
                v = getattr(sec, g.name)
                if v is None and key in derived:
                    new[g.name] = float(derived[key])
                    origin[key] = "derived"
                elif v != getattr(dsec, g.name):
                    origin[key] = "user"
                else:
                    origin[key] = "default"
            if new:
                changes[f.name] = replace(sec, **new)
        return replace(self, **changes), origin


#: The parameter sections (``--set`` keys starting with one of these are parameters).
SECTIONS = tuple(f.name for f in fields(HipParams))

#: Named parameter sets ``--params NAME`` accepts besides files.
PRESETS = {"paper": HipParams.paper}


def load_params(path: str | os.PathLike[str] | None = None, base: HipParams | None = None
                ) -> HipParams:
    """Read parameters from a TOML file with tables named as :data:`SECTIONS`; missing values
    keep those of ``base`` (default: the defaults). ``path`` may also name a preset
    (:data:`PRESETS`: ``"paper"``) when no such file exists."""
    params = base or HipParams()
    if path is None:
        return params
    name = os.fspath(path)
    if name in PRESETS and not os.path.exists(name):
        return PRESETS[name]()
    values = load_toml_overrides(path)
    try:
        return override(params, values, what="parameter")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def params_to_toml(params: HipParams, notes: Mapping[str, str] | None = None) -> str:
    """The parameters as TOML text (loadable with :func:`load_params`); ``notes`` maps
    ``"SECTION.KEY"`` to a comment put after the value (where it came from)."""
    return to_toml(params, "cargen_fe cartilage parameters (mm, 1/mm, degrees)", notes)
