"""``cargen-fe gap PRIMARY [PRIMARY2] SECONDARY -o OUTDIR --layer sacroiliac|pubic``: the
layer that fills a gap joint (sacroiliac joint, pubic symphysis).

With two primary bones before the secondary (the sacroiliac joints of both sides), both are
made, each in its own subfolder of OUTDIR named after its primary bone's file
(``OUTDIR/<stem>/``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..joints import GAP_LAYERS
from ._common import add_output_flags, add_units_flag, emit, options_from_args, say

HELP = "generate the layer filling a gap joint (sacroiliac joint or pubic symphysis)"
DESCRIPTION = (
    HELP + ": its base on the primary bone's own triangles, its top on the secondary bone, "
    "a rim wall between them; checked (closed, manifold, no self-intersection, no crossing of "
    "either bone) before anything is written. Writes a cartilage folder: the cleaned bones "
    "(primary.ply, secondary.ply), the closed layer, its base and top (PLY), the exact arrays "
    "(cartilage.npz), the parameters used (params.toml) and the measures and checks "
    "(measures.json). Mesh it with 'cargen-fe mesh OUTDIR -o MESH_DIR'.")
_SI = next(g for g in GAP_LAYERS.values() if g.in_joint_model)
BONES_HELP = ("the bones: PRIMARY SECONDARY, where the primary is the "
              + " or the ".join(f"{g.primary_label} ({g.name})" for g in GAP_LAYERS.values())
              + " and the secondary the "
              + " or the ".join(f"{g.secondary_label} ({g.name})" for g in GAP_LAYERS.values())
              + f"; for the {_SI.name} joints of both sides give both primary bones before the "
                f"{_SI.secondary}: LEFT RIGHT {_SI.secondary.upper()}")


#: The options: flags and argparse keywords.
OPTIONS: list[tuple[tuple[str, ...], dict]] = [
    (("-o", "--output"), {"type": Path, "required": True, "metavar": "OUTDIR",
                          "help": "folder to write into (created if missing)"}),
    (("--layer",), {"choices": list(GAP_LAYERS), "required": True,
                    "help": "which gap layer (its parameter defaults and names)"}),
    (("--picture",), {"action": "store_true", "help": "also render cartilage.png (the layer "
                                                      "on the primary, by thickness)"}),
    (("--params",), {"metavar": "FILE", "type": Path,
                     "help": "TOML file with a [sacroiliac] and/or [pubic] table; missing "
                             "values keep the defaults (docs: tutorials/gap-layers)"}),
    (("--set",), {"metavar": "KEY=VALUE", "action": "append", "default": [],
                  "help": "override one parameter of the layer, e.g. --set delta=5 or --set "
                          "sacroiliac.delta=5 (repeatable; applied after --params)"}),
]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("gap", help=HELP, description=DESCRIPTION)
    p.add_argument("bone_files", type=Path, nargs="+", metavar="BONE", help=BONES_HELP)
    for flags, kwargs in OPTIONS:
        p.add_argument(*flags, **kwargs)
    add_units_flag(p)
    add_output_flags(p)
    return p


def run(args: argparse.Namespace) -> int:
    """Generate, check, write; print the measures and the checks."""
    from ..stages import GapOptions, gap_stage

    # a bare KEY=VALUE is a key of the chosen layer
    args.set = [s if "." in s.split("=", 1)[0] else f"{args.layer}.{s}" for s in args.set]
    sides = _sides(args)
    gap = options_from_args(args).cartilage.gap_params
    opt = GapOptions(args.layer, gap, args.units, args.picture)
    summaries, texts = [], []
    for primary, secondary, outdir in sides:
        out = gap_stage(primary, secondary, outdir, opt, progress=lambda s: say(args, s))
        summaries.append({"output": str(outdir), "files": [str(p) for p in out.written],
                          **out.summary})
        res = out.value.gap[args.layer]
        ch = res.checks
        texts.append(
            (f"{primary.name} - {secondary.name}:\n" if len(sides) > 1 else "")
            + res.measures.table() + "\n"
            f"checks: closed, manifold, {ch.self_intersections} self-intersections, "
            f"{ch.primary_crossings} + {ch.secondary_crossings} bone crossings, top on the "
            f"secondary within {ch.top_distance_max:.1e} mm; top faces dip into the "
            f"secondary by at most {ch.top_sag_max:.3f} mm (mean {ch.top_sag_mean:.4f}: "
            f"chord sag of its faceted surface); wall angles >= {ch.wall_min_angle:.1f} deg\n"
            f"wrote {len(out.written)} files to {outdir}/")
    emit(args, summaries[0] if len(sides) == 1 else {"sides": summaries}, "\n\n".join(texts))
    return 0


def _sides(args: argparse.Namespace) -> list[tuple[Path, Path, Path]]:
    """(primary, secondary, output folder) of each layer the bones given ask for."""
    bones: list[Path] = args.bone_files
    if len(bones) == 2:
        return [(bones[0], bones[1], args.output)]
    if len(bones) == 3 and args.layer == "sacroiliac":
        left, right, sacrum = bones
        if left.stem == right.stem:
            raise InputError(f"{left} and {right}: the two hemipelves need different file "
                             "names (each side's folder is named after its file)")
        return [(left, sacrum, args.output / left.stem),
                (right, sacrum, args.output / right.stem)]
    want = ("PRIMARY SECONDARY, or LEFT RIGHT SACRUM for both sacroiliac joints"
            if args.layer == "sacroiliac" else "LEFT RIGHT (the two hemipelves)")
    raise InputError(f"gap --layer {args.layer}: got {len(bones)} bone files; give {want}")
