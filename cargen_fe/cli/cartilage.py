"""``cargen-fe cartilage FEMUR PELVIS -o OUTDIR``: generate hip cartilage surfaces."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..cartilage.generate import HipCartilage
from ._common import add_output_flags, add_param_flags, emit, params_from_args, say

HELP = "generate femoral and acetabular cartilage from femur and pelvis surfaces"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "cartilage", help=HELP, description=HELP + ". Writes the cleaned bones, the closed "
        "cartilage surfaces, their bone-side and articulating surfaces (PLY), the exact arrays "
        "(cartilage.npz), the parameters used (params.toml) and the measures (measures.json).")
    p.add_argument("femur", type=Path, help="femur surface (STL, OBJ, PLY, OFF, VTK, VTU, ...)")
    p.add_argument("pelvis", type=Path, help="pelvis (hemipelvis) surface")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR",
                   help="folder to write into (created if missing)")
    add_param_flags(p)
    p.add_argument("--picture", action="store_true",
                   help="also render cartilage.png (bones with cartilage thickness)")
    add_output_flags(p)
    return p


def run_cartilage_stage(femur_path: Path, pelvis_path: Path, outdir: Path, params, units: str,
                        args: argparse.Namespace | None = None) -> tuple[HipCartilage, list[Path]]:
    """Read, clean, generate and write; returns (HipCartilage, written paths)."""
    from ..cartilage.generate import generate_hip_cartilage
    from ..cartilage.store import write_cartilage_dir
    from ..io import read_surface

    t0 = time.perf_counter()
    if args is not None:
        say(args, f"reading {femur_path} and {pelvis_path} ...")
    femur, rep_f = read_surface(femur_path, units)
    pelvis, rep_p = read_surface(pelvis_path, units)
    t_read = time.perf_counter() - t0
    if args is not None:
        say(args, f"  femur {femur.n_faces} faces, pelvis {pelvis.n_faces} faces "
                  f"({t_read:.2f} s); generating cartilage ...")
    hip = generate_hip_cartilage(femur, pelvis, params)
    hip.timings["read and clean"] = t_read
    written = write_cartilage_dir(outdir, hip, extra={
        "inputs": {"femur": str(femur_path), "pelvis": str(pelvis_path)},
        "cleaning": {"femur": rep_f.to_dict(), "pelvis": rep_p.to_dict()}})
    return hip, written


def run(args: argparse.Namespace) -> int:
    params = params_from_args(args)
    hip, written = run_cartilage_stage(args.femur, args.pelvis, args.output, params,
                                       args.units, args)
    if args.picture:
        from ..cartilage.picture import cartilage_picture

        written.append(cartilage_picture(hip, args.output / "cartilage.png"))
    summary = {"output": str(args.output), "files": [str(p) for p in written],
               **hip.measures_dict()}
    text = hip.table() + f"\nwrote {len(written)} files to {args.output}/"
    emit(args, summary, text)
    return 0
