"""``cargen-fe bones FEMUR PELVIS -o OUTDIR``: the bones of the model, adapted to the joint."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import (
    add_bone_mesh_flag,
    add_hip_inputs,
    add_output_flags,
    add_param_flags,
    emit,
    params_from_args,
    say,
)

HELP = "clean the bone surfaces and adapt them to the joint (the first stage of run)"
DESCRIPTION = """Writes femur.ply, pelvis.ply (and sacrum.ply) in mm: graded, each bone is
remeshed to bone_mesh.joint_size in the joint, growing to bone_mesh.far_size away from it; with
--bone-mesh full it is cleaned and every triangle kept. bones.json records the cleaning, the
faces before and after and the distance to the segmented bone. Give its files to 'cargen-fe
cartilage'."""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("bones", help=HELP, description=f"{HELP}. {DESCRIPTION}")
    add_hip_inputs(p)
    p.add_argument("--sacrum", type=Path, metavar="SACRUM",
                   help="also the sacrum (the pelvis is then graded to the sacroiliac joint "
                        "too)")
    add_param_flags(p)
    add_bone_mesh_flag(p)
    add_output_flags(p)
    return p


def run(args: argparse.Namespace) -> int:
    from ..stages import BonesOptions, bones_stage

    params = params_from_args(args)
    out = bones_stage(args.femur, args.pelvis, args.output,
                      BonesOptions(params.bone_mesh, args.units),
                      progress=lambda s: say(args, s), sacrum=args.sacrum)
    summary = {"output": str(args.output), "files": [str(p) for p in out.written],
               **out.summary}
    lines = [f"bones ({out.summary['bone_mesh']['mode']}):"]
    for key, faces in out.summary["faces"].items():
        rep = out.value.reports.get(key)
        lines.append(f"  {rep.summary()}" if rep is not None else f"  {key}: {faces} faces")
    lines.append(f"wrote {len(out.written)} files to {args.output}/")
    emit(args, summary, "\n".join(lines))
    return 0
