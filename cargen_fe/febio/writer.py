"""Write a hip model (four Parts + a Scenario) as an FEBio 4.0 ``.feb`` file.

The rule-heavy sections (Control, Material, Contact, Boundary, LoadData, Output) come from the
XML templates shipped in ``cargen_fe.templates`` (the repository's ``templates/``), filled from
the :class:`~cargen_fe.febio.scenario.Scenario`; the big arrays (nodes, elements, surfaces,
node sets) are formatted in bulk from numpy, one ``%``-format call per block, floats as
``%.17g`` so reading the file back gives the input coordinates exactly.

Names in the file: each part is a ``Nodes`` block and an ``Elements`` block (a domain) named
after the part; surfaces are ``<part>_<surface>`` (``femur_cart_top``), node sets
``<part>_<set>`` (``femur_bone_fixed``); materials ``bone`` and ``cartilage`` (the roles);
surface pairs and contacts ``femur_tie``, ``pelvis_tie`` and ``joint``; load controllers
``ramp`` (the load), ``augment`` (the augmentation schedule, when the scenario has one) and
``seat`` (force control).

With ``materials.bones = "rigid"`` each bone is a rigid body whose material is named after
its part (``femur_bone``, ``pelvis_bone``): the cartilage bases are its rigid nodes (``bc``
type ``rigid``, no tied contacts), the ``Rigid`` section fixes the femur's body and drives the
pelvis's (rotations held; ``rigid_displacement`` on a ramp, or under force control a ``Step``
section: the seat by displacement, then ``rigid_force`` TARGET), and a ``rigid_body_data``
logfile records both bodies' reaction forces and positions.

The file is written to a temporary file beside the target, validated (schema + semantic rules,
:func:`cargen_fe.febio.validate.validate_feb`) and only then renamed into place.
"""

from __future__ import annotations

import logging
import os
import re
import string
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np

from .._atomic import atomic_path
from .._version import __version__
from ..errors import InputError, ValidationError
from ..part import (
    FEMUR_BONE,
    FEMUR_CART,
    HIP_PARTS,
    HIP_ROLES,
    PELVIS_BONE,
    PELVIS_CART,
    SACRUM_BONE,
    SI_CART,
    SI_PARTS,
    Part,
)
from ..topology import SUPPORTED_CELL_TYPES
from .scenario import Scenario
from .validate import Problem, errors_of, format_problems, validate_feb

__all__ = ["write_feb", "FebWriteResult", "HIP_PARTS", "REQUIRED_SURFACES",
           "REQUIRED_NODE_SETS", "logfile_names", "sliding_pair", "check_hip_parts",
           "render_template", "blocks_parts", "write_model", "check_parts_have", "tie_contact",
           "SI_SURFACES", "SI_NODE_SETS", "SI_TIES"]

log = logging.getLogger(__name__)

#: Surfaces each hip part must have.
REQUIRED_SURFACES = {FEMUR_BONE: ("footprint",), FEMUR_CART: ("base", "top"),
                     PELVIS_CART: ("base", "top"), PELVIS_BONE: ("footprint",)}
#: Node sets the boundary conditions use.
REQUIRED_NODE_SETS = {FEMUR_BONE: ("fixed",), PELVIS_BONE: ("load",)}
#: With the sacrum (``run --sacrum``): the sacroiliac layer and the sacrum, what they need,
#: and the pelvis's extra surface; the sacrum is driven instead of the pelvis.
SI_SURFACES = {SI_CART: ("bottom", "top"), SACRUM_BONE: ("footprint",),
               PELVIS_BONE: ("si_footprint",)}
SI_NODE_SETS = {SACRUM_BONE: ("load",)}
SI_ROLES = {SI_CART: "cartilage", SACRUM_BONE: "bone"}

#: The sacroiliac layer's ties (surface pair, its surface): bottom to the pelvis, top to the
#: sacrum.
SI_TIES = (("si_pelvis_tie", "bottom"), ("si_sacrum_tie", "top"))

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
_FLOAT = "%.17g"
_ROW_NODE = '\t\t\t<node id="%d">' + ",".join([_FLOAT] * 3) + "</node>\n"


@dataclass(frozen=True)
class FebWriteResult:
    """What :func:`write_feb` wrote.

    Attributes
    ----------
    path : Path
        The ``.feb`` file.
    model : str
        Model name (the file stem); logfile names start with it.
    logfiles : dict of str to str
        What each logfile FEBio will write holds -> file name (relative to the ``.feb``).
    n_nodes, n_elements : int
    sliding_primary, sliding_secondary : str
        The articulating surfaces chosen as primary and secondary of the sliding contact.
    warnings : list of Problem
        Validator warnings on the written file.
    seconds : float
        Time to format, write and validate.
    """

    path: Path
    model: str
    logfiles: dict[str, str]
    n_nodes: int
    n_elements: int
    sliding_primary: str
    sliding_secondary: str
    warnings: list[Problem] = field(default_factory=list)
    seconds: float = 0.0


# ---------------------------------------------------------------------------- templates
@cache
def _template(name: str) -> string.Template:
    text = resources.files("cargen_fe.templates").joinpath(name).read_text(encoding="utf-8")
    return string.Template(text)


def render_template(template: str, /, **values: object) -> str:
    """Fill the template file ``template`` (e.g. ``"control.xml"``) with ``values``.

    Raises
    ------
    KeyError
        When the template uses a placeholder not given (a bug, not a user error).
    """
    return _template(template).substitute({k: _fmt(v) for k, v in values.items()})


def _fmt(v: object) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v) if v != int(v) or abs(v) >= 1e16 else repr(v).removesuffix(".0")
    return str(v)


# ---------------------------------------------------------------------------- checks
def check_hip_parts(parts: Sequence[Part]) -> dict[str, Part]:
    """Check that ``parts`` are the four hip parts (and, with the sacrum, the two of
    :data:`~cargen_fe.part.SI_PARTS`) with their surfaces and node sets.

    Returns
    -------
    dict of str to Part
        By name, in :data:`HIP_PARTS` (+ ``SI_PARTS``) order.

    Raises
    ------
    InputError
        Naming the missing or wrong part, surface or node set.
    """
    by_name: dict[str, Part] = {}
    for p in parts:
        if not isinstance(p, Part):
            raise InputError(f"write_feb: expected Part objects, got {type(p).__name__}")
        if p.name in by_name:
            raise InputError(f"write_feb: two parts are named {p.name!r}")
        by_name[p.name] = p
    names = HIP_PARTS + SI_PARTS if any(n in by_name for n in SI_PARTS) else HIP_PARTS
    missing = [n for n in names if n not in by_name]
    extra = [n for n in by_name if n not in names]
    if missing or extra:
        raise InputError(f"write_feb: need the parts {', '.join(names)}; "
                         + (f"missing {', '.join(missing)}" if missing else "")
                         + ("; " if missing and extra else "")
                         + (f"unexpected {', '.join(extra)}" if extra else ""))
    with_si = names != HIP_PARTS
    need = {n: ((*REQUIRED_SURFACES.get(n, ()), *(SI_SURFACES.get(n, ()) if with_si else ())),
                (*REQUIRED_NODE_SETS.get(n, ()), *(SI_NODE_SETS.get(n, ()) if with_si else ())))
            for n in names}
    return check_parts_have(by_name, need, {**HIP_ROLES, **SI_ROLES})


def check_parts_have(by_name: dict[str, Part],
                     need: dict[str, tuple[tuple[str, ...], tuple[str, ...]]],
                     roles: dict[str, str]) -> dict[str, Part]:
    """Check each named part: its role, cells, finite points, the surfaces and node sets it
    needs (``need[name] = (surfaces, node_sets)``) and names usable in the .feb.

    Returns
    -------
    dict of str to Part
        The parts of ``need``, in its order.
    """
    for name, (surfaces, node_sets) in need.items():
        p = by_name[name]
        if p.role != roles[name]:
            raise InputError(f"part {name}: role is {p.role!r}, expected {roles[name]!r}")
        if p.cell_type not in SUPPORTED_CELL_TYPES:
            raise InputError(f"part {name}: cell type {p.cell_type!r} not supported")
        if p.n_points == 0 or p.n_cells == 0:
            raise InputError(f"part {name}: has {p.n_points} points and {p.n_cells} cells; "
                             "need at least one of each")
        if not np.isfinite(p.points).all():
            bad = int(np.flatnonzero(~np.isfinite(p.points).all(axis=1))[0])
            raise InputError(f"part {name}: point {bad} has a non-finite coordinate")
        for what, wanted, have in (("surface", surfaces, p.surfaces),
                                   ("node set", node_sets, p.node_sets)):
            for s in wanted:
                if s not in have:
                    raise InputError(f"part {name}: no {what} {s!r} (has "
                                     f"{', '.join(have) or 'none'})")
                if not len(have[s]):
                    raise InputError(f"part {name}: {what} {s!r} is empty")
        for key in (*p.surfaces, *p.node_sets):
            if not _NAME.match(f"{name}_{key}"):
                raise InputError(f"part {name}: name {key!r} cannot be used in the .feb (use "
                                 "letters, digits, _ . -)")
    return {n: by_name[n] for n in need}


def _area(part: Part, surface: str) -> float:
    p, f = part.points, part.surfaces[surface]
    return float(0.5 * np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]],
                                               p[f[:, 2]] - p[f[:, 0]]), axis=1).sum())


def sliding_pair(parts: dict[str, Part], scenario: Scenario) -> tuple[str, str]:
    """The (primary, secondary) cartilage parts of the sliding contact.

    ``scenario.sliding.primary == "auto"`` takes the articulating (``top``) surface of smaller
    area as primary (ties go to the pelvic cartilage); see
    :class:`~cargen_fe.febio.scenario.SlidingContact`.
    """
    choice = scenario.sliding.primary
    if choice == "auto":
        af = _area(parts[FEMUR_CART], "top")
        ap = _area(parts[PELVIS_CART], "top")
        choice = FEMUR_CART if af < ap else PELVIS_CART
    other = PELVIS_CART if choice == FEMUR_CART else FEMUR_CART
    return choice, other


def logfile_names(model: str, rigid: bool = False) -> dict[str, str]:
    """Logfile names FEBio writes for a model named ``model`` (keys describe the content);
    ``rigid``: the model with rigid bones (``rigid bodies`` instead of the node reaction)."""
    out = {}
    for dom in (FEMUR_CART, PELVIS_CART):
        out[f"stress {dom}"] = f"{model}_stress_{dom}.txt"
    for dom in (FEMUR_CART, PELVIS_CART):
        out[f"contact pressure {dom}_top"] = f"{model}_cpress_{dom}_top.txt"
        out[f"contact area {dom}_top"] = f"{model}_carea_{dom}_top.txt"
    if rigid:
        out["rigid bodies"] = f"{model}_rigid_bodies.txt"
    else:
        out[f"reaction {FEMUR_BONE}_fixed"] = f"{model}_reaction.txt"
    return out


# ---------------------------------------------------------------------------- bulk blocks
def _nodes_block(name: str, first_id: int, points: np.ndarray) -> str:
    n = len(points)
    arr = np.empty((n, 4), dtype=np.float64)
    arr[:, 0] = np.arange(first_id, first_id + n)
    arr[:, 1:] = points
    body = (_ROW_NODE * n) % tuple(arr.ravel().tolist())
    return f'\t\t<Nodes name="{name}">\n{body}\t\t</Nodes>\n'


def _elements_block(name: str, cell_type: str, first_id: int, cells_global: np.ndarray) -> str:
    k, c = cells_global.shape
    arr = np.empty((k, c + 1), dtype=np.int64)
    arr[:, 0] = np.arange(first_id, first_id + k)
    arr[:, 1:] = cells_global
    row = '\t\t\t<elem id="%d">' + ",".join(["%d"] * c) + "</elem>\n"
    body = (row * k) % tuple(arr.ravel().tolist())
    return f'\t\t<Elements type="{cell_type}" name="{name}">\n{body}\t\t</Elements>\n'


def _surface_block(name: str, tris_global: np.ndarray) -> str:
    m = len(tris_global)
    arr = np.empty((m, 4), dtype=np.int64)
    arr[:, 0] = np.arange(1, m + 1)
    arr[:, 1:] = tris_global
    body = ('\t\t\t<tri3 id="%d">%d,%d,%d</tri3>\n' * m) % tuple(arr.ravel().tolist())
    return f'\t\t<Surface name="{name}">\n{body}\t\t</Surface>\n'


def _node_set_block(name: str, ids_global: np.ndarray) -> str:
    q = len(ids_global)
    text = ("%d," * q)[:-1] % tuple(ids_global.tolist()) if q else ""
    return f'\t\t<NodeSet name="{name}">{text}</NodeSet>\n'


def _mesh_chunks(parts: dict[str, Part], pairs: list[tuple[str, str, str]]):
    """Yield the Mesh section in pieces (nodes, elements, sets, surfaces, surface pairs)."""
    yield "\t<Mesh>\n"
    offsets: dict[str, int] = {}
    off = 0
    for name, p in parts.items():
        offsets[name] = off
        yield _nodes_block(name, off + 1, p.points)
        off += p.n_points
    eid = 1
    for name, p in parts.items():
        yield _elements_block(name, p.cell_type, eid, p.cells + (offsets[name] + 1))
        eid += p.n_cells
    for name, p in parts.items():
        for s, ids in p.node_sets.items():
            yield _node_set_block(f"{name}_{s}", ids + (offsets[name] + 1))
    for name, p in parts.items():
        for s, tris in p.surfaces.items():
            yield _surface_block(f"{name}_{s}", tris + (offsets[name] + 1))
    for pair, primary, secondary in pairs:
        yield (f'\t\t<SurfacePair name="{pair}">\n\t\t\t<primary>{primary}</primary>\n'
               f'\t\t\t<secondary>{secondary}</secondary>\n\t\t</SurfacePair>\n')
    yield "\t</Mesh>\n"


# ---------------------------------------------------------------------------- sections
def _control(s: Scenario, *, time_steps: int | None = None, step_size: float | None = None,
             dtmax: float | None = None) -> str:
    """The ``Control`` section (or a step's: other ``time_steps``, ``step_size``, ``dtmax``)."""
    sv = s.solver
    if sv.qn_method == "full Newton":
        qn = '\t\t\t<qn_method type="full Newton"/>'
    else:
        qn = render_template("qn_method.xml", qn_method=sv.qn_method,
                             max_ups=sv.max_ups).rstrip("\n")
    dtmax = s.control.dtmax if dtmax is None else dtmax
    return render_template(
        "control.xml", time_steps=s.control.time_steps if time_steps is None else time_steps,
        step_size=s.control.step_size if step_size is None else step_size,
        plot_level=s.control.plot_level, max_retries=s.control.max_retries,
        opt_iter=s.control.opt_iter, dtmin=min(s.control.dtmin, dtmax), dtmax=dtmax,
        aggressiveness=s.control.aggressiveness, cutback=s.control.cutback,
        symmetric_stiffness=sv.symmetric_stiffness, max_refs=sv.max_refs,
        diverge_reform=sv.diverge_reform, reform_each_time_step=sv.reform_each_time_step,
        dtol=sv.dtol, etol=sv.etol, rtol=sv.rtol, lstol=sv.lstol, min_residual=sv.min_residual,
        qn_method=qn).rstrip("\n")


def _materials(s: Scenario, parts: dict[str, Part] | None = None) -> tuple[str, dict[str, str]]:
    """The ``Material`` section and the material of each part.

    Deformable bones: materials ``bone`` and ``cartilage`` (the roles). Rigid bones
    (``materials.bones = "rigid"``): a ``rigid body`` material per bone part, named after it,
    in part order, with ``cartilage`` where the first cartilage comes.
    """
    m = s.materials
    parts = parts or {}
    if m.bones != "rigid" or not parts:
        out = [render_template("material.xml", id=i, name=role, type=m.model,
                               density=m.density, E=float(E), v=float(v))
               for i, (role, E, v) in enumerate((("bone", m.bone_E, m.bone_v),
                                                 ("cartilage", m.cartilage_E, m.cartilage_v)),
                                                start=1)]
        return "".join(out).rstrip("\n"), {n: p.role for n, p in parts.items()}
    out, of = [], {}
    for name, p in parts.items():
        if p.role == "bone":
            of[name] = name
            out.append(render_template("material_rigid.xml", id=len(out) + 1, name=name,
                                       density=m.density, E=float(m.bone_E),
                                       v=float(m.bone_v)))
        else:
            if "cartilage" not in of.values():
                out.append(render_template("material.xml", id=len(out) + 1, name="cartilage",
                                           type=m.model, density=m.density,
                                           E=float(m.cartilage_E), v=float(m.cartilage_v)))
            of[name] = "cartilage"
    return "".join(out).rstrip("\n"), of


def _curves(s: Scenario, rigid: bool) -> dict[str, list[tuple[float, float]]]:
    """The load curves the model uses, ``{name: points}`` in id order: ``ramp`` (the
    displacement), the augmentation schedules (``augment``: from the full load on), ``seat``
    (force control)."""
    t0 = s.load.start_time
    out: dict[str, list[tuple[float, float]]] = {}
    if s.load.control == "displacement":
        out["ramp"] = [(0.0, 0.0), (1.0, 1.0)]
    contacts = [s.sliding] if rigid else [s.sliding, s.tied]
    for c in contacts:
        name = _augment_curve(c)
        if name and name not in out:
            ta = t0 + c.augment_from
            out[name] = [(0.0, 0.0), (round(max(ta - 1e-6, 0.0), 9), 0.0), (ta, 1.0)]
    if s.load.control == "force":
        out["seat"] = [(0.0, 0.0), (s.load.SEAT_TIME, 1.0)]
    return out


def _load_data(curves: dict[str, list[tuple[float, float]]]) -> str:
    return "".join(
        render_template("load_data.xml", id=i, name=name,
                        points="\n".join(f"\t\t\t\t<pt>{_fmt(float(t))},{_fmt(float(v))}</pt>"
                                         for t, v in pts))
        for i, (name, pts) in enumerate(curves.items(), start=1)).rstrip("\n")


def _lc(curves: dict[str, list[tuple[float, float]]], name: str) -> int:
    return list(curves).index(name) + 1


def _augment_curve(c) -> str | None:
    """The name of the load curve of a contact's augmentation schedule (None: every step)."""
    if c.laugon != "AUGLAG" or c.augment_from <= 0:
        return None
    return "augment" if c.augment_from == 1.0 else f"augment_from_{c.augment_from:g}"


def _tolerance_lc(c, curves: dict[str, list[tuple[float, float]]]) -> str:
    """`` lc="k"`` on a contact's tolerance when it follows an augmentation schedule."""
    name = _augment_curve(c)
    return f' lc="{_lc(curves, name)}"' if name and name in curves else ""


def _tied_penalty(part: Part, scenario: Scenario, surface: str = "base") -> float:
    """Absolute penalty for tied-facet-on-facet: factor x median FEBio auto penalty."""
    from .presolve import facet_auto_penalty

    m = scenario.materials
    eps = facet_auto_penalty(part, part.surfaces[surface], m.cartilage_E, m.cartilage_v)
    eps = eps[np.isfinite(eps)]
    if not len(eps):
        raise InputError(f"part {part.name}: no {surface} facet is a face of its cells; cannot "
                         "compute the tied-facet-on-facet penalty")
    return float(scenario.tied.penalty * np.median(eps))


def tie_contact(pair: str, cart: Part, surface: str, s: Scenario,
                tolerance_lc: str = "") -> str:
    """One tied contact ``pair`` (its surface pair has the same name) of the scenario's tied
    type; ``cart``'s ``surface`` gives the facet-on-facet penalty; ``tolerance_lc`` is the
    load-controller attribute of its ``tolerance`` (the augmentation schedule), if any."""
    t = s.tied
    if t.type == "tied-elastic":
        return render_template(
            "contact_tied_elastic.xml", name=pair, surface_pair=pair, laugon=t.laugon,
            tolerance=t.tolerance, tolerance_lc=tolerance_lc, penalty=t.penalty,
            auto_penalty=t.auto_penalty,
            search_tolerance=t.search_tolerance,
            contact_symmetric=s.solver.symmetric_stiffness == "symmetric",
            search_radius=t.search_radius, minaug=t.minaug, maxaug=t.maxaug)
    pen = _tied_penalty(cart, s, surface) if t.auto_penalty else float(t.penalty)
    return render_template(
        "contact_tied_facet_on_facet.xml", name=pair, surface_pair=pair, laugon=t.laugon,
        tolerance=t.tolerance, tolerance_lc=tolerance_lc, penalty=float(f"{pen:.6g}"),
        minaug=t.minaug, maxaug=t.maxaug, search_tolerance=t.search_tolerance)


def _contacts(parts: dict[str, Part], s: Scenario,
              curves: dict[str, list[tuple[float, float]]], rigid: bool = False) -> str:
    """The ties (none with rigid bones: the bases are rigid nodes) and the joint."""
    sl = s.sliding
    contact_symmetric = s.solver.symmetric_stiffness == "symmetric"
    out: list[str] = []
    if not rigid:
        ties = [("femur_tie", parts[FEMUR_CART], "base"),
                ("pelvis_tie", parts[PELVIS_CART], "base")]
        if SI_CART in parts:
            ties += [(pair, parts[SI_CART], surf) for pair, surf in SI_TIES]
        lc = _tolerance_lc(s.tied, curves)
        out += [tie_contact(pair, cart, base, s, lc) for pair, cart, base in ties]
    tmpl = ("contact_sliding_elastic.xml" if sl.type == "sliding-elastic"
            else "contact_sliding_facet_on_facet.xml")
    out.append(render_template(
        tmpl, name="joint", surface_pair="joint", laugon=sl.laugon, tolerance=sl.tolerance,
        tolerance_lc=_tolerance_lc(sl, curves), smooth_aug=sl.smooth_aug,
        gaptol=sl.gaptol, penalty=sl.penalty, auto_penalty=sl.auto_penalty,
        two_pass=sl.two_pass, search_tolerance=sl.search_tolerance,
        contact_symmetric=contact_symmetric, search_radius=sl.search_radius,
        minaug=sl.minaug, maxaug=sl.maxaug))
    return "".join(out).rstrip("\n")


def _rigid_bases() -> str:
    """Each cartilage base made rigid nodes of its bone's rigid body."""
    return "".join(render_template("bc_rigid.xml", name=f"{cart}_on_{bone}",
                                   node_set=f"@surface:{cart}_base", rb=bone)
                   for cart, bone in ((FEMUR_CART, FEMUR_BONE), (PELVIS_CART, PELVIS_BONE))
                   ).rstrip("\n")


def _indent(text: str, tabs: int) -> str:
    return "\n".join("\t" * tabs + ln if ln else ln for ln in text.split("\n"))


def _rigid(s: Scenario, curves: dict[str, list[tuple[float, float]]]) -> tuple[str, str]:
    """The ``Rigid`` section and (force control) the ``Step`` section of rigid bones."""
    fixed = render_template("rigid_fixed.xml", name="femur_fixed", rb=FEMUR_BONE, Rx=1, Ry=1,
                            Rz=1, Ru=1, Rv=1, Rw=1)
    turn = render_template("rigid_fixed.xml", name="pelvis_no_rotation", rb=PELVIS_BONE, Rx=0,
                           Ry=0, Rz=0, Ru=1, Rv=1, Rw=1)
    ld = s.load

    def moves(vector, lc: int, prefix: str) -> str:
        return "".join(render_template("rigid_displacement.xml", name=f"{prefix}_{d}",
                                       rb=PELVIS_BONE, dof=d, lc=lc, value=float(u))
                       for d, u in zip("xyz", vector, strict=True))

    if ld.control == "displacement":
        body = fixed + turn + moves(ld.vector, _lc(curves, "ramp"), "pelvis_load")
        return f"\t<Rigid>\n{body}\t</Rigid>\n", ""
    seat_steps = 2
    seat = _indent(_control(s, time_steps=seat_steps, step_size=ld.SEAT_TIME / seat_steps,
                            dtmax=ld.SEAT_TIME / seat_steps), 2)
    load = _indent(_control(s), 2)
    seat_rigid = "\t<Rigid>\n" + moves(ld.along(ld.seat), _lc(curves, "seat"),
                                        "pelvis_seat") + "\t</Rigid>"
    push = "".join(render_template("rigid_force.xml", name=f"pelvis_force_{d}", rb=PELVIS_BONE,
                                   dof=f"R{d}", value=float(f))
                   for d, f in zip("xyz", ld.force_vector, strict=True))
    load_rigid = "\t<Rigid>\n" + push + "\t</Rigid>"
    steps = (render_template("step.xml", id=1, name="seat", control=seat,
                             sections=_indent(seat_rigid, 2))
             + render_template("step.xml", id=2, name="load", control=load,
                               sections=_indent(load_rigid, 2)))
    return f"\t<Rigid>\n{fixed}{turn}\t</Rigid>\n", f"\t<Step>\n{steps}\t</Step>\n"


def _boundary(s: Scenario, driven: str = PELVIS_BONE) -> str:
    """Femur fixed; the ``driven`` bone's load nodes moved (the pelvis, or the sacrum)."""
    out = []
    for dof in "xyz":
        out.append(render_template("bc_prescribed.xml", name=f"femur_fixed_{dof}",
                                   node_set=f"{FEMUR_BONE}_fixed", dof=dof, lc=1, value=0))
    label = driven.removesuffix("_bone")
    for dof, u in zip("xyz", s.load.vector, strict=True):
        out.append(render_template("bc_prescribed.xml", name=f"{label}_load_{dof}",
                                   node_set=f"{driven}_load", dof=dof, lc=1,
                                   value=float(u)))
    return "".join(out).rstrip("\n")


def _output(model: str, s: Scenario, rigid_ids: Sequence[int] = ()) -> str:
    """Plot file and logfiles; ``rigid_ids``: the material ids of rigid bodies (their
    reactions replace the femur's node reactions)."""
    logs = []
    names = logfile_names(model, rigid=bool(rigid_ids))
    for dom in (FEMUR_CART, PELVIS_CART):
        logs.append(render_template("log_element.xml", file=names[f"stress {dom}"],
                                    elem_set=dom))
    for dom in (FEMUR_CART, PELVIS_CART):
        surf = f"{dom}_top"
        logs.append(render_template("log_face.xml", file=names[f"contact pressure {surf}"],
                                    surface=surf))
        logs.append(render_template("log_surface.xml", file=names[f"contact area {surf}"],
                                    surface=surf))
    if rigid_ids:
        logs.append(render_template("log_rigid.xml", file=names["rigid bodies"],
                                    ids=",".join(str(i) for i in rigid_ids)))
    else:
        logs.append(render_template("log_node.xml",
                                    file=names[f"reaction {FEMUR_BONE}_fixed"],
                                    node_set=f"{FEMUR_BONE}_fixed"))
    return render_template("output.xml", compression=s.output.plot_compression,
                           logfiles="".join(logs).rstrip("\n")).rstrip("\n")


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _model_name(path: Path) -> str:
    name = path.stem
    if not _NAME.match(name):
        raise InputError(f"{path}: the model name {name!r} (the file stem) is used in logfile "
                         "names; use letters, digits, _ . -")
    return name


# ---------------------------------------------------------------------------- entry point
def write_feb(parts: Sequence[Part], scenario: Scenario | None,
              path: str | os.PathLike[str], *, validate: bool = True) -> FebWriteResult:
    """Write the hip model as an FEBio 4.0 file, validated, atomically.

    Parameters
    ----------
    parts : sequence of Part
        ``femur_bone``, ``femur_cart``, ``pelvis_cart``, ``pelvis_bone`` with the surfaces
        ``footprint`` (bones), ``base`` and ``top`` (cartilages) and the node sets ``fixed``
        (femur bone) and ``load`` (pelvis bone).
    scenario : Scenario or None
        The load case; None is the hip-stance default.
    path : path
        Target ``.feb``; its stem names the model and the logfiles.
    validate : bool
        Validate the written file before renaming it into place (default True; the
        benchmark switches it off to time the writing alone).

    Returns
    -------
    FebWriteResult

    Raises
    ------
    InputError
        Parts missing or malformed.
    ValidationError
        The written file breaks a schema or semantic rule (then no file is left at ``path``).

    Examples
    --------
    >>> from cargen_fe.febio.writer import write_feb          # doctest: +SKIP
    >>> res = write_feb(parts, None, "out/model.feb")         # doctest: +SKIP
    >>> res.logfiles["reaction femur_bone_fixed"]             # doctest: +SKIP
    'model_reaction.txt'
    """
    t0 = time.perf_counter()
    scenario = scenario or Scenario()
    path = Path(path)
    model = _model_name(path)
    hip = check_hip_parts(parts)
    rigid = scenario.materials.bones == "rigid"
    if rigid and SI_CART in hip:
        raise InputError("rigid bones (materials.bones = 'rigid') are written for the "
                         "four-part hip only, not with the sacrum; use deformable bones there")
    primary, secondary = sliding_pair(hip, scenario)
    pairs = [] if rigid else [("femur_tie", f"{FEMUR_CART}_base", f"{FEMUR_BONE}_footprint"),
                              ("pelvis_tie", f"{PELVIS_CART}_base", f"{PELVIS_BONE}_footprint")]
    pairs.append(("joint", f"{primary}_top", f"{secondary}_top"))
    driven = PELVIS_BONE
    if SI_CART in hip:
        pairs += [("si_pelvis_tie", f"{SI_CART}_bottom", f"{PELVIS_BONE}_si_footprint"),
                  ("si_sacrum_tie", f"{SI_CART}_top", f"{SACRUM_BONE}_footprint")]
        driven = SACRUM_BONE
    comment = (f"written by cargen-fe {__version__}; scenario {scenario.name}; units mm, N, "
               f"MPa; sliding primary {primary}_top"
               + ("; rigid bones" if rigid else ""))
    curves = _curves(scenario, rigid)
    materials = _materials(scenario, hip)
    if rigid:
        order = list(dict.fromkeys(materials[1].values()))  # material names in id order
        ids = [order.index(n) + 1 for n, p in hip.items() if p.role == "bone"]
        rigid_sec, steps = _rigid(scenario, curves)
        extra = {"boundary": _rigid_bases(), "rigid": rigid_sec, "steps": steps,
                 "output": _output(model, scenario, ids)}
    else:
        extra = {"boundary": _boundary(scenario, driven), "output": _output(model, scenario)}
    warnings = write_model(path, hip, pairs, scenario, comment=comment,
                           contacts=_contacts(hip, scenario, curves, rigid),
                           validate=validate, curves=curves, materials=materials, **extra)
    n_nodes = sum(p.n_points for p in hip.values())
    n_elem = sum(p.n_cells for p in hip.values())
    dt = time.perf_counter() - t0
    log.debug("wrote %s: %d nodes, %d elements in %.2f s", path, n_nodes, n_elem, dt)
    return FebWriteResult(path=path, model=model, logfiles=logfile_names(model, rigid),
                          n_nodes=n_nodes, n_elements=n_elem, sliding_primary=f"{primary}_top",
                          sliding_secondary=f"{secondary}_top", warnings=warnings, seconds=dt)


def write_model(path: Path, parts: dict[str, Part], pairs: list[tuple[str, str, str]],
                scenario: Scenario, *, comment: str, boundary: str, contacts: str, output: str,
                validate: bool = True, rigid: str = "", steps: str = "",
                curves: dict[str, list[tuple[float, float]]] | None = None,
                materials: tuple[str, dict[str, str]] | None = None) -> list[Problem]:
    """Write and validate a model from its parts and rendered sections, atomically.

    The Control, Material, MeshDomains and LoadData sections come from ``scenario``; the
    Mesh section is written in bulk from ``parts`` (in their order) with the surface
    ``pairs`` (name, primary, secondary); ``boundary``, ``contacts`` and ``output`` are the
    rendered sections, ``rigid`` and ``steps`` the ``Rigid`` and ``Step`` sections when
    there are any (with steps, each step has its own ``Control``). ``curves`` are the load
    controllers (default: the ``ramp`` alone), ``materials`` the Material section and each
    part's material (default: by role). Returns the validator's warnings.

    Raises
    ------
    ValidationError
        The written file breaks a schema or semantic rule (then no file is left at ``path``).
    """
    mats, material_of = materials or _materials(scenario, parts)
    domains = "".join(render_template("domain.xml", domain=n, material=material_of[n])
                      for n in parts).rstrip("\n")
    mark = "\x00MESH\x00"
    skeleton = render_template(
        "model.xml", comment=comment.replace("--", "- -"),
        control="" if steps else _control(scenario) + "\n", materials=mats, mesh=mark,
        domains=domains, boundary=boundary, rigid=rigid, contacts=contacts, steps=steps,
        load_data=_load_data(curves or {"ramp": [(0.0, 0.0), (1.0, 1.0)]}), output=output)
    head, tail = skeleton.split(mark + "\n")
    warnings: list[Problem] = []
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="latin-1", newline="\n") as fh:
            fh.write(head)
            for chunk in _mesh_chunks(parts, pairs):
                fh.write(chunk)
            fh.write(tail)
        if validate:
            problems = validate_feb(tmp)
            errors = errors_of(problems)
            if errors:
                raise ValidationError(
                    f"{path}: the written model breaks {len(errors)} rule(s); not written:\n"
                    + format_problems(errors))
            warnings = [p for p in problems if p.severity != "error"]
            for w in warnings:
                log.warning("%s: %s", path.name, w)
        os.chmod(tmp, _default_mode())  # mkstemp makes 0600; a model is an ordinary file
    return warnings


# ---------------------------------------------------------------------------- synthetic model
_KUHN = np.array([[0, 3, 1, 7], [0, 2, 3, 7], [0, 6, 2, 7], [0, 4, 6, 7], [0, 5, 4, 7],
                  [0, 1, 5, 7]])  # corners by bits (x=4, y=2, z=1): six positive tets
_WEDGES = np.array([[0, 4, 6, 1, 5, 7], [0, 6, 2, 1, 7, 3]])  # bottom z=0, top z=1


def _block(name: str, role: str, n: tuple[int, int], nz: int, z0: float, z1: float,
           size: float, cell_type: str) -> Part:
    nx, ny = n
    x = np.linspace(0.0, size, nx + 1)
    y = np.linspace(0.0, size, ny + 1)
    z = np.linspace(z0, z1, nz + 1)
    pts = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1).reshape(-1, 3)
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz),
                                             indexing="ij"))

    def idx(di, dj, dk):
        return ((i + di) * (ny + 1) + (j + dj)) * (nz + 1) + (k + dk)

    corners = np.stack([idx((b >> 2) & 1, (b >> 1) & 1, b & 1) for b in range(8)], axis=1)
    local = _KUHN if cell_type == "tet4" else _WEDGES
    cells = corners[:, local].reshape(-1, local.shape[1])
    from ..topology import boundary_faces

    faces, _ = boundary_faces(cells, cell_type, len(pts))
    fz = pts[faces][:, :, 2]
    bottom = faces[np.all(fz == z0, axis=1)]
    top = faces[np.all(fz == z1, axis=1)]
    lo = np.flatnonzero(pts[:, 2] == z0)
    hi = np.flatnonzero(pts[:, 2] == z1)
    if name == FEMUR_BONE:
        surfaces, sets = {"footprint": top}, {"fixed": lo}
    elif name == FEMUR_CART:
        surfaces, sets = {"base": bottom, "top": top}, {}
    elif name == PELVIS_CART:
        surfaces, sets = {"base": top, "top": bottom}, {}
    else:
        surfaces, sets = {"footprint": bottom}, {"load": hi}
    return Part(name, role, pts, cells, cell_type, surfaces, sets)


def blocks_parts(n: tuple[int, int] = (3, 3), layers: tuple[int, int, int, int] = (2, 2, 2, 2),
                 thickness: tuple[float, float, float, float] = (4.0, 1.5, 1.5, 4.0),
                 size: float = 10.0, gap: float = 0.0, cell_type: str = "tet4") -> list[Part]:
    """Four stacked blocks shaped like a hip in miniature (the FEBio fixtures' model).

    Femur bone, femoral cartilage, pelvic cartilage, pelvis bone, stacked along +z, each a
    ``size`` x ``size`` box of ``n`` cells across and ``layers`` cells thick, meshed with
    ``tet4`` (six tets per grid cell) or ``penta6`` (two wedges per grid cell); separate nodes
    per part, coincident at the bone-cartilage interfaces; the cartilages ``gap`` mm apart.
    For tests, the benchmark and smoke runs.

    Examples
    --------
    >>> [p.n_cells for p in blocks_parts()]
    [108, 108, 108, 108]
    """
    if cell_type not in ("tet4", "penta6"):
        raise InputError(f"blocks_parts: cell type {cell_type!r} not supported")
    tb, tfc, tpc, tpb = thickness
    z = np.cumsum([0.0, tb, tfc, gap, tpc, tpb])
    spec = [(FEMUR_BONE, "bone", layers[0], z[0], z[1]),
            (FEMUR_CART, "cartilage", layers[1], z[1], z[2]),
            (PELVIS_CART, "cartilage", layers[2], z[3], z[4]),
            (PELVIS_BONE, "bone", layers[3], z[4], z[5])]
    return [_block(name, role, n, nz, z0, z1, size, cell_type)
            for name, role, nz, z0, z1 in spec]
