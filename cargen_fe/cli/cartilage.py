"""``cargen-fe cartilage HEAD_BONE SOCKET_BONE -o OUTDIR [--joint J]``: generate the joint's
cartilage surfaces."""

from __future__ import annotations

import argparse
from dataclasses import replace

from ..joints import JOINTS
from . import _common as common

HELP = "generate the joint's cartilage from its two bone surfaces"
_CARTILAGES = "; ".join(f"{j.head.cartilage} and {j.socket.cartilage} for the {j.name}"
                       for j in JOINTS.values())
DESCRIPTION = f"""(used as given: 'cargen-fe bones' first adapts them to the joint, as run
does). Writes the cleaned bones, the closed cartilage surfaces ({_CARTILAGES}), their
bone-side and articulating surfaces (PLY), the exact arrays (cartilage.npz), the parameters
used (params.toml) and the measures (measures.json)."""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("cartilage", help=HELP, description=f"{HELP} {DESCRIPTION}")
    common.add_bones_command(p)
    p.add_argument("--picture", action="store_true",
                   help="also render cartilage.png (bones with cartilage thickness)")
    return p


def run(args: argparse.Namespace) -> int:
    from ..stages import cartilage_stage

    opt = common.options_from_args(args)
    out = cartilage_stage(common.bone_files_of(args), args.output,
                          replace(opt.cartilage, picture=args.picture),
                          progress=lambda s: common.say(args, s))
    summary = {"output": str(args.output), "files": [str(p) for p in out.written],
               **out.summary}
    text = out.value.table() + f"\nwrote {len(out.written)} files to {args.output}/"
    common.emit(args, summary, text)
    return 0
