"""Write a gap joint on its own (three parts) as an FEBio 4.0 model.

Parts (from :func:`cargen_fe.meshing.gap.mesh_gap`): ``primary_bone`` (surface
``footprint``, node set ``fixed``), the layer (``si_cart`` or ``pubic_cart``: surfaces
``bottom``, ``top``) and ``secondary_bone`` (surface ``footprint``, node set ``load``).

The load case: the primary's ``fixed`` nodes are held (displacement 0 in x, y, z); the
secondary's ``load`` nodes move rigidly, ramped over the step: translated by the scenario's
load vector (``load.displacement`` along ``load.direction``), or by :class:`GapLoad`'s
translation, and turned by its rotation (prescribed with FEBio math expressions of the
initial coordinates ``X, Y, Z``). The layer is tied to both bones (the scenario's ``tied``
contact: primary = the layer's ``bottom`` / ``top``, secondary = the bone's ``footprint``).
Logfiles: the layer's stresses and the reaction forces on both node sets.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import InputError
from ..part import GAP_CART, PRIMARY_BONE, SECONDARY_BONE, Part
from ..records import Record
from .scenario import Scenario
from .writer import (
    FebWriteResult,
    _model_name,
    check_parts_have,
    render_template,
    tie_contact,
    write_model,
)

__all__ = ["GapLoad", "write_gap_feb", "gap_logfile_names", "check_gap_parts"]


@dataclass(frozen=True)
class GapLoad(Record):
    """The secondary bone's rigid motion (reached at the end of the step).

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
            raise InputError("GapLoad: rotation_axis must be a non-zero vector")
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


def check_gap_parts(parts: Sequence[Part]) -> dict[str, Part]:
    """The three parts of a gap model by name (primary bone, layer, secondary bone).

    Raises
    ------
    InputError
        Naming the missing part, surface or node set.
    """
    layers = set(GAP_CART.values())
    by_name = {p.name: p for p in parts}
    layer = [n for n in by_name if n in layers]
    if len(parts) != 3 or len(layer) != 1 or not {PRIMARY_BONE, SECONDARY_BONE} <= set(by_name):
        raise InputError(f"write_gap_feb: need the parts {PRIMARY_BONE}, one of "
                         f"{', '.join(sorted(layers))}, {SECONDARY_BONE}; got "
                         f"{', '.join(by_name) or 'none'}")
    need = {PRIMARY_BONE: (("footprint",), ("fixed",)), layer[0]: (("bottom", "top"), ()),
            SECONDARY_BONE: (("footprint",), ("load",))}
    return check_parts_have(by_name, need, {PRIMARY_BONE: "bone", layer[0]: "cartilage",
                                            SECONDARY_BONE: "bone"})


def gap_logfile_names(model: str, layer: str) -> dict[str, str]:
    """Logfile names of a gap model (keys describe the content)."""
    return {f"stress {layer}": f"{model}_stress_{layer}.txt",
            f"reaction {PRIMARY_BONE}_fixed": f"{model}_reaction_fixed.txt",
            f"reaction {SECONDARY_BONE}_load": f"{model}_reaction_load.txt"}


def write_gap_feb(parts: Sequence[Part], scenario: Scenario | None,
                  path: str | os.PathLike[str], load: GapLoad | None = None, *,
                  validate: bool = True) -> FebWriteResult:
    """Write a gap joint model (see the module docstring), validated, atomically.

    Parameters
    ----------
    parts : sequence of Part
        ``primary_bone``, the layer, ``secondary_bone``.
    scenario : Scenario or None
        Materials, tied contact, control, solver, and the default translation.
    path : path
    load : GapLoad, optional
        The secondary's motion (default: the scenario's load vector, no rotation).

    Returns
    -------
    FebWriteResult
        ``sliding_primary`` / ``sliding_secondary`` are empty (there is no sliding contact).
    """
    t0 = time.perf_counter()
    scenario = scenario or Scenario()
    load = load or GapLoad()
    path = Path(path)
    model = _model_name(path)
    by_name = check_gap_parts(parts)
    layer = next(n for n in by_name if n not in (PRIMARY_BONE, SECONDARY_BONE))
    parts_in_order = {PRIMARY_BONE: by_name[PRIMARY_BONE], layer: by_name[layer],
                      SECONDARY_BONE: by_name[SECONDARY_BONE]}
    ties = [("primary_tie", f"{layer}_bottom", f"{PRIMARY_BONE}_footprint", "bottom"),
            ("secondary_tie", f"{layer}_top", f"{SECONDARY_BONE}_footprint", "top")]
    contacts = [tie_contact(name, by_name[layer], surf, scenario)
                for name, _, _, surf in ties]
    boundary = []
    for dof in "xyz":
        boundary.append(render_template("bc_prescribed.xml", name=f"primary_fixed_{dof}",
                                        node_set=f"{PRIMARY_BONE}_fixed", dof=dof, lc=1,
                                        value=0))
    for dof, value in zip("xyz", load.dof_values(scenario.load.vector), strict=True):
        text = render_template("bc_prescribed.xml", name=f"secondary_load_{dof}",
                               node_set=f"{SECONDARY_BONE}_load", dof=dof, lc=1, value=value)
        if load.rotation_angle != 0:
            text = text.replace('<value lc="1">', '<value lc="1" type="math">')
        boundary.append(text)
    names = gap_logfile_names(model, layer)
    logs = [render_template("log_element.xml", file=names[f"stress {layer}"], elem_set=layer)]
    for key, node_set in ((f"reaction {PRIMARY_BONE}_fixed", f"{PRIMARY_BONE}_fixed"),
                          (f"reaction {SECONDARY_BONE}_load", f"{SECONDARY_BONE}_load")):
        logs.append(render_template("log_node.xml", file=names[key], node_set=node_set))
    output = render_template("output.xml", compression=scenario.output.plot_compression,
                             logfiles="".join(logs).rstrip("\n")).rstrip("\n")
    comment = (f"written by cargen-fe {__version__}; gap joint {layer}; units mm, N, MPa; "
               f"primary fixed, secondary moved {load.to_dict()}")
    warnings = write_model(path, parts_in_order, [tie[:3] for tie in ties], scenario,
                           comment=comment, boundary="".join(boundary).rstrip("\n"),
                           contacts="".join(contacts).rstrip("\n"), output=output,
                           validate=validate)
    return FebWriteResult(path=path, model=model, logfiles=names,
                          n_nodes=sum(p.n_points for p in parts_in_order.values()),
                          n_elements=sum(p.n_cells for p in parts_in_order.values()),
                          sliding_primary="", sliding_secondary="", warnings=warnings,
                          seconds=time.perf_counter() - t0)
