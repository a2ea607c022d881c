"""Helpers shared by the subcommand modules: inputs, output, parameter and scenario flags.

Every command that takes bones takes them the same way: ``HEAD_BONE SOCKET_BONE`` and
``--joint hip|shoulder`` (the bones the joint's preset names, :mod:`cargen_fe.joints`), plus
``--sacrum`` for a layer whose secondary bone joins the joint's model (the hip's sacroiliac).
What a command changes (``--params``, ``--scenario``, ``--set`` and the named flags) is
collected into one :class:`~cargen_fe.pipeline.Changes` and applied to the joint's defaults
by :func:`options_from_args`.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..config import parse_assignment
from ..joints import JOINTS, Side, get_joint

__all__ = ["each_joint", "bone_names", "add_bone_inputs", "add_bones_command", "add_folder_io",
           "add_output_flags",
           "add_param_flags", "add_units_flag", "add_bone_mesh_flag", "add_scenario_flags",
           "add_joint_flag", "bone_files_of", "changes_from_args", "options_from_args", "emit",
           "say", "add_load_flags", "load_options_from_args"]


def add_output_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true",
                   help="print a machine-readable JSON summary on stdout (nothing else)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print only warnings and errors")


def add_joint_flag(p: argparse.ArgumentParser) -> None:
    """``--joint hip|shoulder``: the preset that names the bones, cartilages and parts."""
    names = ", ".join(f"{j.name} ({j.head.bone} + {j.socket.bone})" for j in JOINTS.values())
    p.add_argument("--joint", choices=list(JOINTS), default="hip",
                   help=f"the joint (default hip): {names}")


def each_joint(side: str) -> str:
    """A side's bone in every preset, for help texts: ``"the humerus (shoulder)"`` joined by
    ``or``; ``side`` is ``head`` or ``socket``."""
    def name(s: Side) -> str:
        return s.label or s.bone
    return " or ".join(f"the {name(getattr(j, side))} ({j.name})" for j in JOINTS.values())


def bone_names(sep: str = ", ", suffix: str = "") -> str:
    """Each preset's bones (and the secondary bones of the layers its model may hold), for
    help texts: ``"...; humerus.ply, scapula.ply (shoulder)"`` with ``suffix=".ply"``.
    """
    out = []
    for j in JOINTS.values():
        extra = [f"[{g.secondary}{suffix}]" for g in j.gap_layers if g.in_joint_model]
        out.append(sep.join([f"{b}{suffix}" for b in j.bones] + extra) + f" ({j.name})")
    return "; ".join(out)


def _sacrum_help() -> str:
    j = next(j for j in JOINTS.values() if j.with_layer("sacrum") is not None)
    g = j.with_layer("sacrum")
    assert g is not None
    return (f"{j.name}: also the {g.secondary}: the {g.name} layer ({g.primary} to "
            f"{g.secondary}) and the {g.secondary} join the model, tied to the {g.primary}, "
            f"and the {g.secondary} is driven instead of the {j.loaded.bone}; its parameters "
            f"are the [{g.name}] table / {g.name}.KEY")


def add_bone_inputs(p: argparse.ArgumentParser, *, sacrum: bool = True) -> None:
    """``HEAD_BONE SOCKET_BONE -o OUTDIR --joint J`` (and ``--sacrum``)."""
    p.add_argument("head_bone", type=Path, metavar="HEAD_BONE",
                   help=f"the bone of the joint's head: {each_joint('head')}; STL, OBJ, PLY, "
                        "OFF, VTK, VTU, ...")
    p.add_argument("socket_bone", type=Path, metavar="SOCKET_BONE",
                   help=f"the bone of the joint's socket: {each_joint('socket')}")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR",
                   help="folder to write into (created if missing)")
    add_joint_flag(p)
    if sacrum:
        p.add_argument("--sacrum", type=Path, metavar="SACRUM", help=_sacrum_help())


def add_folder_io(p: argparse.ArgumentParser, name: str, metavar: str, help: str, *,
                  output: str = "OUTDIR",
                  output_help: str = "folder to write into (created if missing)") -> None:
    """A stage's input (a folder or file, positional ``name``) and its ``-o`` output."""
    p.add_argument(name, type=Path, metavar=metavar, help=help)
    p.add_argument("-o", "--output", type=Path, required=True, metavar=output,
                   help=output_help)


def bone_files_of(args: argparse.Namespace) -> dict[str, Path]:
    """The bone files of the command line by the joint's bone names."""
    j = get_joint(args.joint)
    files = {j.head.bone: args.head_bone, j.socket.bone: args.socket_bone}
    sacrum = getattr(args, "sacrum", None)
    if sacrum is not None:
        files["sacrum"] = sacrum
    return j.order_bones(files)


def add_bones_command(p: argparse.ArgumentParser) -> None:
    """What the commands that take a joint's bones share: the bones, ``--joint``,
    ``--sacrum``, the parameter flags and the output flags."""
    add_bone_inputs(p)
    add_param_flags(p)
    add_output_flags(p)


def add_param_flags(p: argparse.ArgumentParser, *, scenario: bool = False) -> None:
    """``--params``, ``--joint-space``, ``--set`` and ``--units``; with ``scenario``
    ``--set`` also takes scenario keys."""
    p.add_argument("--params", metavar="FILE", type=Path,
                   help="TOML file of parameters: the joint's cartilage tables ("
                        + "; ".join(f"[{j.head.cartilage}], [{j.socket.cartilage}] for the "
                                    f"{j.name}" for j in JOINTS.values()) + "), "
                        "[thickness], [joint_space], [repair], [interface], [bone_mesh], a gap "
                        "layer's ([sacroiliac]); missing values keep the defaults; 'paper' "
                        "selects the paper's method (hip)")
    p.add_argument("--joint-space", metavar="MM", type=float, dest="joint_space",
                   help="rest-position correction: translate the head's bone along the joint "
                        "axis until the median joint space is MM before building the "
                        "cartilage (supine scans are pre-loaded); sets "
                        "joint_space.target_gap")
    also = (" or a scenario value, e.g. --set load.displacement=0.5" if scenario else "")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   help="override one parameter, e.g. --set "
                        f"{get_joint('hip').head.cartilage}.delta=4.5" + also
                        + " (repeatable; applied after the files and the named flags)")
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


def add_scenario_flags(p: argparse.ArgumentParser) -> None:
    """The scenario options shared by ``feb``, ``run`` and ``demo``."""
    p.add_argument("--scenario", type=Path, metavar="FILE",
                   help="scenario TOML; missing values keep the joint's default scenario")
    p.add_argument("--displacement", type=float, metavar="MM",
                   help="displacement of the driven bone toward the held one in mm (the "
                        "hip's default: 1, the paper's stance)")
    p.add_argument("--direction", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="direction of the displacement or force (the hip's default: 0 0 -1)")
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
                   help="push the driven bone with this force in N along --direction "
                        "instead of the displacement")
    add_load_flags(p)


def add_load_flags(p: argparse.ArgumentParser) -> None:
    """The physiological load options (``cargen-fe loads`` lists the cases)."""
    g = p.add_argument_group(
        "physiological load", "published in-vivo contact forces per body weight, applied by "
        "force in the head bone's anatomical frame (replaces the displacement; "
        "'cargen-fe loads' lists the cases with their sources)")
    g.add_argument("--load", action="append", default=[], metavar="CASE[,CASE...]",
                   help="load case(s), one FEBio step each, e.g. walking-heel-strike "
                        "(repeatable or comma-separated); 'none': not the joint's default "
                        "load (the shoulder's compression-444), the scenario's displacement")
    g.add_argument("--body-mass", type=float, metavar="KG", dest="body_mass",
                   help="the subject's body mass in kg (needed by cases in %% body weight)")
    g.add_argument("--load-vector", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   dest="load_vector", help="a custom force on the head bone (one more step)")
    g.add_argument("--load-frame", default="head", metavar="FRAME", dest="load_frame",
                   help="frame of --load-vector: head (the head bone's: lateral, anterior, "
                        "superior; default), socket (the socket bone's) or scan")
    g.add_argument("--load-units", choices=["bw", "N"], default="bw", dest="load_units",
                   help="units of --load-vector: %% body weight (default) or newtons")
    g.add_argument("--landmarks", action="append", default=[], type=Path, metavar="FILE",
                   help="anatomical landmarks (.mrk.json, .fcsv or label,x,y,z .csv) for the "
                        "frames (repeatable)")
    g.add_argument("--load-cases", action="append", default=[], type=Path, metavar="TOML",
                   dest="load_cases", help="more load cases ([[case]] tables: name, "
                                           "force_bw or force_n, source)")


def _load_names(args: argparse.Namespace) -> list[str]:
    """The names ``--load`` gives (repeatable, comma-separated), ``none`` included."""
    return [c.strip() for item in getattr(args, "load", None) or [] for c in item.split(",")
            if c.strip()]


def load_options_from_args(args: argparse.Namespace):
    """The :class:`~cargen_fe.loads.options.LoadOptions` of a command line."""
    from ..loads.options import LoadOptions

    cases = tuple(c for c in _load_names(args) if c != "none")
    vector = getattr(args, "load_vector", None)
    return LoadOptions(cases=cases, body_mass_kg=getattr(args, "body_mass", None),
                       vector=tuple(vector) if vector else None,
                       frame=getattr(args, "load_frame", "head"),
                       units=getattr(args, "load_units", "bw"),
                       landmarks=tuple(getattr(args, "landmarks", None) or ()),
                       case_files=tuple(getattr(args, "load_cases", None) or ()))


def changes_from_args(args: argparse.Namespace):
    """What the command line changes: ``--params``, ``--scenario``, then the named flags,
    then ``--set``."""
    from ..pipeline import Changes

    values: dict[str, Any] = {}
    named = {"bone_mesh": "bone_mesh.mode", "joint_space": "joint_space.target_gap",
             "displacement": "load.displacement", "material": "materials.model",
             "tied": "tied.type", "sliding": "sliding.type", "bones": "materials.bones"}
    for attr, key in named.items():
        if getattr(args, attr, None) is not None:
            values[key] = getattr(args, attr)
    if getattr(args, "direction", None) is not None:
        values["load.direction"] = list(args.direction)
    if getattr(args, "load_force", None) is not None:
        values["load.control"] = "force"
        values["load.force"] = args.load_force
    if (getattr(args, "load_force", None) is not None
            or getattr(args, "displacement", None) is not None or "none" in _load_names(args)):
        values["load.cases"] = []
    for item in getattr(args, "set", None) or []:
        key, value = parse_assignment(item)
        values[key] = value
    return Changes(getattr(args, "params", None), getattr(args, "scenario", None),
                   tuple(values.items()))


def options_from_args(args: argparse.Namespace, **kw: Any):
    """The pipeline options of a command line: the joint's defaults (``--joint``), ``kw``
    (mesh, solver and run choices), then :func:`changes_from_args`."""
    from ..pipeline import PipelineOptions

    opt = PipelineOptions.for_joint(getattr(args, "joint", "hip"), **kw)
    opt = replace(opt, cartilage=replace(opt.cartilage, units=getattr(args, "units", "auto")),
                  load=load_options_from_args(args))
    return changes_from_args(args).apply(opt)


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
