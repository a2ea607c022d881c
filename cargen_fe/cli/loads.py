"""``cargen-fe loads``: the published load cases, their forces and their sources."""

from __future__ import annotations

import argparse

from ..joints import JOINTS
from ._common import add_output_flags, emit

HELP = "list the physiological load cases (in-vivo contact forces) with their sources"
DESCRIPTION = """Each case is the force on the joint's head, in % body weight or in N, in the
anatomical frame of the bone it names (x lateral, y anterior, z superior). 'cargen-fe run ...
--load CASE --body-mass KG' applies it by force, one FEBio step per case (the shoulder's model
has compression-444 by default). --load-cases FILE adds cases from a TOML file ([[case]]:
name, force_bw or force_n, source)."""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("loads", help=HELP, description=f"{HELP}. {DESCRIPTION}")
    p.add_argument("--joint", choices=list(JOINTS), default=None,
                   help="only this joint's cases (default: all)")
    p.add_argument("--load-cases", type=str, action="append", default=[], metavar="TOML",
                   dest="load_cases", help="also list the cases of this file")
    add_output_flags(p)
    return p


def run(args: argparse.Namespace) -> int:
    from ..loads.cases import load_cases, read_load_cases, references_for

    extra: tuple = ()
    for f in args.load_cases:
        extra = (*extra, *read_load_cases(f, args.joint or "hip"))
    cases = load_cases(args.joint, extra)
    lines = []
    for c in cases:
        lines.append(f"{c.name}  ({c.joint}: {c.activity})")
        lines.append(f"  force on the head {c.describe()}, in the "
                     f"{JOINTS[c.joint].side(c.frame).bone if c.joint in JOINTS else c.frame}"
                     " frame")
        lines.append(f"  magnitude: {c.magnitude_source}")
        lines.append(f"  direction: {c.direction_source}")
        if c.hip_angles is None and c.joint == "hip":
            lines.append("  posture: the joint angles of the instant are not in the data; "
                         f"the {JOINTS[c.joint].side(c.frame).bone} is applied as scanned")
        if c.note:
            lines.append(f"  note: {c.note}")
        for r in references_for(c.name):
            lines.append(f"  compare: {r.study}: {r.text} ({r.source})")
    if not cases:
        lines.append(f"no load cases for the {args.joint} yet")
    emit(args, {"cases": [c.to_dict() for c in cases]}, "\n".join(lines))
    return 0
