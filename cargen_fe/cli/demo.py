"""``cargen-fe demo [OUTDIR]``: the whole pipeline on the built-in phantom hip (or, with
``--joint shoulder``, the phantom shoulder)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..joints import JOINTS, get_joint
from ..phantom import PHANTOM_NOTES
from ._common import add_output_flags, emit, say
from .run import add_pipeline_flags, exit_code, summary_table

HELP = "run the whole pipeline on the built-in synthetic hip phantom"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("demo", help=HELP, description=HELP + " (generated in code: "
                       f"{PHANTOM_NOTES['hip']}). Solves when FEBio is found; otherwise says "
                       "where the .feb is.")
    p.add_argument("output", nargs="?", type=Path, default=Path("cargen-demo"),
                   metavar="OUTDIR", help="output folder (default ./cargen-demo)")
    p.add_argument("--edge", type=float, default=2.5,
                   help="phantom triangle edge length in mm (default 2.5)")
    p.add_argument("--joint", choices=list(JOINTS), default="hip",
                   help="the joint's phantom (default hip): "
                        + "; ".join(f"{k}: {v}" for k, v in PHANTOM_NOTES.items()))
    si = get_joint("hip").with_layer("sacrum")
    assert si is not None
    p.add_argument("--gap-layers", action="store_true",
                   help=f"also the gap layers: a phantom {si.secondary} over the {si.primary} "
                        f"(2 mm gap; the {si.name} layer and the {si.secondary} go into the "
                        f"model, the {si.secondary} is driven) and a pubic-symphysis phantom "
                        "(two curved plates 3 mm apart: layer, mesh and model in "
                        "OUTDIR/pubic/)")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   help="override one parameter or scenario value, e.g. --set "
                        f"{get_joint('hip').head.cartilage}.delta=4.5 or --set "
                        "load.displacement=0.5 (repeatable)")
    add_pipeline_flags(p)
    add_output_flags(p)
    p.set_defaults(solve=None)
    return p


def _write_if_changed(path: Path, surface) -> Path:
    """Keep an identical earlier file (meshio stamps the time into PLY headers, and a new
    file would make the pipeline redo every stage)."""
    import numpy as np

    from ..errors import InputError
    from ..io import read_raw_surface, write_surface

    if path.exists():
        try:
            pts, faces = read_raw_surface(path)
            if np.array_equal(pts, surface.points) and np.array_equal(faces, surface.faces):
                return path
        except InputError:
            pass
    return write_surface(path, surface)


def run(args: argparse.Namespace) -> int:
    from ..errors import CargenError, InputError
    from ..febio.runner import find_febio
    from ..phantom import joint_phantom, sacrum_phantom
    from ..pipeline import PipelineOptions, run_pipeline
    from .run import pipeline_options, solve_progress

    out: Path = args.output
    inp = out / "input"
    joint = get_joint(args.joint)
    if args.gap_layers and joint.with_layer("sacrum") is None:
        raise InputError(f"--gap-layers belongs with the hip (the {joint.name} has none)")
    made = joint_phantom(joint.name, args.edge)
    bones = {k: _write_if_changed(inp / f"phantom_{k}.ply", s) for k, s in made.items()}
    say(args, f"phantom {joint.name} written to {inp}/ ("
              + " + ".join(str(s.n_faces) for s in made.values()) + " triangles)")
    if args.gap_layers:
        bones["sacrum"] = _write_if_changed(inp / "phantom_sacrum.ply",
                                            sacrum_phantom(args.edge))
    args.params = None
    args.units = "mm"
    # the phantom's resolution is the demo's joint size (a later --set overrides it)
    args.set = [f"bone_mesh.joint_size={args.edge:g}",
                f"bone_mesh.far_size={max(6.0, args.edge):g}", *args.set]
    try:
        find_febio(args.febio)
        have_febio = True
    except CargenError:
        have_febio = False
    args.solve = have_febio if not args.solve else True
    opts: PipelineOptions = pipeline_options(args)
    display = solve_progress(args)
    try:
        result = run_pipeline(bones, out, opts, progress=lambda s: say(args, s),
                              solve_progress=display)
    finally:
        if display is not None:
            display.close()
    text = summary_table(result)
    if args.gap_layers:
        text += "\n" + _pubic_demo(args, out / "pubic", opts)
    if not have_febio and "feb" in result.stages:
        text += (f"\nFEBio not found, so the model was not solved. The model is "
                 f"{out / '3_feb' / 'model.feb'}; get FEBio 4 (free, febio.org, or build it "
                 "from github.com/febiosoftware/FEBio), then set FEBIO_PATH or pass --febio "
                 "PATH, and rerun this command.")
    emit(args, result.to_dict(), text)
    return exit_code(result)


def _pubic_demo(args: argparse.Namespace, out: Path, opts) -> str:
    """The pubic-symphysis phantom: gap layer, its three-part mesh and model (not solved)."""
    from ..phantom import gap_phantom
    from ..stages import GapOptions, feb_stage, gap_stage, mesh_stage

    gp = gap_phantom(args.edge, gap=3.0)
    left = _write_if_changed(out / "input" / "phantom_left.ply", gp.primary)
    right = _write_if_changed(out / "input" / "phantom_right.ply", gp.secondary)
    g = gap_stage(left, right, out / "1_cartilage",
                  GapOptions("pubic", opts.cartilage.gap_params, "mm"),
                  progress=lambda s: say(args, s))
    m = mesh_stage(out / "1_cartilage", out / "2_mesh", opts.mesh,
                   progress=lambda s: say(args, s))
    f = feb_stage(out / "2_mesh", out / "3_feb" / "model.feb", opts.scenario)
    me = g.value.gap["pubic"].measures
    trim = opts.cartilage.gap_params.pubic.trim_width
    return (f"pubic phantom (plates {gp.gap:g} mm apart): layer {me.area_primary:.0f} mm^2 "
            f"(the cap is {gp.area_primary:.0f} before the {trim:g} mm rim trim), thickness "
            f"{me.mean_thickness:.3f} mm; mesh "
            + ", ".join(f"{k} {v['cells']}" for k, v in m.summary["quality"].items())
            + f"; model {f.summary['feb']}")
