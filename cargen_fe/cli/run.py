"""``cargen-fe run FEMUR PELVIS -o OUTDIR``: the whole pipeline."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import (
    add_bone_mesh_flag,
    add_output_flags,
    add_param_flags,
    add_scenario_flags,
    emit,
    gap_params_from_args,
    params_from_args,
    say,
    scenario_from_args,
)
from ._progress import solve_display

HELP = ("run the whole pipeline: bones, cartilage, meshes, quality gate, .feb (and "
        "--solve)")
BOTH = ("params", "scenario", "gap")


def add_pipeline_flags(p: argparse.ArgumentParser) -> None:
    add_scenario_flags(p)
    add_bone_mesh_flag(p)
    p.add_argument("--backend", choices=["tetgen", "ftetwild"], default="tetgen",
                   help="bone mesher (default tetgen: fast, keeps the bone surface exactly)")
    p.add_argument("--layers", type=int, default=3,
                   help="element layers through the cartilage (default 3)")
    p.add_argument("--cartilage-cell", choices=["penta6", "tet4"], default="penta6",
                   help="cartilage element type (default penta6 wedges)")
    p.add_argument("--solve", action="store_true",
                   help="solve with FEBio when found and summarise the results")
    p.add_argument("--febio", metavar="PATH",
                   help="FEBio executable (else $FEBIO_PATH, else febio4 on PATH)")
    p.add_argument("--timeout", type=float, metavar="S", help="FEBio time limit in seconds")
    p.add_argument("--force", action="store_true",
                   help="redo every stage even when its inputs are unchanged")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("run", help=HELP, description=HELP + ". Each stage writes its own "
                       "subfolder (0_bones, 1_cartilage, 2_mesh, 3_feb, 4_solve) with "
                       "provenance.json; a rerun skips unchanged stages.")
    p.add_argument("femur", type=Path, help="femur surface file")
    p.add_argument("pelvis", type=Path, help="pelvis surface file")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR")
    p.add_argument("--sacrum", type=Path, metavar="SACRUM",
                   help="also the sacrum: the sacroiliac layer (pelvis to sacrum) and the sacrum "
                        "are generated, meshed and tied into the model, and the sacrum is "
                        "driven instead of the pelvis (README: 'The model with the sacrum'); "
                        "its parameters are the [sacroiliac] table / sacroiliac.KEY")
    add_param_flags(p, scenario=True)
    add_pipeline_flags(p)
    add_output_flags(p)
    return p


def options_from_args(args: argparse.Namespace):
    from ..meshing.hip import HipMeshOptions
    from ..pipeline import PipelineOptions
    from ..stages import CartilageOptions, SolveOptions

    return PipelineOptions(
        cartilage=CartilageOptions(params_from_args(args, BOTH), args.units,
                                   gap_params=gap_params_from_args(args, BOTH)),
        mesh=HipMeshOptions(backend=args.backend, layers=args.layers,
                            cell_type=args.cartilage_cell),
        scenario=scenario_from_args(args, BOTH), solve=args.solve,
        solver=SolveOptions(febio=args.febio, timeout=args.timeout), force=args.force)


def summary_table(result) -> str:
    """One table at the end: cartilage measures, meshes and quality, and results."""
    lines = []
    st = result.stages
    if "bones" in st:
        bm = st["bones"].summary.get("bone_mesh", {})
        graded = [f"{k} {b['faces_in']} -> {b['faces_out']} faces (Hausdorff "
                  f"{b['hausdorff']:.2f} mm, mean {b['mean_distance']:.3f} mm)"
                  for k, b in bm.items() if isinstance(b, dict)]
        if graded:
            lines.append("graded bones: " + "; ".join(graded))
    if "cartilage" in st:
        m = st["cartilage"].summary
        lines.append(f"{'cartilage':<12}{'area mm^2':>10}{'mean mm':>9}{'max mm':>8}")
        for k in ("femoral", "acetabular"):
            c = m[k]
            lines.append(f"{k:<12}{c['coverage_area']:>10.0f}{c['mean_thickness']:>9.2f}"
                         f"{c['max_thickness']:>8.2f}")
        if "sacroiliac" in m:
            si = m["sacroiliac"]
            lines.append(f"{'sacroiliac':<12}{si['area_primary']:>10.0f}"
                         f"{si['mean_thickness']:>9.2f}{si['max_thickness']:>8.2f}")
        lines.append(f"contact area {m['contact_area']:.0f} mm^2, min bone gap "
                     f"{m['min_bone_distance']:.2f} mm")
    if "mesh" in st:
        lines.append("")
        lines.append(f"{'part':<13}{'elements':>10}{'min dihedral':>14}{'max dihedral':>14}"
                     f"{'min sc.Jac':>12}{'quality':>9}")
        for name, q in st["mesh"].summary.get("quality", {}).items():
            lines.append(f"{name:<13}{q['cells']:>10}{q['min_dihedral']:>14.1f}"
                         f"{q['max_dihedral']:>14.1f}{q['min_scaled_jacobian']:>12.2f}"
                         f"{'pass' if q['passed'] else 'FAIL':>9}")
    if "feb" in st:
        f = st["feb"].summary
        lines.append("")
        lines.append(f"model {f['feb']}: {f['nodes']} nodes, {f['elements']} elements")
    if "solve" in st:
        s = st["solve"].summary
        lines.append("")
        lines.append(s.get("table", f"FEBio: {s.get('status')}"))
    for n in result.notes:
        lines.append(n)
    return "\n".join(lines)


def exit_code(result) -> int:
    """0, or 1 when the solve ended abnormally."""
    solve = result.stages.get("solve")
    if solve is not None and solve.summary.get("status") not in (None, "normal"):
        return 1
    return 0


def solve_progress(args: argparse.Namespace):
    """The solve display of ``run``/``demo``: a bar on a terminal, JSON lines with
    ``--json``; None for the pipeline's own ``[solve]`` lines (or ``--quiet``)."""
    display = solve_display(args, prefix="[solve] ")
    return display if display is not None and display.mode != "lines" else None


def run(args: argparse.Namespace) -> int:
    from ..pipeline import run_pipeline

    display = solve_progress(args)
    try:
        result = run_pipeline(args.femur, args.pelvis, args.output, options_from_args(args),
                              progress=lambda s: say(args, s), sacrum=args.sacrum,
                              solve_progress=display)
    finally:
        if display is not None:
            display.close()
    emit(args, result.to_dict(), summary_table(result))
    return exit_code(result)
