"""``cargen-fe bones HEAD_BONE SOCKET_BONE -o OUTDIR [--joint J]``: the bones of the model,
adapted to the joint."""

from __future__ import annotations

import argparse

from . import _common as common

HELP = "clean the bone surfaces and adapt them to the joint (the first stage of run)"
DESCRIPTION = f"""Writes the bones by the joint's names ({common.bone_names(suffix=".ply")})
in mm: graded, each bone is remeshed to bone_mesh.joint_size in the joint, growing to
bone_mesh.far_size away from it; with --bone-mesh full it is cleaned and every triangle kept.
bones.json records the cleaning, the faces before and after and the distance to the segmented
bone. Give its files to 'cargen-fe cartilage'."""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("bones", help=HELP, description=f"{HELP}. {DESCRIPTION}")
    common.add_bones_command(p)
    common.add_bone_mesh_flag(p)
    return p


def run(args: argparse.Namespace) -> int:
    from ..stages import BonesOptions, bones_stage

    opt = common.options_from_args(args)
    out = bones_stage(common.bone_files_of(args), args.output,
                      BonesOptions(opt.joint, opt.bone_mesh, args.units),
                      progress=lambda s: common.say(args, s))
    summary = {"output": str(args.output), "files": [str(p) for p in out.written],
               **out.summary}
    lines = [f"bones ({out.summary['bone_mesh']['mode']}):"]
    for key, faces in out.summary["faces"].items():
        rep = out.value.adaptation.get(key)
        lines.append(f"  {rep.summary()}" if rep is not None else f"  {key}: {faces} faces")
    lines.append(f"wrote {len(out.written)} files to {args.output}/")
    common.emit(args, summary, "\n".join(lines))
    return 0
