"""``cargen-fe feb MESH_DIR -o model.feb``: write the FEBio 4.0 model of a meshed hip."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError, ValidationError
from ._common import add_output_flags, emit, say

HELP = "write the FEBio 4.0 model (.feb) of a meshed hip"
EXIT_FAILED = 1


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "feb", help=HELP, description=HELP + ". Reads the four parts written by the meshing "
        "stage, runs the pre-solve checks (inverted elements, surface orientation, initial "
        "cartilage penetration, displacement against cartilage thickness), writes the model "
        "(validated against the schema and FEBio's parser rules) and the scenario used "
        "(<model>.scenario.toml beside it).")
    p.add_argument("mesh_dir", type=Path, metavar="MESH_DIR",
                   help="folder written by the meshing stage (cargen-fe mesh)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="FEB",
                   help="the .feb file to write; its name also prefixes the logfiles")
    add_scenario_flags(p)
    p.add_argument("--force", action="store_true",
                   help="write the model even when a pre-solve check finds an error")
    add_output_flags(p)
    return p


def add_scenario_flags(p: argparse.ArgumentParser) -> None:
    """The scenario options shared by ``feb``, ``run`` and ``demo``."""
    p.add_argument("--scenario", type=Path, metavar="FILE",
                   help="scenario TOML; missing values keep the hip-stance defaults")
    p.add_argument("--displacement", type=float, metavar="MM",
                   help="pelvis displacement toward the femur in mm (default 1)")
    p.add_argument("--direction", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="direction of the pelvis displacement (default 0 0 -1)")
    p.add_argument("--material", choices=["neo-hookean", "isotropic-elastic"],
                   help="material model of bone and cartilage (default neo-hookean)")
    p.add_argument("--tied", choices=["tied-elastic", "tied-facet-on-facet"],
                   help="bone-cartilage contact (default tied-elastic)")
    p.add_argument("--sliding", choices=["sliding-elastic", "sliding-facet-on-facet"],
                   help="cartilage-cartilage contact (default sliding-elastic)")


def overrides_from_args(args: argparse.Namespace) -> dict:
    """Scenario overrides (``TABLE.KEY`` -> value) from the command-line flags."""
    over: dict = {}
    if args.displacement is not None:
        over["load.displacement"] = args.displacement
    if args.direction is not None:
        over["load.direction"] = list(args.direction)
    if args.material is not None:
        over["materials.model"] = args.material
    if args.tied is not None:
        over["tied.type"] = args.tied
    if args.sliding is not None:
        over["sliding.type"] = args.sliding
    return over


def run(args: argparse.Namespace) -> int:
    from ..febio.presolve import presolve_checks
    from ..febio.scenario import apply_overrides, load_scenario, write_scenario
    from ..febio.writer import write_feb

    try:
        from ..meshing.store import read_parts
    except ImportError as exc:  # the meshing stage's reader is another module
        raise InputError("cannot read MESH_DIR: the meshing stage's reader "
                         f"(cargen_fe.meshing.store.read_parts) is not available: {exc}") from exc

    scenario = load_scenario(args.scenario)
    over = overrides_from_args(args)
    if over:
        scenario = apply_overrides(scenario, over)
    say(args, f"reading the meshed parts from {args.mesh_dir} ...")
    parts = read_parts(args.mesh_dir)
    findings = presolve_checks(parts, scenario)
    errors = [f for f in findings if f.severity == "error"]
    for f in errors:
        say(args, f"pre-solve check: {f}")
    summary: dict = {"feb": None, "findings": [str(f) for f in findings]}
    if errors and not args.force:
        summary["error"] = f"{len(errors)} pre-solve check(s) failed; nothing written"
        emit(args, summary, f"not written: {len(errors)} pre-solve check(s) failed (see "
             "above); fix the mesh or pass --force")
        return EXIT_FAILED
    try:
        res = write_feb(parts, scenario, args.output)
    except ValidationError as exc:
        summary["error"] = str(exc)
        emit(args, summary, f"not written: {exc}")
        return EXIT_FAILED
    sc_path = write_scenario(scenario, res.path.with_name(f"{res.model}.scenario.toml"))
    summary.update({
        "feb": str(res.path), "scenario": str(sc_path), "nodes": res.n_nodes,
        "elements": res.n_elements, "sliding_primary": res.sliding_primary,
        "sliding_secondary": res.sliding_secondary, "logfiles": res.logfiles,
        "warnings": [str(w) for w in res.warnings], "seconds": round(res.seconds, 3)})
    lines = [
        f"wrote {res.path} ({res.n_nodes:,} nodes, {res.n_elements:,} elements, "
        f"{len(parts)} domains) in {res.seconds:.2f} s",
        f"wrote {sc_path} (the scenario used: {scenario.materials.model}, "
        f"{scenario.tied.type} + {scenario.sliding.type}, {scenario.load.displacement:g} mm "
        f"along {tuple(round(c, 4) for c in scenario.load.unit_direction)})",
        f"sliding contact: primary {res.sliding_primary}, secondary {res.sliding_secondary}",
        f"FEBio will write beside it: {res.model}.log, {res.model}.xplt, "
        + ", ".join(res.logfiles.values()),
    ]
    n_warn = sum(f.severity == "warning" for f in findings) + len(res.warnings)
    if n_warn:
        lines.append(f"{n_warn} warning(s): " + "; ".join(
            [f.message for f in findings if f.severity == "warning"]
            + [w.message for w in res.warnings]))
    if errors:
        lines.append(f"written despite {len(errors)} pre-solve error(s) (--force)")
    emit(args, summary, "\n".join(lines))
    return EXIT_FAILED if errors else 0
