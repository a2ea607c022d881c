"""The load case of a model: materials, contacts, boundary conditions, solver, output.

A :class:`Scenario` is a frozen tree of small dataclasses whose defaults are the stance of
the paper (Moshfeghifar et al. 2021): bone and cartilage elastic, bone-cartilage tied,
cartilage-cartilage frictionless sliding with augmented Lagrangian, the held bone fixed far
from the joint, the driven bone pushed 1 mm toward it, quasi-static. Each joint starts from
its template
(:func:`scenario_for_joint`; the hip's ``templates/hip_stance.toml`` equals the defaults);
every value can be loaded from a TOML file (:func:`load_scenario`) and the scenario actually
used is written back with :func:`write_scenario` next to the model.

TOML layout (every table and key optional; unknown keys are an error)::

    name = "hip_stance"
    [materials]   model, bones, bone_E, bone_v, cartilage_E, cartilage_v, density
    [tied]        type, laugon, penalty, auto_penalty, tolerance, augment_from,
                  search_tolerance, search_radius, minaug, maxaug
    [sliding]     type, laugon, penalty, auto_penalty, tolerance, augment_from, smooth_aug,
                  gaptol, search_tolerance, search_radius, two_pass, primary, minaug, maxaug
    [load]        control, displacement, force, seat, direction
    [control]     time_steps, dtmin, dtmax, max_retries, opt_iter, aggressiveness, cutback,
                  plot_level
    [solver]      symmetric_stiffness, qn_method, max_ups, max_refs, dtol, etol, rtol, lstol,
                  min_residual, diverge_reform, reform_each_time_step
    [output]      plot_compression
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

from .._atomic import write_text_atomic
from ..config import load_toml_overrides, override, to_toml
from ..errors import InputError, ValidationError
from ..joints import get_joint
from .vocabulary import (
    BONE_MODELS,
    LAUGON,
    LOAD_CONTROLS,
    MATERIAL_MODELS,
    MATRIX_FORMATS,
    PLOT_LEVELS,
    QN_METHODS,
    SLIDING_TYPES,
    TIED_TYPES,
)

__all__ = [
    "Materials",
    "TiedContact",
    "SlidingContact",
    "Load",
    "Control",
    "Solver",
    "Output",
    "Scenario",
    "MATERIAL_MODELS",
    "TIED_TYPES",
    "SLIDING_TYPES",
    "normalize_material_model",
    "load_scenario",
    "scenario_for_joint",
    "scenario_to_toml",
    "write_scenario",
]

def normalize_material_model(name: str) -> str:
    """FEBio's material type name for a user spelling (``neo-hookean`` -> ``neo-Hookean``).

    Raises
    ------
    InputError
        When the name is none of :data:`MATERIAL_MODELS`.
    """
    key = str(name).strip().lower()
    for febio_name, spellings in MATERIAL_MODELS.items():
        if key == febio_name.lower() or key in spellings:
            return febio_name
    raise InputError(f"unknown material model {name!r}: use one of "
                     f"{', '.join(MATERIAL_MODELS)}")


def _check_choice(owner: str, key: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise InputError(f"scenario [{owner}] {key} = {value!r}: must be one of "
                         f"{', '.join(repr(c) for c in choices)}")


def _check_positive(owner: str, key: str, value: float, allow_zero: bool = False) -> None:
    ok = value >= 0 if allow_zero else value > 0
    if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
        rel = ">= 0" if allow_zero else "> 0"
        raise InputError(f"scenario [{owner}] {key} = {value!r}: must be a finite number {rel}")


@dataclass(frozen=True)
class _Contact:
    """What the tied and the sliding contact share (augmented Lagrangian, auto penalty
    scale, search); see :class:`TiedContact` and :class:`SlidingContact`.

    ``augment_from`` (a fraction of the load, 0..1) schedules the augmentations: FEBio's
    guideline for contact ("use the augmented Lagrangian method only in the final time
    step") -- the writer gives ``tolerance`` a load curve that is 0 before that point (FEBio
    then skips the augmentations: a pure penalty contact) and 1 from it on. 1 (default)
    augments only the step that reaches the full load; 0 augments every step. The answer at
    the full load is the augmented one either way: on the phantom the contact force differs
    by 0.7 % and the pressure map not at all, at a third of the solve time (docs:
    explanation/fe-model, "Solver settings").
    """

    OWNER: ClassVar[str] = ""
    TYPES: ClassVar[tuple[str, ...]] = ()

    type: str = ""
    laugon: str = "AUGLAG"
    penalty: float = 5.0
    auto_penalty: bool = True
    tolerance: float = 0.1
    augment_from: float = 1.0
    search_tolerance: float = 0.01
    search_radius: float = 1.0
    minaug: int = 0
    maxaug: int = 10

    def __post_init__(self) -> None:
        owner = self.OWNER
        a = self.augment_from
        if not (isinstance(a, (int, float)) and 0.0 <= a <= 1.0):
            raise InputError(f"scenario [{owner}] augment_from = {a!r}: must be a fraction of "
                             "the load in [0, 1] (0: augment every step, 1: only the last)")
        _check_choice(owner, "type", self.type, self.TYPES)
        _check_choice(owner, "laugon", self.laugon, LAUGON)
        _check_positive(owner, "penalty", self.penalty)
        _check_positive(owner, "tolerance", self.tolerance, allow_zero=True)
        _check_positive(owner, "search_tolerance", self.search_tolerance)
        _check_positive(owner, "search_radius", self.search_radius)
        if not 0 <= self.minaug <= self.maxaug:
            raise InputError(f"scenario [{owner}] minaug = {self.minaug}, maxaug = "
                             f"{self.maxaug}: need 0 <= minaug <= maxaug")


@dataclass(frozen=True)
class Materials:
    """Isotropic materials of bone and cartilage (E in MPa).

    ``model`` is FEBio's material type, ``"neo-Hookean"`` (default) or ``"isotropic elastic"``.
    FEBio's ``isotropic elastic`` is not small-strain linear elasticity but St Venant-Kirchhoff
    (linear stress-strain in Green-Lagrange strain / PK2 stress). Its stress-stretch curve
    softens in compression and reaches a limit point near 42 % uniaxial compression, so under the
    1 mm push on 1.5-3 mm of cartilage the Newton iterations stall (on the test blocks it fails
    near a 0.6 mm push). The compressible ``neo-Hookean`` with the same E and v has the same
    small-strain response (Lamé constants from E, v), stiffens in compression and goes further;
    it is the default. The paper used linear elasticity; both agree at small strain.

    ``bones`` is ``"deformable"`` (default: bone elements of ``model`` with ``bone_E``,
    ``bone_v``, tied to the cartilage bases) or ``"rigid"``: each bone is an FEBio rigid
    body (``rigid body`` material; its elements cost no equations), the cartilage bases
    attached to it as rigid nodes (no tied contact), the held bone's body fixed and the
    driven bone's body driven (``[load]``) with its rotations held. ``bone_E`` and ``bone_v``
    then only feed FEBio's auto penalty, which no contact takes from the bones.
    """

    model: str = "neo-Hookean"
    bones: str = "deformable"
    # isotropic elastic bone and cartilage of Moshfeghifar et al. 2021 (its FE setup):
    bone_E: float = 17000.0  # MPa (17 GPa)
    bone_v: float = 0.3
    cartilage_E: float = 12.0  # MPa
    cartilage_v: float = 0.45
    density: float = 1.0  # unused by a static analysis; FEBio wants a value

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", normalize_material_model(self.model))
        _check_choice("materials", "bones", self.bones, BONE_MODELS)
        for key in ("bone_E", "cartilage_E", "density"):
            _check_positive("materials", key, getattr(self, key))
        for key in ("bone_v", "cartilage_v"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and -1.0 < v < 0.5):
                raise InputError(f"scenario [materials] {key} = {v!r}: Poisson's ratio must lie "
                                 "in (-1, 0.5)")


@dataclass(frozen=True)
class TiedContact(_Contact):
    """Bone-cartilage tie, one per layer (the joint's two cartilages and any gap layer's two
    faces).

    Primary is the cartilage ``base`` and secondary the bone ``footprint``: the cartilage is the
    finer mesh (FEBio enforces the constraint at the primary's integration points, so the finer
    side must be primary or its nodes float between coarse facets), and ``auto_penalty`` then
    scales the penalty with the cartilage modulus (about E/h); taken from the bone side it would
    be 1400 times larger and ruin the conditioning. ``penalty`` is that scale factor: 5 makes
    the tie five times stiffer than the cartilage element under it, so the tie slip is a small
    fraction of the cartilage strain, and ``AUGLAG`` with ``tolerance`` 0.1 (relative change of
    the multiplier norm) removes what is left. ``search_tolerance`` becomes ``search_tol`` for
    ``tied-elastic`` and ``search_tolerance`` for ``tied-facet-on-facet`` (which rejects
    ``search_tol``). ``search_radius`` (mm, tied-elastic only) 1 mm: base and footprint
    coincide, so any projection within 1 mm is found while a point is never tied across the
    joint.

    ``tied-facet-on-facet`` has no ``auto_penalty`` of its own (its ``penalty`` is absolute, in
    N/mm^3): with ``auto_penalty`` true the writer computes FEBio's auto penalty itself (the
    median over the primary facets of M A / V, M the P-wave modulus of the cartilage, A the
    facet area, V the volume of the element under it) and writes ``penalty`` times that.
    """

    OWNER: ClassVar[str] = "tied"
    TYPES: ClassVar[tuple[str, ...]] = TIED_TYPES

    type: str = "tied-elastic"


@dataclass(frozen=True)
class SlidingContact(_Contact):
    """Cartilage-cartilage contact: frictionless, augmented Lagrangian with smoothed multipliers.

    ``penalty`` is the ``auto_penalty`` scale factor. FEBio's auto penalty of a facet is the
    normal stiffness of the element under it, E A / V (the inverse normal compliance, E for
    isotropic cartilage, over the element's height): 12 MPa / 0.33 mm = 36 N/mm^3 for a layer
    of a 1 mm three-layer cartilage, 180 N/mm^3 with the factor 5. As a pure penalty that lets
    a 16 MPa contact penetrate 0.09 mm, which under the 1 mm push costs 40 % of the contact
    force (the stiffening cartilage is steep there), so the penalty only carries the load
    steps and augmentations (``AUGLAG``, ``tolerance`` 0.2 on the relative change of the
    multiplier norm) enforce the contact at the full load (``augment_from``, see
    :class:`_Contact`). ``gaptol`` 0 (off) leaves the convergence test to the multipliers.

    ``smooth_aug`` (default on) sets each augmented multiplier from the traction of the
    cartilage's own stress at the face (FEBio's smoothed augmentation) instead of adding the
    integration point's penalty force to it. Plain augmentation gives every integration point
    its own multiplier; with three points per primary face against about one secondary node
    per two faces the constraints outnumber the degrees of freedom, and the multipliers
    converge to an oscillating field: neighbouring faces alternately high and zero, zero
    faces inside the loaded zone, a peak and a contact area that depend on where the points
    fell (on the phantom a median neighbour jump of 51 % of the mean pressure and a 46 MPa
    peak; smoothed: 10 % and 23 MPa, the contact force 3 % lower, docs: explanation/fe-model).

    ``search_radius`` 1 mm (absolute, mm): larger than the penetration and the approach per
    time step (<= 0.1 mm with the default ``dtmax``), smaller than the cartilage thickness so
    a node never projects onto the far side of the other cartilage.

    ``primary`` is ``"auto"`` (default), ``"head"``, ``"socket"`` or a cartilage part's name
    (``"<bone>_cart"``). Auto takes the articulating surface with the smaller area (the
    socket's in a hip): FEBio enforces contact at the primary's integration points and
    projects them onto the secondary, so the primary should be the surface that lies entirely
    over the other; the larger head surface, much of it out of contact, is the better
    secondary.
    ``two_pass`` (default off) enforces both ways, at twice the constraints: slower, and on
    the phantom a rougher map (median jump 39 % against 34 % single pass, both without
    smoothing); with one pass only the primary carries contact pressure and area.
    """

    OWNER: ClassVar[str] = "sliding"
    TYPES: ClassVar[tuple[str, ...]] = SLIDING_TYPES

    type: str = "sliding-elastic"
    tolerance: float = 0.2
    smooth_aug: bool = True
    gaptol: float = 0.0
    two_pass: bool = False
    primary: str = "auto"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.primary not in ("auto", "head", "socket") and not (
                isinstance(self.primary, str) and self.primary.endswith("_cart")):
            raise InputError(f"scenario [sliding] primary = {self.primary!r}: must be 'auto', "
                             "'head', 'socket' or a cartilage part (<bone>_cart)")
        _check_positive("sliding", "gaptol", self.gaptol, allow_zero=True)


@dataclass(frozen=True)
class Load:
    """How the driven bone is loaded: moved ``displacement`` mm, or pushed with ``force`` N,
    along ``direction`` (made unit).

    ``control = "displacement"`` (default): the paper's pseudo-stance, 1 mm along -z (the
    driven bone pushed down onto the held one). With deformable bones the driven bone's
    ``load`` nodes are moved, all three components prescribed (zero ones too, so it does not
    drift sideways), and the held bone's ``fixed`` nodes get a prescribed displacement of 0
    on x, y and z so that FEBio reports their reaction forces (it leaves ``Rx;Ry;Rz`` at 0 on
    ``zero displacement`` nodes). With rigid bones the driven bone's rigid body is moved
    instead; then the whole displacement goes into the cartilage (the bones of the
    deformable model take part of it), so the same millimetre is a much harder load.

    ``control = "force"``: the driven bone is pushed with ``force`` N along ``direction``,
    free to translate, its rotations held: with rigid bones its rigid body, with deformable
    bones a rigid *grip* (a rigid body of no elements) that its ``load`` nodes are attached
    to. A force cannot act on a body that touches nothing (the stiffness would be singular),
    so the analysis starts with a step of ``seat`` mm of displacement along the first force
    over 0.1 of time (FEBio's way into contact: the initial gap along the load plus a small
    interference, :func:`cargen_fe.loads.seat.seat_distance`), then the force, ramped from
    the reaction at the end of the seat (``rigid_force`` with ``load_type`` TARGET) over the
    time 0.1 to 1.1.

    ``phases`` (force control): the force vectors (N) of several instants, one FEBio step
    each (time 1 per step after the seat; each ramps from the previous instant's force),
    named by ``phase_names``; then ``force`` and ``direction`` are the first phase's.

    ``cases``: published load cases by name (``cargen-fe loads``) that the feb stage
    resolves on the model into ``phases`` (the bones' frames, the subject's body mass) when
    no other load is asked for: the joint's default load (the shoulder's
    ``compression-444``); empty (the hip's) keeps the displacement or force above.
    """

    control: str = "displacement"
    displacement: float = 1.0
    force: float = 0.0
    seat: float = 0.05
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    phases: tuple[tuple[float, float, float], ...] = ()
    phase_names: tuple[str, ...] = ()
    cases: tuple[str, ...] = ()

    #: Model time of the seating step of force control.
    SEAT_TIME: ClassVar[float] = 0.1

    def __post_init__(self) -> None:
        _check_choice("load", "control", self.control, LOAD_CONTROLS)
        cases = (self.cases,) if isinstance(self.cases, str) else self.cases
        if not all(isinstance(c, str) and c for c in cases):
            raise InputError(f"scenario [load] cases = {self.cases!r}: need a list of load "
                             "case names ('cargen-fe loads' lists them)")
        object.__setattr__(self, "cases", tuple(cases))
        if self.phases:
            try:
                ph = tuple(tuple(float(c) for c in f) for f in self.phases)
            except (TypeError, ValueError):
                raise InputError(f"scenario [load] phases = {self.phases!r}: need a list of "
                                 "three-number force vectors (N)") from None
            if any(len(f) != 3 or not all(math.isfinite(c) for c in f) for f in ph):
                raise InputError("scenario [load] phases: every phase needs three finite "
                                 "force components (N)")
            if any(math.hypot(*f) <= 0 for f in ph):
                raise InputError("scenario [load] phases: a phase's force is zero")
            if self.control != "force":
                raise InputError("scenario [load] phases need control = 'force'")
            names = tuple(str(n) for n in self.phase_names) or tuple(
                f"phase{i + 1}" for i in range(len(ph)))
            if len(names) != len(ph):
                raise InputError(f"scenario [load] phase_names has {len(names)} names for "
                                 f"{len(ph)} phases")
            object.__setattr__(self, "phases", ph)
            object.__setattr__(self, "phase_names", names)
            object.__setattr__(self, "force", math.hypot(*ph[0]))
            object.__setattr__(self, "direction", ph[0])
        _check_positive("load", "displacement", self.displacement, allow_zero=True)
        _check_positive("load", "force", self.force, allow_zero=True)
        _check_positive("load", "seat", self.seat)
        if self.control == "force" and self.force <= 0:
            raise InputError("scenario [load] control = 'force' needs force > 0 (N)")
        try:
            d = tuple(float(x) for x in self.direction)
        except (TypeError, ValueError):
            raise InputError(f"scenario [load] direction = {self.direction!r}: need three "
                             "numbers") from None
        if len(d) != 3 or not all(math.isfinite(x) for x in d):
            raise InputError(f"scenario [load] direction = {self.direction!r}: need three "
                             "finite numbers")
        if math.hypot(*d) < 1e-12:
            raise InputError("scenario [load] direction is the zero vector")
        object.__setattr__(self, "direction", d)

    @property
    def unit_direction(self) -> tuple[float, float, float]:
        """The direction scaled to length 1."""
        n = math.hypot(*self.direction)
        return (self.direction[0] / n, self.direction[1] / n, self.direction[2] / n)

    @property
    def vector(self) -> tuple[float, float, float]:
        """The prescribed displacement vector in mm (components rounded to 1e-15 of zero)."""
        return self.along(self.displacement)

    @property
    def force_vector(self) -> tuple[float, float, float]:
        """The force vector in N (force control)."""
        return self.along(self.force)

    def along(self, length: float) -> tuple[float, float, float]:
        """``length`` times the unit direction (components within 1e-15 of zero set to 0)."""
        x, y, z = (0.0 if abs(c) < 1e-15 else c * length for c in self.unit_direction)
        return (x, y, z)

    @property
    def start_time(self) -> float:
        """Model time at which the load step starts (after the seat under force control)."""
        return self.SEAT_TIME if self.control == "force" else 0.0

    @property
    def force_phases(self) -> tuple[tuple[float, float, float], ...]:
        """The force vectors (N) of the load steps (force control): ``phases``, or the one
        ``force`` along ``direction``."""
        return self.phases or (self.force_vector,)

    @property
    def step_names(self) -> tuple[str, ...]:
        """The load steps' names (force control)."""
        return self.phase_names if self.phases else ("load",)

    def phase_end_times(self) -> tuple[float, ...]:
        """The model time at the end of each load step."""
        t0 = self.start_time
        n = len(self.force_phases) if self.control == "force" else 1
        return tuple(round(t0 + k, 9) for k in range(1, n + 1))


@dataclass(frozen=True)
class Control:
    """Static analysis from time 0 to 1 in ``time_steps`` steps with automatic time stepping.

    10 steps (0.1 mm of push per step at 1 mm) with ``dtmax`` equal to the initial step:
    with the quasi-Newton solver and the penalty contact of the load steps, 10 steps gave
    the same answer as 20 (contact force within 0.4 % on the phantom, equal on the shared
    hip) in fewer iterations (shared hip: 94 against 131, 3.6 instead of 8.2 minutes), and
    the shared hip's first step converged without the cutbacks the smaller first step
    needed. ``dtmin`` 1e-4 lets the stepper cut back many times on a hard step,
    ``max_retries`` 10 and ``opt_iter`` 15 (the iteration count the stepper aims at).
    ``aggressiveness`` and ``cutback`` are FEBio's retry rule: 0 shortens a failed step by
    1 / (max_retries + 1) of its first size each retry (0.1, 0.091, 0.082, ...), 1 (default)
    multiplies it by ``cutback`` (0.1, 0.05, 0.025): the shared hip's first step, where the
    cartilages come into contact, converged at 0.025-0.027 after 2 retries instead of 8
    (solve 365 s instead of 686 s at far size 3; answer within 1.4 %).
    """

    time_steps: int = 10
    dtmin: float = 1e-4
    dtmax: float = 0.1
    max_retries: int = 10
    opt_iter: int = 15
    aggressiveness: int = 1
    cutback: float = 0.5
    plot_level: str = "PLOT_MAJOR_ITRS"

    def __post_init__(self) -> None:
        if not (isinstance(self.time_steps, int) and self.time_steps >= 1):
            raise InputError(f"scenario [control] time_steps = {self.time_steps!r}: need an "
                             "integer >= 1")
        _check_positive("control", "dtmin", self.dtmin)
        _check_positive("control", "dtmax", self.dtmax)
        if self.dtmin > self.dtmax:
            raise InputError(f"scenario [control] dtmin = {self.dtmin} > dtmax = {self.dtmax}")
        if self.dtmin > self.step_size:
            raise InputError(f"scenario [control] dtmin = {self.dtmin} exceeds the step size "
                             f"1/time_steps = {self.step_size}")
        for key in ("max_retries", "opt_iter"):
            v = getattr(self, key)
            if not (isinstance(v, int) and v >= 0):
                raise InputError(f"scenario [control] {key} = {v!r}: need an integer >= 0")
        if self.aggressiveness not in (0, 1):
            raise InputError(f"scenario [control] aggressiveness = {self.aggressiveness!r}: "
                             "need 0 (retry with dt - dt0 / (max_retries + 1)) or 1 (dt x "
                             "cutback)")
        if not (isinstance(self.cutback, (int, float)) and 0.0 < self.cutback < 1.0):
            raise InputError(f"scenario [control] cutback = {self.cutback!r}: need a factor "
                             "in (0, 1)")
        _check_choice("control", "plot_level", self.plot_level, PLOT_LEVELS)

    @property
    def step_size(self) -> float:
        """Initial time step: the analysis runs from 0 to 1."""
        return 1.0 / self.time_steps


@dataclass(frozen=True)
class Solver:
    """FEBio ``solid`` solver settings.

    ``symmetric_stiffness`` ``"non-symmetric"`` (default) keeps the full sliding-elastic
    tangent; the contacts' own ``symmetric_stiffness`` flag follows this choice. With
    ``"symmetric"`` the contact tangent is symmetrised and the iterations converge only
    linearly: on the four-block model (3 mm of cartilage, 1 mm push, neo-Hookean, FEBio 4.11
    with Pardiso) the symmetric run stalled at 98 % of the load after 4 minutes of retries,
    the non-symmetric one finished in 20 steps and 2 s; on the rigid phantom it failed to
    converge at 97 % of the load. Non-symmetric needs a linear solver that factors
    non-symmetric matrices: Pardiso, which FEBio's release builds use; a FEBio built without
    MKL only has the skyline solver, which cannot, so set ``"symmetric"`` there.

    ``qn_method`` ``"Broyden"`` with ``max_ups`` 10 (default) is a quasi-Newton method for
    non-symmetric systems: the stiffness is factored once and updated by rank-one
    corrections for up to 10 iterations before it is formed again, so an iteration costs a
    back-substitution instead of a factorisation. On the rigid phantom (15,726 equations) it
    took 235 iterations but 32 reformations against 177 of each for the full Newton method
    (``max_ups`` 0), a quarter of the time with the same answer (contact force within 1.6 %).
    ``"BFGS"`` is the symmetric counterpart (about as fast here), ``"full Newton"`` FEBio's
    own. ``max_refs`` 25 allows that many reformations per step; ``diverge_reform`` and
    ``reform_each_time_step`` on; ``lstol`` 0.9 line search; convergence on displacement
    (``dtol`` 1e-3) and energy (``etol`` 1e-2), residual test off (``rtol`` 0) because the
    contact penalty forces make it noisy.
    """

    symmetric_stiffness: str = "non-symmetric"
    qn_method: str = "Broyden"
    max_ups: int = 10
    max_refs: int = 25
    dtol: float = 0.001
    etol: float = 0.01
    rtol: float = 0.0
    lstol: float = 0.9
    min_residual: float = 1e-20
    diverge_reform: bool = True
    reform_each_time_step: bool = True

    def __post_init__(self) -> None:
        _check_choice("solver", "symmetric_stiffness", self.symmetric_stiffness, MATRIX_FORMATS)
        _check_choice("solver", "qn_method", self.qn_method, QN_METHODS)
        for key in ("max_ups", "max_refs"):
            v = getattr(self, key)
            if not (isinstance(v, int) and v >= 0):
                raise InputError(f"scenario [solver] {key} = {v!r}: need an integer >= 0")
        for key in ("dtol", "etol", "rtol", "lstol", "min_residual"):
            _check_positive("solver", key, getattr(self, key), allow_zero=True)


@dataclass(frozen=True)
class Output:
    """Plot file options (the logfiles are fixed: stress, contact, reaction)."""

    plot_compression: bool = False


_SECTIONS: dict[str, type] = {
    "materials": Materials,
    "tied": TiedContact,
    "sliding": SlidingContact,
    "load": Load,
    "control": Control,
    "solver": Solver,
    "output": Output,
}


@dataclass(frozen=True)
class Scenario:
    """A complete hip load case; the defaults are the paper's stance (see module docstring).

    Examples
    --------
    >>> s = Scenario()
    >>> s.materials.model, s.load.vector
    ('neo-Hookean', (0.0, 0.0, -1.0))
    >>> from cargen_fe.config import override
    >>> s2 = override(s, {"load.displacement": 0.5})
    >>> s2.load.vector
    (0.0, 0.0, -0.5)
    """

    name: str = "hip_stance"
    materials: Materials = field(default_factory=Materials)
    tied: TiedContact = field(default_factory=TiedContact)
    sliding: SlidingContact = field(default_factory=SlidingContact)
    load: Load = field(default_factory=Load)
    control: Control = field(default_factory=Control)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InputError("scenario name must be a non-empty string")
        for key, cls in _SECTIONS.items():
            if not isinstance(getattr(self, key), cls):
                raise InputError(f"scenario {key} must be a {cls.__name__}")


# ---------------------------------------------------------------------------- loading
def _template_values(name: str) -> dict[str, Any]:
    text = resources.files("cargen_fe.templates").joinpath(name).read_text(encoding="utf-8")
    return load_toml_overrides(text=text, where=f"{name} (shipped)")


def scenario_for_joint(joint: str = "hip") -> Scenario:
    """The default scenario of a joint: its template (:attr:`cargen_fe.joints.Joint.scenario`,
    in ``cargen_fe.templates``) over the class defaults.

    Examples
    --------
    >>> scenario_for_joint("hip") == Scenario()
    True
    """
    name = get_joint(joint).scenario
    try:
        return override(Scenario(), _template_values(name), what="scenario")
    except InputError as exc:
        raise InputError(f"{name} (shipped): {exc}") from None


def load_scenario(path: str | os.PathLike[str] | None = None, *,
                  base: Scenario | None = None) -> Scenario:
    """Read a scenario TOML file; values it leaves out are those of ``base`` (default: the
    hip stance, the shipped ``hip_stance.toml``).

    Parameters
    ----------
    path : path or None
        A TOML file; None returns ``base``.
    base : Scenario, optional
        What the file changes (a joint's default: :func:`scenario_for_joint`).

    Examples
    --------
    >>> load_scenario().load.displacement
    1.0
    """
    start = base if base is not None else scenario_for_joint("hip")
    if path is None:
        return start
    try:
        values = load_toml_overrides(path)
    except InputError as exc:
        raise InputError(f"{exc} (the scenario file)") from None
    try:
        return override(start, values, what="scenario")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


# ---------------------------------------------------------------------------- writing
def scenario_to_toml(scenario: Scenario) -> str:
    """The scenario as TOML text that :func:`load_scenario` reads back to an equal scenario."""
    return to_toml(scenario, "cargen-fe scenario (units mm, N, MPa); written by "
                             "cargen_fe.febio.scenario")


def write_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> Path:
    """Write the scenario as TOML (atomically) and return the path.

    The text is read back before it is written: a scenario that would not load back equal
    raises :class:`~cargen_fe.errors.ValidationError` and nothing is written.
    """
    text = scenario_to_toml(scenario)
    back = override(Scenario(), load_toml_overrides(text=text), what="scenario")
    if back != scenario:
        raise ValidationError(f"{path}: the scenario TOML does not read back equal; not written")
    return write_text_atomic(path, text)
