"""Cartilage generation parameters: frozen dataclasses, in mm and degrees.

Every width is in millimetres measured along the bone surface, so it means the same on a
bone meshed at 0.5 mm or 2.4 mm (the paper counts trimming in triangle layers and the
curvature neighbourhood in rings). The distance filters are not fixed numbers: by default
they are derived from each joint's own joint space (:mod:`.joint_space`), so a joint space of
1 mm and one of 4.5 mm both get their whole articulating region; a value the user sets always
wins. :meth:`CartilageParams.resolve` fills in the derived values and says where each value
came from (``default``, ``derived`` from this joint, or ``user``); ``params.toml`` records
both.

The two cartilage sections are the joint's head and socket (:mod:`cargen_fe.joints`). In
files, ``--set`` keys and messages they go by the joint's cartilage names
(:attr:`cargen_fe.joints.Side.cartilage`; ``[humeral]`` and ``[glenoid]`` for the shoulder)
(:attr:`CartilageParams.section_aliases`); ``head`` and ``socket`` are accepted too.

:meth:`CartilageParams.paper` is the method of the paper (and of its research code) in mm:
fixed distance filters without the facing test, the paper's thickness blend; its widths were
calibrated on the shared hip (docs/explanation/validation.md).

The gap layers' parameters (:class:`GapParams`) are a tree of their own with one section per
layer (``[sacroiliac]``, ``[pubic]``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, ClassVar

from ..config import THICKNESS_MODELS, Section, load_toml_overrides, override, to_toml
from ..errors import InputError
from ..joints import GAP_LAYERS, get_gap_layer, get_joint

__all__ = ["HeadParams", "SocketParams", "ThicknessParams", "JointSpaceParams",
           "RepairParams", "RimParams", "InterfaceParams", "CartilageParams",
           "load_params", "params_to_toml", "PRESETS", "THICKNESS_MODELS",
           "DERIVED", "GapLayerParams", "GapParams", "load_gap_params", "gap_params_to_toml",
           "GAP_SECTIONS", "param_sections", "params_file_values", "HEAD_REGIONS",
           "SOCKET_REGIONS", "JOINT_SPACE_SAMPLES", "JOINT_PRESETS", "shoulder_params"]


#: The region rules of the head (:class:`HeadParams` ``region``) and of the socket.
HEAD_REGIONS = ("curvature", "sphere")
SOCKET_REGIONS = ("facing", "face")
#: Where the joint space is sampled (:class:`JointSpaceParams` ``sample``).
JOINT_SPACE_SAMPLES = ("head_facing", "socket_face")


def _check_rule(section: Any, rules: tuple[str, ...], key: str = "region") -> None:
    value = getattr(section, key)
    if value not in rules:
        raise InputError(f"parameter {section.SECTION}.{key} must be one of "
                         f"{', '.join(rules)}, got {value!r}")


@dataclass(frozen=True)
class _Layer(Section):
    """What both cartilages take: the attached region and the thickness."""

    delta: float | None = None
    facing_angle: float = 20.0
    trim_width: float = 0.0
    thickness_factor: float = 0.5
    blend_order: int = 2
    rim_thickness: float = 0.1


@dataclass(frozen=True)
class HeadParams(_Layer):
    """The head's cartilage (primary bone: the head's; secondary: the socket's bone); the
    section named by the head's cartilage (the shoulder's ``[humeral]``).

    Attributes
    ----------
    delta : float or None
        Distance filter (mm): head faces whose barycentre lies within ``delta`` of the
        socket's bone (and that face it, see ``facing_angle``) start the region. ``None``
        (default): derived from the joint, the upper end of its joint space
        (:attr:`~cargen_fe.cartilage.joint_space.JointSpace.valley`). The paper: 4.2.
    facing_angle : float
        Facing test (degrees): a face is kept only when its smoothed normal and the other
        bone's at the nearest point both lie within this angle of the gap direction, i.e.
        where the bones face each other. 180 switches it off (the paper).
    trim_width : float
        Band removed along the region's rim (mm, along the surface). 0 by default: with the
        derived filter and the facing test there is no band of diverging bones to remove
        (the paper, with its fixed filter, trims 7 triangle layers).
    curvature_radius : float
        Neighbourhood of the quadric curvature fit (mm; the paper: 20 rings).
    curvature_measure : str
        ``mean`` (default), ``gaussian``, ``max`` or ``min``.
    kappa_min, kappa_max : float
        Faces whose curvature lies in this range (1/mm) are added by region growing
        (the paper: 0.026 and inf).
    growth_limit : float
        Safeguard: growth never reaches farther than this (mm) from the initial region.
    region : {"curvature", "sphere"}
        The head's region rule: ``curvature`` (the hip) grows the attached region over the
        head while the curvature allows it; ``sphere`` (the shoulder) takes the articular
        surface of a spherical head up to its anatomical neck, wherever the socket faces it
        (:mod:`cargen_fe.cartilage.shoulder`).
    seed_area : float
        ``region = "sphere"`` only: the head's sphere is first fitted to the head's connected
        patch closest to the socket, this many mm^2 (about a 30 degree cap of a 23 mm head:
        wide enough for a first radius, inside any glenoid's face).
    sphere_tolerance : float
        ``region = "sphere"`` only: a face lies on the head's sphere when its radial
        residual is within this fraction of the sphere's radius: the bone of a healthy head
        departs from one sphere toward its margin by up to about 3.5 % of its radius (its
        peripheral radius is 8 % smaller axially than coronally, Iannotti et al., J Bone
        Joint Surg Am 1992), and the segmentation adds its noise (docs/tutorials/shoulder.md).
    sphere_angle : float
        ``region = "sphere"`` only: ... and its smoothed normal within this angle (degrees)
        of the radial direction.
    sectors : int
        ``region = "sphere"`` only: the articular surface is star-shaped about the head's
        axis; along each of this many azimuth sectors it ends where the surface first leaves
        the sphere (so it cannot run on past the neck where a tubercle happens to touch the
        sphere again).
    thickness_factor : float
        Thickness = factor x distance to the other bone where the bones face each other (0.5:
        each side takes half the gap).
    blend_order : int
        ``thickness.model = "paper"`` only: 1 harmonic, 2 biharmonic blending to the rim.
    rim_thickness : float
        The rim is blunted to this thickness (mm) instead of a knife edge, so that
        volumetric meshes have no slivers there.
    """

    SECTION: ClassVar[str] = "head"

    curvature_radius: float = 18.0
    curvature_measure: str = "mean"
    kappa_min: float = 0.026
    kappa_max: float = math.inf
    growth_limit: float = 35.0
    region: str = "curvature"
    seed_area: float = 400.0
    sphere_tolerance: float = 0.055
    sphere_angle: float = 20.0
    sectors: int = 36

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_rule(self, HEAD_REGIONS)


@dataclass(frozen=True)
class SocketParams(_Layer):
    """The socket's cartilage (primary bone: the socket's; secondary: the head's bone); the
    section named by the socket's cartilage (the shoulder's ``[glenoid]``).

    Attributes
    ----------
    delta : float or None
        Distance filter (mm); ``None`` (default): derived from the joint space, as for the
        head. The paper: 3.
    facing_angle : float
        Facing test (degrees), as for the head; it ends the region at the socket's rim,
        where the socket turns away from the head. 180 switches it off (the paper).
    trim_width : float
        Band removed along the rim of the bone-attached region (mm).
    extrusion_trim_width : float
        ``thickness.model = "paper"`` only: a further band removed to get the extruded part
        (mm; research code: 2 more layers). Between it and the rim the thickness is blended
        to zero.
    thickness_factor, blend_order, rim_thickness
        As for :class:`HeadParams`.
    region : {"facing", "face"}
        The socket's region rule: ``facing`` (the hip) keeps the attached region, where the
        bones face each other; ``face`` (the shoulder) takes the socket's whole articular
        face up to its rim, holes filled: the faces whose normal points at the head's centre
        (within ``face_angle``) connected to the closest one
        (:mod:`cargen_fe.cartilage.shoulder`).
    face_angle : float
        ``region = "face"`` only: the rim is where the surface turns farther than this
        (degrees) from the head's centre - halfway between facing it and turning side on
        to it by default.
    """

    SECTION: ClassVar[str] = "socket"

    extrusion_trim_width: float = 1.5
    region: str = "facing"
    face_angle: float = 45.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_rule(self, SOCKET_REGIONS)


@dataclass(frozen=True)
class ThicknessParams(Section):
    """The thickness model (see :mod:`cargen_fe.cartilage.thickness`).

    Attributes
    ----------
    model : {"taper", "paper", "congruent"}
        ``taper`` (default): half the gap where the bones face each other, a harmonic
        extension that does not decay over the rest of the region, and a smooth taper to
        the rim thickness confined to the rim band. ``paper``: the paper's (bi)harmonic
        blend to zero over the whole region outside the extruded part. ``congruent`` (the
        shoulder): the head's cartilage is ``head.thickness_factor`` x the joint space
        everywhere, its articulating surface a sphere about the head's centre, and the
        socket's cartilage fills the space up to that sphere (at least its share of the gap
        where the bones are closer), capped where the joint space ends.
    rim_width : float
        Width of the rim band (mm along the surface) over which the taper model goes from
        ``rim_thickness`` to the full thickness; also the band the thin-area measure leaves
        out. The narrowest band at which the rim wedges are as good as with a wider one
        (study: docs/explanation/thickness.md).
    """

    SECTION: ClassVar[str] = "thickness"

    model: str = "taper"
    rim_width: float = 3.0


@dataclass(frozen=True)
class JointSpaceParams(Section):
    """The estimate of the joint space, the joints accepted, the rest-position correction.

    Attributes
    ----------
    reach : float
        Head faces within this distance of the socket's bone (mm) are sampled.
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
        head's bone is translated along the joint axis until the median joint space is this
        (mm). ``None`` (default): the bones stay as given.
    touch_gap, max_touch_fraction : float
        A joint whose articulating area has more than ``max_touch_fraction`` of it closer
        than ``touch_gap`` mm is refused (bones touching: no joint space to take cartilage
        from).
    max_gap : float
        A joint whose median joint space exceeds this (mm) is refused: wider than any healthy
        joint (healthy adult hips: about 1-5 mm between the bones).
    sample : {"head_facing", "socket_face"}
        Where the joint space is sampled: ``head_facing`` (the hip) the head's faces that
        face the socket's bone within ``reach``; ``socket_face`` (the shoulder) the socket's
        articular face (``socket.region = "face"``), whose every face lies across the joint
        from the head, while a head much larger than its socket also faces the socket's rim
        and the bone beyond it.
    """

    SECTION: ClassVar[str] = "joint_space"

    reach: float = 15.0
    facing_angle: float = 25.0
    bandwidth: float = 0.15
    valley_fraction: float = 0.05
    target_gap: float | None = None
    touch_gap: float = 0.25
    max_touch_fraction: float = 0.10
    max_gap: float = 6.0
    sample: str = "head_facing"

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_rule(self, JOINT_SPACE_SAMPLES, "sample")


@dataclass(frozen=True)
class RepairParams(Section):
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
class RimParams(Section):
    """The cartilage's rim: the staircase of bone triangles, or a smooth curve.

    Attributes
    ----------
    smooth : bool
        Cut the bone's triangles along a smooth curve that follows the footprint's rim
        (default; :func:`~cargen_fe.geometry.rim.smooth_rim_cut`), so the cartilage ends on a
        smooth line instead of the staircase of whole triangles. The cut bone, conforming
        and closed, is then the bone (written out and meshed), and the footprint's area is
        kept. ``false``: the footprint is made of whole bone triangles.
    smoothing : float
        Width (mm along the bone) of the Gaussian that smooths the rim, and never less than
        1.5 local edge lengths. 2 mm removes the staircase on bones meshed at 0.5 to 2.4 mm
        and keeps an anatomical hole of the footprint (the hip's fovea, about 9 mm across).
    snap : float
        A crossing of the smooth rim closer to a bone vertex than this fraction of the edge
        moves the vertex onto the rim instead of cutting a sliver (0.4: every cut triangle's
        smallest angle above about 15 degrees on the real hips).
    """

    SECTION: ClassVar[str] = "rim"

    smooth: bool = True
    smoothing: float = 2.0
    snap: float = 0.4


@dataclass(frozen=True)
class InterfaceParams(Section):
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


#: Values derived from the joint when not set: key -> what they are derived from.
DERIVED = {
    "head.delta": "the upper end of this joint's joint space",
    "socket.delta": "the upper end of this joint's joint space",
}


@dataclass(frozen=True)
class CartilageParams:
    """All parameters of cartilage generation for one joint (change them with
    :func:`cargen_fe.config.override`, e.g. ``override(CartilageParams(), {"head.delta":
    4.5})``; :meth:`for_joint` gives a joint's preset).

    Attributes
    ----------
    joint : str
        The joint preset these parameters are for (:data:`cargen_fe.joints.JOINTS`); it names
        the two cartilage sections (:attr:`section_aliases`).
    head, socket : HeadParams, SocketParams
    thickness, joint_space, repair, interface : sections
    """

    joint: str = "hip"
    head: HeadParams = field(default_factory=HeadParams)
    socket: SocketParams = field(default_factory=SocketParams)
    thickness: ThicknessParams = field(default_factory=ThicknessParams)
    joint_space: JointSpaceParams = field(default_factory=JointSpaceParams)
    repair: RepairParams = field(default_factory=RepairParams)
    rim: RimParams = field(default_factory=RimParams)
    interface: InterfaceParams = field(default_factory=InterfaceParams)

    def __post_init__(self) -> None:
        get_joint(self.joint)

    @property
    def section_aliases(self) -> dict[str, str]:
        """The joint's cartilage names -> the sections they name (``humeral`` -> ``head``)."""
        j = get_joint(self.joint)
        return {j.head.cartilage: "head", j.socket.cartilage: "socket"}

    def section_name(self, section: str) -> str:
        """The name a section goes by in files and messages (``head`` -> ``humeral``)."""
        back = {v: k for k, v in self.section_aliases.items()}
        return back.get(section, section)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a dict in the joint's section names (``humeral``, ...)."""
        out: dict[str, Any] = {"joint": self.joint}
        for f in fields(self):
            if f.name != "joint":
                out[self.section_name(f.name)] = asdict(getattr(self, f.name))
        return out

    @classmethod
    def for_joint(cls, joint: str) -> CartilageParams:
        """The preset of a joint (:data:`JOINT_PRESETS`)."""
        name = get_joint(joint).name
        return JOINT_PRESETS.get(name, lambda: cls(joint=name))()

    @classmethod
    def paper(cls) -> CartilageParams:
        """The paper's hip method in mm: fixed filters (4.2 / 3 mm), no facing test, the
        head's 5 mm trim, the paper's thickness blend, the rim on whole bone triangles
        (compare with the research code)."""
        return cls(head=HeadParams(delta=4.2, facing_angle=180.0, trim_width=5.0),
                   socket=SocketParams(delta=3.0, facing_angle=180.0),
                   thickness=ThicknessParams(model="paper"), rim=RimParams(smooth=False))

    def resolve(self, derived: Mapping[str, float]) -> tuple[CartilageParams, dict[str, str]]:
        """Fill in the values left to the joint; say where every value came from.

        Parameters
        ----------
        derived : mapping
            ``"SECTION.KEY"`` (section field names: ``head.delta``) -> the value derived from
            the joint, used where this tree has ``None``.

        Returns
        -------
        params : CartilageParams
            With the derived values in place.
        origin : dict
            ``"SECTION.KEY"`` in the joint's names (``humeral.delta``) -> ``"default"``,
            ``"derived"`` or ``"user"`` (a value that differs from the joint's preset) for
            every parameter.
        """
        default = CartilageParams.for_joint(self.joint)
        origin: dict[str, str] = {}
        changes: dict[str, Any] = {}
        for f in fields(self):
            if f.name == "joint":
                continue
            sec, dsec = getattr(self, f.name), getattr(default, f.name)
            new = {}
            for g in fields(sec):
                key = f"{f.name}.{g.name}"
                shown = f"{self.section_name(f.name)}.{g.name}"
                v = getattr(sec, g.name)
                if v is None and key in derived:
                    new[g.name] = float(derived[key])
                    origin[shown] = "derived"
                elif v != getattr(dsec, g.name):
                    origin[shown] = "user"
                else:
                    origin[shown] = "default"
            if new:
                changes[f.name] = replace(sec, **new)
        return replace(self, **changes), origin

    def value(self, key: str) -> Any:
        """The value of ``"SECTION.KEY"`` (either name of a cartilage section)."""
        section, name = key.split(".", 1)
        return getattr(getattr(self, self.section_aliases.get(section, section)), name)


def shoulder_params() -> CartilageParams:
    """The shoulder's preset: the humeral head's whole articular surface up to the
    anatomical neck (``humeral.region = "sphere"``), the whole glenoid face
    (``glenoid.region = "face"``), the joint space over the glenoid face, the congruent
    thickness model (see :mod:`cargen_fe.cartilage.shoulder`), and the rim on whole bone
    triangles (``rim.smooth = false``): the glenoid face ends at the bone's own sharp rim,
    which a smoothed level set crosses onto the wall beyond it, and the congruent glenoid
    extruded over those faces crosses itself (the phantom shoulder at a 2.5-3 mm edge)."""
    return CartilageParams(joint="shoulder", head=HeadParams(region="sphere"),
                           socket=SocketParams(region="face"),
                           thickness=ThicknessParams(model="congruent"),
                           joint_space=JointSpaceParams(sample="socket_face"),
                           rim=RimParams(smooth=False))


#: The parameter presets of the joints (the hip's are the class defaults).
JOINT_PRESETS: dict[str, Any] = {"hip": CartilageParams, "shoulder": shoulder_params}


def param_sections(joint: str = "hip") -> tuple[str, ...]:
    """The section names of a joint's parameters (``--set`` keys starting with one of these
    are parameters), in the joint's names."""
    p = CartilageParams(joint=get_joint(joint).name)
    return tuple(p.section_name(f.name) for f in fields(p) if f.name != "joint")


#: Named parameter sets ``--params NAME`` accepts besides files.
PRESETS = {"paper": CartilageParams.paper}


def load_params(path: str | os.PathLike[str] | None = None,
                base: CartilageParams | None = None) -> CartilageParams:
    """Read parameters from a TOML file with tables named as :func:`param_sections`;
    missing values keep those of ``base`` (default: the hip's defaults). ``path`` may also
    name a preset (:data:`PRESETS`: ``"paper"``) when no such file exists. Tables of gap
    layers (``[sacroiliac]``) are left to :func:`load_gap_params`.

    Raises
    ------
    InputError
        The file is unreadable, has unknown keys or values, or is for another joint.
    """
    params = base or CartilageParams()
    if path is None:
        return params
    name = os.fspath(path)
    if name in PRESETS and not os.path.exists(name):
        preset = PRESETS[name]()
        if preset.joint != params.joint:
            raise InputError(f"--params {name}: a {preset.joint} preset; this run is a "
                             f"{params.joint}")
        return preset
    values = {k: v for k, v in params_file_values(path, params.joint).items()
              if k.split(".", 1)[0] not in (*GAP_SECTIONS, "bone_mesh")}
    try:
        return override(params, values, what="parameter")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def params_file_values(path: str | os.PathLike[str], joint: str) -> dict[str, Any]:
    """The ``SECTION.KEY`` values of a parameter TOML for a ``joint`` run.

    Raises
    ------
    InputError
        The file is unreadable, or names another joint (its ``joint`` key).
    """
    values = load_toml_overrides(path)
    named = values.pop("joint", joint)
    if named != joint:
        raise InputError(f"{path}: parameters for the {named}; this run is a {joint} "
                         "(--joint)")
    return values


def params_to_toml(params: CartilageParams, notes: Mapping[str, str] | None = None) -> str:
    """The parameters as TOML text (loadable with :func:`load_params`); ``notes`` maps
    ``"SECTION.KEY"`` to a comment put after the value (where it came from)."""
    return to_toml(params, "cargen_fe cartilage parameters (mm, 1/mm, degrees)", notes)


# ----------------------------------------------------------------------------- gap layers
@dataclass(frozen=True)
class GapLayerParams:
    """One gap layer's parameters (thickness factor 1: the layer fills the gap).

    Attributes
    ----------
    delta : float
        Distance filter (mm): primary faces facing the secondary within ``delta`` of it form
        the layer's footprint. 0 (default): derived from the joint as ``core gap +
        delta_margin`` (the value used is recorded in ``params.toml``); the core gap is the
        distance within which the closest 100 mm^2 of the primary faces facing the secondary
        lie (robust: spikes and osteophytes cover a few mm^2).
    delta_margin : float
        Added to the joint's core gap to derive ``delta``: the paper's sacroiliac delta
        (4.6 mm, supplementary table) minus the core gap of the paper's own subject, the
        shared hip's sacroiliac joint (2.27 mm).
    trim_width : float
        Band removed along the rim of the distance-filtered region (mm along the surface);
        the paper trims no layer (sacroiliac) or one (pubic).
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
    #: the section name (the layer), set by the subclasses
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
class SacroiliacParams(GapLayerParams):
    """Sacroiliac joint (the bones: :data:`cargen_fe.joints.GAP_LAYERS` ``["sacroiliac"]``)."""

    SECTION: ClassVar[str] = "sacroiliac"


@dataclass(frozen=True)
class PubicParams(GapLayerParams):
    """Pubic symphysis (the bones: :data:`cargen_fe.joints.GAP_LAYERS` ``["pubic"]``)."""

    SECTION: ClassVar[str] = "pubic"

    trim_width: float = get_gap_layer("pubic").trim_width


@dataclass(frozen=True)
class GapParams:
    """The parameters of the gap layers (one section per layer)."""

    sacroiliac: SacroiliacParams = field(default_factory=SacroiliacParams)
    pubic: PubicParams = field(default_factory=PubicParams)

    def layer(self, name: str) -> GapLayerParams:
        """The section of the layer ``name`` (``"sacroiliac"`` or ``"pubic"``)."""
        get_gap_layer(name)
        section: GapLayerParams = getattr(self, name)
        return section


#: The gap parameter sections (``--set`` keys starting with one of these).
GAP_SECTIONS = tuple(f.name for f in fields(GapParams))
assert set(GAP_SECTIONS) == set(GAP_LAYERS)


def load_gap_params(path: str | os.PathLike[str] | None = None, base: GapParams | None = None
                    ) -> GapParams:
    """Read gap parameters from a TOML file with ``[sacroiliac]`` and/or ``[pubic]`` tables
    (other tables are ignored, so one file can hold the joint's parameters too)."""
    params = base or GapParams()
    if path is None:
        return params
    values = {k: v for k, v in load_toml_overrides(path).items()
              if k.split(".", 1)[0] in GAP_SECTIONS}
    try:
        return override(params, values, what="parameter")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def gap_params_to_toml(params: GapParams, layer: str | None = None,
                       delta_used: float | None = None, note: str = "") -> str:
    """The gap parameters as TOML (loadable with :func:`load_gap_params`).

    Parameters
    ----------
    params : GapParams
    layer : str, optional
        The layer made; with ``delta_used`` its ``delta`` is written as the value used (a
        derived delta then reads back as that value), ``note`` beside it.
    """
    notes = {}
    if layer is not None and delta_used is not None:
        params = override(params, {f"{layer}.delta": float(delta_used)}, what="parameter")
        if note:
            notes[f"{layer}.delta"] = note
    head = "cargen_fe gap layer parameters (mm, degrees)"
    if layer is not None:
        head += f"; this layer: {layer}"
    return to_toml(params, header=head, notes=notes)
