"""``cargen-fe cartilage FEMUR PELVIS -o OUTDIR``: generate hip cartilage surfaces."""

from __future__ import annotations

import argparse

from ._common import (
    add_hip_inputs,
    add_output_flags,
    add_param_flags,
    emit,
    params_from_args,
    say,
)

HELP = "generate femoral and acetabular cartilage from femur and pelvis surfaces"
DESCRIPTION = """(used as given: 'cargen-fe bones' first adapts them to the joint, as run does).
Writes the cleaned bones, the closed cartilage surfaces, their bone-side and articulating
surfaces (PLY), the exact arrays (cartilage.npz), the parameters used (params.toml) and the
measures (measures.json)."""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("cartilage", help=HELP, description=f"{HELP} {DESCRIPTION}")
    add_hip_inputs(p)
    add_param_flags(p)
    p.add_argument("--picture", action="store_true",
                   help="also render cartilage.png (bones with cartilage thickness)")
    add_output_flags(p)
    return p


def run(args: argparse.Namespace) -> int:
    from ..stages import CartilageOptions, cartilage_stage

    opt = CartilageOptions(params_from_args(args), args.units, args.picture)
    out = cartilage_stage(args.femur, args.pelvis, args.output, opt,
                          progress=lambda s: say(args, s))
    summary = {"output": str(args.output), "files": [str(p) for p in out.written],
               **out.summary}
    text = out.value.table() + f"\nwrote {len(out.written)} files to {args.output}/"
    emit(args, summary, text)
    return 0
