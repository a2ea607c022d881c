"""Write a model (its Parts, its Layout and a Scenario) as an FEBio 4.0 ``.feb`` file.

What the sections say comes from the model's :class:`~cargen_fe.layout.Layout` (a joint, a
joint with a gap layer, a gap layer on its own); the generic pieces - templates, bulk
arrays, the atomic validated write - are :mod:`cargen_fe.febio.blocks`'.

Names in the file: parts as domains (``<bone>_bone``, ``<bone>_cart``, ...); surfaces
``<part>_<surface>`` (``<bone>_cart_top``), node sets ``<part>_<set>`` (``<bone>_bone_fixed``);
materials ``bone`` and ``cartilage`` (the roles); surface pairs and contacts: each tie of the
layout (``<bone>_tie`` for each side, ``<layer>_<bone>_tie`` for a gap layer) and ``joint``
(the sliding contact); load controllers ``ramp`` (the load), ``augment`` (the augmentation
schedule, when the scenario has one) and ``seat`` (force control).

The load case: the layout's held bone's ``fixed`` nodes get a prescribed displacement of 0
(so FEBio reports their reaction force), the driven bone's ``load`` nodes move by the
scenario's load vector on a ramp (or by a :class:`RigidMotion`, which may turn them too).
With ``materials.bones = "rigid"`` (a joint's model without gap layers) each bone is a rigid
body whose material is named after its part: the cartilage bases are its rigid nodes (``bc``
type ``rigid``, no tied contacts), the ``Rigid`` section fixes the held bone's body and
drives the other's (rotations held; ``rigid_displacement`` on a ramp, or under force
control a ``Step`` section: the seat by displacement, then ``rigid_force`` TARGET), and a
``rigid_body_data`` logfile records both bodies' reaction forces and positions.

Logfiles: the stresses of every layer, the contact pressure and contact area of both
articulating surfaces, the reaction of the held nodes (or the rigid bodies).
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import InputError
from ..layout import Layout, known_layouts, layout_matching
from ..part import Part
from ..records import Record
from .blocks import (
    check_parts_have,
    control_section,
    curve_id,
    indent,
    load_curves,
    materials_section,
    model_name,
    render_template,
    tie_contact,
    tolerance_lc,
    write_model,
)
from .scenario import Scenario
from .validate import Problem

__all__ = ["write_feb", "FebWriteResult", "RigidMotion", "logfile_names", "sliding_pair",
           "model_layout"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FebWriteResult:
    """What :func:`write_feb` wrote.

    Attributes
    ----------
    path : Path
        The ``.feb`` file.
    model : str
        Model name (the file stem); logfile names start with it.
    layout : str
        The layout's name.
    logfiles : dict of str to str
        What each logfile FEBio will write holds -> file name (relative to the ``.feb``).
    n_nodes, n_elements : int
    sliding_primary, sliding_secondary : str
        The articulating surfaces chosen as primary and secondary of the sliding contact
        (empty without one).
    warnings : list of Problem
        Validator warnings on the written file.
    seconds : float
        Time to format, write and validate.
    """

    path: Path
    model: str
    layout: str
    logfiles: dict[str, str]
    n_nodes: int
    n_elements: int
    sliding_primary: str
    sliding_secondary: str
    warnings: list[Problem] = field(default_factory=list)
    seconds: float = 0.0


@dataclass(frozen=True)
class RigidMotion(Record):
    """The driven bone's motion, reached at the end of the step (deformable bones).

    Attributes
    ----------
    translation : (3,) float or None
        mm; None takes the scenario's load vector.
    rotation_axis : (3,) float
        Axis of the rotation (normalised).
    rotation_angle : float
        Radians, right-handed about ``rotation_axis``.
    centre : (3,) float
        A point on the rotation axis (mm).
    """

    translation: tuple[float, float, float] | None = None
    rotation_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    rotation_angle: float = 0.0
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def dof_values(self, default_translation: Sequence[float]) -> list[str]:
        """The prescribed x, y, z displacements: numbers, or math expressions of the initial
        coordinates when there is a rotation (``u = (R - I)(X - c) + t``)."""
        t = np.asarray(self.translation if self.translation is not None
                       else default_translation, dtype=np.float64)
        if self.rotation_angle == 0:
            return [repr(float(x)) for x in t]
        axis = np.asarray(self.rotation_axis, dtype=np.float64)
        n = float(np.linalg.norm(axis))
        if not n > 0:
            raise InputError("RigidMotion: rotation_axis must be a non-zero vector")
        k = axis / n
        kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        a = self.rotation_angle
        rot = np.eye(3) + math.sin(a) * kx + (1.0 - math.cos(a)) * (kx @ kx)
        m = rot - np.eye(3)
        c = np.asarray(self.centre, dtype=np.float64)
        const = t - m @ c
        out = []
        for i in range(3):
            terms = [f"{float(m[i, j])!r}*{v}" for j, v in enumerate("XYZ") if m[i, j] != 0]
            out.append("+".join([*terms, repr(float(const[i]))]).replace("+-", "-"))
        return out


def model_layout(parts: Sequence[Part], layout: Layout | None = None) -> Layout:
    """The layout of ``parts``: ``layout`` if given, else the preset layout whose parts they
    are.

    Raises
    ------
    InputError
        Parts that are not Part objects, duplicate names, or no layout matching them.
    """
    names = []
    for p in parts:
        if not isinstance(p, Part):
            raise InputError(f"write_feb: expected Part objects, got {type(p).__name__}")
        names.append(p.name)
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise InputError(f"write_feb: two parts are named {dup[0]!r}")
    lay = layout or layout_matching(names) or _closest_layout(names)
    if lay is None:
        raise InputError(f"write_feb: the parts {', '.join(names) or 'none'} are no model this "
                         "project makes (a joint's four parts, with a gap layer's two, or a "
                         "gap layer's three)")
    missing = [n for n in lay.parts if n not in names]
    extra = [n for n in names if n not in lay.parts]
    if missing or extra:
        raise InputError(f"write_feb: the {lay.name} model needs the parts "
                         f"{', '.join(lay.parts)}; "
                         + (f"missing {', '.join(missing)}" if missing else "")
                         + ("; " if missing and extra else "")
                         + (f"unexpected {', '.join(extra)}" if extra else ""))
    return lay


def _closest_layout(names: Sequence[str]) -> Layout | None:
    """The preset layout sharing the most part names with ``names`` (the fewest parts on a
    tie), so that a model with a part missing or extra is told which; None if none shares
    any."""
    given = set(names)
    best = max(known_layouts(), key=lambda lay: (len(given & set(lay.parts)), -len(lay.parts)))
    return best if given & set(best.parts) else None


def _area(part: Part, surface: str) -> float:
    p, f = part.points, part.surfaces[surface]
    return float(0.5 * np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]],
                                               p[f[:, 2]] - p[f[:, 0]]), axis=1).sum())


def sliding_pair(parts: dict[str, Part], scenario: Scenario, layout: Layout
                 ) -> tuple[str, str]:
    """The (primary, secondary) cartilage parts of the sliding contact.

    ``scenario.sliding.primary == "auto"`` takes the articulating (``top``) surface of smaller
    area as primary; ``"head"`` / ``"socket"`` or a part name choose one; see
    :class:`~cargen_fe.febio.scenario.SlidingContact`.
    """
    assert layout.sliding is not None
    head, socket = layout.sliding
    choice = scenario.sliding.primary
    if choice == "auto":
        choice = head if _area(parts[head], "top") < _area(parts[socket], "top") else socket
    choice = {"head": head, "socket": socket}.get(choice, choice)
    if choice not in (head, socket):
        raise InputError(f"scenario [sliding] primary = {choice!r}: this model's cartilages "
                         f"are {head} and {socket}")
    return choice, (socket if choice == head else head)


def logfile_names(model: str, layout: Layout, rigid: bool = False, grip: bool = False
                  ) -> dict[str, str]:
    """Logfile names FEBio writes for a model named ``model`` (keys describe the content);
    ``rigid``: the model with rigid bones (``rigid bodies`` instead of the node reaction);
    ``grip``: deformable bones under force control (the grip's ``rigid bodies`` as well)."""
    out = {}
    for la in layout.layers:
        out[f"stress {la.part}"] = f"{model}_stress_{la.part}.txt"
    for dom in layout.sliding or ():
        out[f"contact pressure {dom}_top"] = f"{model}_cpress_{dom}_top.txt"
        out[f"contact area {dom}_top"] = f"{model}_carea_{dom}_top.txt"
    if rigid:
        out["rigid bodies"] = f"{model}_rigid_bodies.txt"
    else:
        out[f"reaction {layout.fixed.part}_fixed"] = f"{model}_reaction.txt"
        if grip:
            out["rigid bodies"] = f"{model}_rigid_bodies.txt"
    return out


# ---------------------------------------------------------------------------- sections
def _rigid_bases(layout: Layout) -> str:
    """Each cartilage base made rigid nodes of its bone's rigid body."""
    return "".join(render_template("bc_rigid.xml", name=f"{la.part}_on_{bone}",
                                   node_set=f"@surface:{la.part}_base", rb=bone)
                   for la in layout.layers
                   for bone in [layout.bone(la.bone).part]).rstrip("\n")


def grip_name(layout: Layout) -> str:
    """The rigid grip's material under force control of deformable bones (``<bone>_grip`` of
    the driven bone)."""
    return f"{layout.loaded.bone}_grip"


def _rigid(s: Scenario, curves: dict[str, list[tuple[float, float]]], layout: Layout,
           body: str, held: str | None) -> tuple[str, str]:
    """The ``Rigid`` section and (force control) the ``Step`` section.

    ``body`` is the driven rigid body (the driven bone's, or the grip of a deformable one),
    ``held`` the held bone's rigid body (rigid bones) or None.
    """
    driven = layout.loaded
    fixed = "" if held is None else render_template(
        "rigid_fixed.xml", name=f"{layout.fixed.bone}_fixed", rb=held, Rx=1, Ry=1, Rz=1, Ru=1,
        Rv=1, Rw=1)
    turn = render_template("rigid_fixed.xml", name=f"{driven.bone}_no_rotation",
                           rb=body, Rx=0, Ry=0, Rz=0, Ru=1, Rv=1, Rw=1)
    ld = s.load

    def moves(vector, lc: int, prefix: str) -> str:
        return "".join(render_template("rigid_displacement.xml", name=f"{prefix}_{d}",
                                       rb=body, dof=d, lc=lc, value=float(u))
                       for d, u in zip("xyz", vector, strict=True))

    if ld.control == "displacement":
        body_text = fixed + turn + moves(ld.vector, curve_id(curves, "ramp"),
                                         f"{driven.bone}_load")
        return f"\t<Rigid>\n{body_text}\t</Rigid>\n", ""
    seat_steps = 2
    seat = indent(control_section(s, time_steps=seat_steps, step_size=ld.SEAT_TIME / seat_steps,
                                  dtmax=ld.SEAT_TIME / seat_steps), 2)
    seat_rigid = "\t<Rigid>\n" + moves(ld.along(ld.seat), curve_id(curves, "seat"),
                                        f"{driven.bone}_seat") + "\t</Rigid>"
    steps = [render_template("step.xml", id=1, name="seat", control=seat,
                             sections=indent(seat_rigid, 2))]
    load = indent(control_section(s), 2)
    for k, (name, force) in enumerate(zip(ld.step_names, ld.force_phases, strict=True)):
        push = "".join(render_template("rigid_force.xml", name=f"{driven.bone}_force_{d}",
                                       rb=body, dof=f"R{d}", value=float(f))
                       for d, f in zip("xyz", force, strict=True))
        steps.append(render_template("step.xml", id=k + 2, name=name, control=load,
                                     sections=indent("\t<Rigid>\n" + push + "\t</Rigid>", 2)))
    return f"\t<Rigid>\n{fixed}{turn}\t</Rigid>\n", f"\t<Step>\n{''.join(steps)}\t</Step>\n"


def _grip_material(s: Scenario, layout: Layout, parts: dict[str, Part], n_materials: int
                   ) -> str:
    """The grip: a rigid body of no elements at the driven bone's load nodes' centroid."""
    p = parts[layout.loaded.part]
    centre = p.points[p.node_sets["load"]].mean(axis=0)
    com = ",".join(f"{float(c):.6g}" for c in centre)
    return render_template("material_grip.xml", id=n_materials + 1, name=grip_name(layout),
                           density=s.materials.density, E=float(s.materials.bone_E),
                           v=float(s.materials.bone_v), com=com).rstrip("\n")


def _boundary(s: Scenario, layout: Layout, motion: RigidMotion | None) -> str:
    """The held bone's fixed nodes held; the driven bone's load nodes moved (or, under force
    control, attached to the grip)."""
    held, driven = layout.fixed, layout.loaded
    out = []
    for dof in "xyz":
        out.append(render_template("bc_prescribed.xml", name=f"{held.bone}_fixed_{dof}",
                                   node_set=f"{held.part}_fixed", dof=dof, lc=1, value=0))
    if s.load.control == "force":
        out.append(render_template("bc_rigid.xml", name=f"{driven.bone}_grip",
                                   node_set=f"{driven.part}_load", rb=grip_name(layout)))
        return "".join(out).rstrip("\n")
    values = (motion.dof_values(s.load.vector) if motion is not None
              else [float(u) for u in s.load.vector])
    for dof, u in zip("xyz", values, strict=True):
        text = render_template("bc_prescribed.xml", name=f"{driven.bone}_load_{dof}",
                               node_set=f"{driven.part}_load", dof=dof, lc=1, value=u)
        if motion is not None and motion.rotation_angle != 0:
            text = text.replace('<value lc="1">', '<value lc="1" type="math">')
        out.append(text)
    return "".join(out).rstrip("\n")


def _contacts(parts: dict[str, Part], s: Scenario, layout: Layout,
              curves: dict[str, list[tuple[float, float]]], rigid: bool = False) -> str:
    """The ties (none with rigid bones: the bases are rigid nodes) and the sliding joint."""
    sl = s.sliding
    out: list[str] = []
    if not rigid:
        lc = tolerance_lc(s.tied, curves)
        out += [tie_contact(t.name, parts[t.layer_part], t.layer_surface, s, lc)
                for t in layout.ties]
    if layout.sliding is not None:
        tmpl = ("contact_sliding_elastic.xml" if sl.type == "sliding-elastic"
                else "contact_sliding_facet_on_facet.xml")
        out.append(render_template(
            tmpl, name="joint", surface_pair="joint", laugon=sl.laugon, tolerance=sl.tolerance,
            tolerance_lc=tolerance_lc(sl, curves), smooth_aug=sl.smooth_aug,
            gaptol=sl.gaptol, penalty=sl.penalty, auto_penalty=sl.auto_penalty,
            two_pass=sl.two_pass, search_tolerance=sl.search_tolerance,
            contact_symmetric=s.solver.symmetric_stiffness == "symmetric",
            search_radius=sl.search_radius, minaug=sl.minaug, maxaug=sl.maxaug))
    return "".join(out).rstrip("\n")


def _output(model: str, s: Scenario, layout: Layout, rigid_ids: Sequence[int] = (),
            grip: int | None = None) -> str:
    """Plot file and logfiles; ``rigid_ids``: the material ids of rigid bodies (their
    reactions replace the held nodes' reactions); ``grip``: the grip's material id (its
    force and position are logged with the held nodes' reactions)."""
    logs = []
    names = logfile_names(model, layout, rigid=bool(rigid_ids), grip=grip is not None)
    for la in layout.layers:
        logs.append(render_template("log_element.xml", file=names[f"stress {la.part}"],
                                    elem_set=la.part))
    for dom in layout.sliding or ():
        surf = f"{dom}_top"
        logs.append(render_template("log_face.xml", file=names[f"contact pressure {surf}"],
                                    surface=surf))
        logs.append(render_template("log_surface.xml", file=names[f"contact area {surf}"],
                                    surface=surf))
    if rigid_ids:
        logs.append(render_template("log_rigid.xml", file=names["rigid bodies"],
                                    ids=",".join(str(i) for i in rigid_ids)))
    else:
        held = layout.fixed.part
        logs.append(render_template("log_node.xml", file=names[f"reaction {held}_fixed"],
                                    node_set=f"{held}_fixed"))
        if grip is not None:
            logs.append(render_template("log_rigid.xml", file=names["rigid bodies"],
                                        ids=str(grip)))
    return render_template("output.xml", compression=s.output.plot_compression,
                           logfiles="".join(logs).rstrip("\n")).rstrip("\n")


# ---------------------------------------------------------------------------- entry point
def write_feb(parts: Sequence[Part], scenario: Scenario | None,
              path: str | os.PathLike[str], *, layout: Layout | None = None,
              motion: RigidMotion | None = None, validate: bool = True) -> FebWriteResult:
    """Write a model as an FEBio 4.0 file, validated, atomically.

    Parameters
    ----------
    parts : sequence of Part
        The model's parts (see :attr:`Layout.parts`) with the surfaces and node sets its
        layout needs (:meth:`Layout.requirements`).
    scenario : Scenario or None
        The load case; None is the default (the hip stance).
    path : path
        Target ``.feb``; its stem names the model and the logfiles.
    layout : Layout, optional
        The model's layout (default: the preset layout whose parts these are).
    motion : RigidMotion, optional
        The driven bone's motion (default: the scenario's load vector, no rotation);
        deformable bones only.
    validate : bool
        Validate the written file before renaming it into place (default True; the
        benchmark switches it off to time the writing alone).

    Returns
    -------
    FebWriteResult

    Raises
    ------
    InputError
        Parts missing or malformed, or a scenario the layout cannot take.
    ValidationError
        The written file breaks a schema or semantic rule (then no file is left at ``path``).

    Examples
    --------
    >>> from cargen_fe.febio.writer import write_feb          # doctest: +SKIP
    >>> res = write_feb(parts, None, "out/model.feb")         # doctest: +SKIP
    >>> res.logfiles["reaction scapula_bone_fixed"]           # doctest: +SKIP
    'model_reaction.txt'
    """
    t0 = time.perf_counter()
    scenario = scenario or Scenario()
    path = Path(path)
    model = model_name(path)
    lay = model_layout(parts, layout)
    by_name = {p.name: p for p in parts}
    ordered = check_parts_have(by_name, lay.requirements(), lay.roles)
    rigid = scenario.materials.bones == "rigid"
    has_gap = any(la.kind == "gap" for la in lay.layers)
    if rigid and (has_gap or lay.sliding is None):
        raise InputError(f"rigid bones (materials.bones = 'rigid') are written for a joint's "
                         f"model without gap layers, not for the {lay.name} model; use "
                         "deformable bones there")
    if motion is not None and rigid:
        raise InputError("a RigidMotion drives deformable bones only")
    pairs = [] if rigid else [(t.name, f"{t.layer_part}_{t.layer_surface}",
                               f"{t.bone_part}_{t.bone_surface}") for t in lay.ties]
    primary = secondary = ""
    if lay.sliding is not None:
        primary, secondary = sliding_pair(ordered, scenario, lay)
        pairs.append(("joint", f"{primary}_top", f"{secondary}_top"))
    comment = (f"written by cargen-fe {__version__}; scenario {scenario.name}; units mm, N, "
               "MPa" + (f"; sliding primary {primary}_top" if primary else
                        f"; gap layer {lay.name}")
               + ("; rigid bones" if rigid else ""))
    curves = load_curves(scenario, rigid)
    materials = materials_section(scenario, ordered)
    force = scenario.load.control == "force"
    if force and has_gap:
        raise InputError(f"force control is written for a joint's model without gap layers, "
                         f"not for the {lay.name} model")
    if force and motion is not None:
        raise InputError("a RigidMotion is a displacement; it cannot drive a force-controlled "
                         "model")
    if rigid:
        order = list(dict.fromkeys(materials[1].values()))  # material names in id order
        ids = [order.index(n) + 1 for n, p in ordered.items() if p.role == "bone"]
        rigid_sec, steps = _rigid(scenario, curves, lay, lay.loaded.part, lay.fixed.part)
        extra = {"boundary": _rigid_bases(lay), "rigid": rigid_sec, "steps": steps,
                 "output": _output(model, scenario, lay, ids)}
    elif force:
        n_mat = materials[0].count("<material ")
        materials = (materials[0] + "\n" + _grip_material(scenario, lay, ordered, n_mat),
                     materials[1])
        rigid_sec, steps = _rigid(scenario, curves, lay, grip_name(lay), None)
        extra = {"boundary": _boundary(scenario, lay, None), "rigid": rigid_sec,
                 "steps": steps, "output": _output(model, scenario, lay, grip=n_mat + 1)}
    else:
        extra = {"boundary": _boundary(scenario, lay, motion),
                 "output": _output(model, scenario, lay)}
    warnings = write_model(path, ordered, pairs, scenario, comment=comment,
                           contacts=_contacts(ordered, scenario, lay, curves, rigid),
                           validate=validate, curves=curves, materials=materials, **extra)
    n_nodes = sum(p.n_points for p in ordered.values())
    n_elem = sum(p.n_cells for p in ordered.values())
    dt = time.perf_counter() - t0
    log.debug("wrote %s: %d nodes, %d elements in %.2f s", path, n_nodes, n_elem, dt)
    return FebWriteResult(path=path, model=model, layout=lay.name,
                          logfiles=logfile_names(model, lay, rigid, grip=force and not rigid),
                          n_nodes=n_nodes,
                          n_elements=n_elem,
                          sliding_primary=f"{primary}_top" if primary else "",
                          sliding_secondary=f"{secondary}_top" if secondary else "",
                          warnings=warnings, seconds=dt)
