"""Helpers shared by the subcommand modules: output, parameter and scenario flags."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from ..cartilage.gap_params import GAP_SECTIONS, GapParams, load_gap_params
from ..cartilage.params import PRESETS, HipParams, load_params
from ..cartilage.params import SECTIONS as PARAM_SECTIONS
from ..config import load_toml_overrides, override, parse_assignment, sections
from ..errors import InputError
from ..febio.scenario import Scenario, load_scenario

__all__ = ["add_hip_inputs", "add_output_flags", "add_param_flags", "add_units_flag",
           "add_bone_mesh_flag",
           "add_scenario_flags", "params_from_args", "scenario_from_args", "gap_params_from_args",
           "emit", "say"]

#: Scenario tables a ``--set`` may name (``load.displacement=0.5``).
SCENARIO_SECTIONS = tuple(sections(Scenario()))


def add_output_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true",
                   help="print a machine-readable JSON summary on stdout (nothing else)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print only warnings and errors")


def add_hip_inputs(p: argparse.ArgumentParser) -> None:
    """``FEMUR PELVIS -o OUTDIR`` (the output folder required)."""
    p.add_argument("femur", type=Path, help="femur surface (STL, OBJ, PLY, OFF, VTK, VTU, ...)")
    p.add_argument("pelvis", type=Path, help="pelvis (hemipelvis) surface")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR",
                   help="folder to write into (created if missing)")


def add_param_flags(p: argparse.ArgumentParser, *, scenario: bool = False) -> None:
    """``--params``, ``--set`` and ``--units``; with ``scenario`` ``--set`` also takes
    scenario keys."""
    p.add_argument("--params", metavar="FILE", type=Path,
                   help="TOML file with [femoral], [acetabular], [thickness], [joint], "
                        "[repair], [interface] tables; missing values keep the defaults (see "
                        "README, 'Parameters'); 'paper' selects the paper's method")
    p.add_argument("--joint-space", metavar="MM", type=float, dest="joint_space",
                   help="rest-position correction: translate the femur along the joint axis "
                        "until the median joint space is MM before building the cartilage "
                        "(supine scans are pre-loaded); sets joint.target_gap")
    also = (" or a scenario value, e.g. --set load.displacement=0.5" if scenario else "")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   help="override one parameter, e.g. --set femoral.delta=4.5" + also
                        + " (repeatable; applied after the files)")
    add_units_flag(p)


def add_units_flag(p: argparse.ArgumentParser) -> None:
    """``--units`` of the bone files."""
    p.add_argument("--units", choices=["auto", "mm", "cm", "m"], default="auto",
                   help="units of the bone files (default: auto = mm, or metres with a "
                        "warning when a bone is smaller than 1 unit across)")


def add_bone_mesh_flag(p: argparse.ArgumentParser) -> None:
    """``--bone-mesh graded|full`` (sets ``bone_mesh.mode``)."""
    p.add_argument("--bone-mesh", choices=["graded", "full"], default=None,
                   help="graded (default): adapt each bone to the joint before the cartilage "
                        "is made (bone_mesh.joint_size mm in the joint, growing to "
                        "bone_mesh.far_size away from it; change them with --set "
                        "bone_mesh.joint_size=1.0); full: keep every triangle of the "
                        "segmentation")


def _sets(args: argparse.Namespace, allowed: tuple[str, ...]) -> dict[str, dict[str, str]]:
    """The ``--set`` values grouped by owner: ``{"params": {...}, "scenario": {...}}``."""
    out: dict[str, dict[str, str]] = {"params": {}, "scenario": {}, "gap": {}}
    for item in getattr(args, "set", None) or []:
        key, value = parse_assignment(item)
        section = key.split(".", 1)[0]
        if section in PARAM_SECTIONS and "params" in allowed:
            out["params"][key] = value
        elif section in SCENARIO_SECTIONS and "scenario" in allowed:
            out["scenario"][key] = value
        elif section in GAP_SECTIONS and "gap" in allowed:
            out["gap"][key] = value
        else:
            known = [*(PARAM_SECTIONS if "params" in allowed else ()),
                     *(SCENARIO_SECTIONS if "scenario" in allowed else ()),
                     *(GAP_SECTIONS if "gap" in allowed else ())]
            raise InputError(f"--set {item!r}: unknown section {section!r}; use one of "
                             f"{', '.join(known)}")
    return out


def params_from_args(args: argparse.Namespace, allowed: tuple[str, ...] = ("params",)
                     ) -> HipParams:
    """The cartilage parameters: defaults, then ``--params FILE``, then ``--set``, then the
    named flags (``--bone-mesh``, ``--joint-space``)."""
    path = getattr(args, "params", None)
    preset = path is not None and os.fspath(path) in PRESETS and not os.path.exists(path)
    if "gap" in allowed and path is not None and not preset:  # the file may hold gap tables
        values = {k: v for k, v in load_toml_overrides(path).items()
                  if k.split(".", 1)[0] not in GAP_SECTIONS}
        try:
            params = override(HipParams(), values, what="parameter")
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None
    else:
        params = load_params(path)
    sets: dict[str, Any] = dict(_sets(args, allowed)["params"])
    if getattr(args, "bone_mesh", None) is not None:
        sets["bone_mesh.mode"] = args.bone_mesh
    if getattr(args, "joint_space", None) is not None:
        sets["joint.target_gap"] = args.joint_space
    return override(params, sets, what="parameter")


def gap_params_from_args(args: argparse.Namespace, allowed: tuple[str, ...] = ("gap",)
                         ) -> GapParams:
    """The gap parameters: defaults, then the ``[sacroiliac]``/``[pubic]`` tables of
    ``--params FILE``, then ``--set sacroiliac.KEY=VALUE``."""
    params = load_gap_params(getattr(args, "params", None))
    return override(params, _sets(args, allowed)["gap"], what="parameter")


def add_scenario_flags(p: argparse.ArgumentParser) -> None:
    """The scenario options shared by ``feb``, ``run`` and ``demo``."""
    p.add_argument("--scenario", type=Path, metavar="FILE",
                   help="scenario TOML; missing values keep the hip-stance defaults")
    p.add_argument("--displacement", type=float, metavar="MM",
                   help="pelvis displacement toward the femur in mm (default 1)")
    p.add_argument("--direction", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="direction of the pelvis displacement (default 0 0 -1)")
    p.add_argument("--material", choices=["neo-hookean", "isotropic-elastic"],
                   help="material model of bone and cartilage (default neo-hookean)")
    p.add_argument("--tied", choices=["tied-elastic", "tied-facet-on-facet"],
                   help="bone-cartilage contact (default tied-elastic)")
    p.add_argument("--sliding", choices=["sliding-elastic", "sliding-facet-on-facet"],
                   help="cartilage-cartilage contact (default sliding-elastic)")
    p.add_argument("--bones", choices=["deformable", "rigid"],
                   help="bones as deformable solids tied to the cartilage (default) or as "
                        "FEBio rigid bodies carrying the cartilage bases (no bone equations)")
    p.add_argument("--load-force", type=float, metavar="N",
                   help="push the pelvis with this force in N along --direction instead of "
                        "the displacement (needs --bones rigid)")


def scenario_from_args(args: argparse.Namespace, allowed: tuple[str, ...] = ("scenario",)
                       ) -> Scenario:
    """The scenario: defaults, then ``--scenario FILE``, then the named flags, then ``--set``."""
    values: dict[str, Any] = {}
    if args.displacement is not None:
        values["load.displacement"] = args.displacement
    if args.direction is not None:
        values["load.direction"] = list(args.direction)
    if args.material is not None:
        values["materials.model"] = args.material
    if args.tied is not None:
        values["tied.type"] = args.tied
    if args.sliding is not None:
        values["sliding.type"] = args.sliding
    if getattr(args, "bones", None) is not None:
        values["materials.bones"] = args.bones
    if getattr(args, "load_force", None) is not None:
        values["load.control"] = "force"
        values["load.force"] = args.load_force
    values.update(_sets(args, allowed)["scenario"])
    return override(load_scenario(args.scenario), values, what="scenario")


def emit(args: argparse.Namespace, summary: dict, text: str) -> None:
    """Print the JSON summary (``--json``) or the readable text (unless ``--quiet``)."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(summary, indent=2, default=str) + "\n")
    elif not getattr(args, "quiet", False):
        sys.stdout.write(text.rstrip() + "\n")


def say(args: argparse.Namespace, text: str) -> None:
    """A progress line on stderr (silent with --quiet or --json)."""
    if not getattr(args, "quiet", False) and not getattr(args, "json", False):
        sys.stderr.write(text.rstrip() + "\n")
        sys.stderr.flush()
