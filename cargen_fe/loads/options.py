"""The load a run asks for (``--load``, ``--body-mass``, ``--load-vector``, ``--landmarks``)
and its preparation on a meshed model.

:func:`prepare_load` finds the frames, resolves the cases to newtons and measures the seat;
the feb stage turns the result into the scenario's ``[load]`` and writes its record
(``model.load.json``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..geometry.triangles import corner_normals
from ..joints import get_joint
from ..layout import Layout
from ..part import Part
from ..records import Record
from .cases import LoadCase, get_load_case, read_load_cases
from .joint_load import (
    JointLoad,
    Seat,
    check_body_mass,
    custom_case,
    joint_frames,
    resolve_load,
    seat_distance,
)
from .landmarks import read_landmarks

__all__ = ["LoadOptions", "PreparedLoad", "prepare_load"]


@dataclass(frozen=True)
class LoadOptions(Record):
    """A physiological load: published cases or a vector, for one subject.

    Attributes
    ----------
    cases : tuple of str
        Load case names (``cargen-fe loads`` lists them), one FEBio step each, in order.
    body_mass_kg : float or None
        The subject's mass; needed by cases in % body weight.
    vector : (3,) float or None
        A custom force on the head bone (one more phase after the cases).
    frame : str
        The vector's frame: ``head`` (the head bone's), ``socket`` (the socket bone's) or
        ``scan``.
    units : {"bw", "N"}
        The vector's units (% body weight or newtons).
    landmarks : tuple of Path
        Landmark files for the frames (merged).
    case_files : tuple of Path
        TOML files of more load cases (``[[case]]`` tables).
    """

    cases: tuple[str, ...] = ()
    body_mass_kg: float | None = None
    vector: tuple[float, float, float] | None = None
    frame: str = "head"
    units: str = "bw"
    landmarks: tuple[Path, ...] = ()
    case_files: tuple[Path, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "cases", tuple(str(c) for c in self.cases))
        object.__setattr__(self, "landmarks", tuple(Path(p) for p in self.landmarks))
        object.__setattr__(self, "case_files", tuple(Path(p) for p in self.case_files))
        if self.body_mass_kg is not None:
            object.__setattr__(self, "body_mass_kg", check_body_mass(self.body_mass_kg))
        if self.vector is not None:
            frame, v, units = custom_case(self.vector, self.frame, self.units)
            object.__setattr__(self, "vector", tuple(float(c) for c in v))
            object.__setattr__(self, "units", units)

    @property
    def active(self) -> bool:
        """A physiological load was asked for."""
        return bool(self.cases) or self.vector is not None

    def check(self, joint: str) -> None:
        """Refuse, before any work, a load that cannot be applied: unknown case names, or
        cases in % body weight without a body mass.

        Raises
        ------
        InputError
        """
        if not self.active:
            return
        cases = _cases(self, joint)
        if self.body_mass_kg is None and any(
                c.per_body_weight if isinstance(c, LoadCase) else c[2] == "bw" for c in cases):
            raise InputError("the load cases are in % body weight: give the subject's body "
                             "mass (--body-mass KG, or the cohort column body_mass_kg)")

    def files(self) -> list[Path]:
        """The files the load reads (for provenance)."""
        return [*self.landmarks, *self.case_files]


@dataclass(frozen=True)
class PreparedLoad:
    """A load resolved on a model.

    Attributes
    ----------
    load : JointLoad
    seat : Seat
    socket_cartilage_area : float
        The socket cartilage's articulating area (mm^2), to report the contact area's share.
    values : dict
        The scenario ``[load]`` values (force control, one step a phase).
    """

    load: JointLoad
    seat: Seat
    socket_cartilage_area: float
    values: dict[str, Any]

    def record(self, options: LoadOptions) -> dict[str, Any]:
        """The JSON-able record written beside the model (``<model>.load.json``)."""
        return {"options": options.to_dict(), "load": self.load.to_dict(),
                "seat": self.seat.to_dict(),
                "socket_cartilage_area_mm2": self.socket_cartilage_area,
                "phase_end_times": [round(0.1 + k, 9)
                                    for k in range(1, len(self.load.phases) + 1)]}


def _cases(options: LoadOptions, joint: str) -> list[LoadCase | tuple[str, np.ndarray, str]]:
    extra: tuple[LoadCase, ...] = ()
    for f in options.case_files:
        extra = (*extra, *read_load_cases(f, joint))
    out: list[LoadCase | tuple[str, np.ndarray, str]] = []
    for name in options.cases:
        out.append(get_load_case(name, joint, extra))
    if options.vector is not None:
        out.append(custom_case(options.vector, options.frame, options.units))
    return out


def prepare_load(parts: Mapping[str, Part] | Sequence[Part], layout: Layout,
                 options: LoadOptions) -> PreparedLoad:
    """Frames, forces and seat of ``options`` on a meshed joint model.

    Raises
    ------
    InputError
        No joint model, an unknown case, a body mass missing or out of range, bad landmark
        or case files, too little shaft for the frame.
    """
    if not options.active:
        raise InputError("no load asked for (give --load NAME or --load-vector)")
    if layout.joint is None or any(la.kind == "gap" for la in layout.layers):
        raise InputError(f"a physiological load is applied to a joint's model without gap "
                         f"layers, not the {layout.name} model")
    marks = None
    for f in options.landmarks:
        m = read_landmarks(f)
        marks = m if marks is None else marks.merged(m)
    frames = joint_frames(parts, layout, marks)
    jl = resolve_load(_cases(options, layout.joint), frames, layout, options.body_mass_kg)
    seat = seat_distance(parts, layout, jl.phases[0].push_n)
    by = dict(parts) if isinstance(parts, Mapping) else {p.name: p for p in parts}
    sc = by[get_joint(layout.joint).socket.cart_part]
    tri = sc.points[sc.surfaces["top"]]
    area = float(0.5 * np.linalg.norm(corner_normals(tri), axis=1).sum())
    return PreparedLoad(load=jl, seat=seat, socket_cartilage_area=area,
                        values=jl.scenario_values(seat.seat_mm))
