"""The stages joined: bones -> cartilage -> volumetric meshes -> quality gate -> .feb ->
(solve -> report), each in its own folder with a provenance record.

A stage whose inputs (file hashes), configuration and tool versions are unchanged since its
last successful run is skipped (``force=True`` redoes it). A stage that fails raises
:class:`~cargen_fe.errors.PipelineError` naming the stage, and leaves the outputs of the
stages before it intact.

Examples
--------
>>> from cargen_fe.pipeline import PipelineOptions, run_pipeline   # doctest: +SKIP
>>> result = run_pipeline("femur.stl", "pelvis.stl", "out", PipelineOptions())  # doctest: +SKIP
>>> result.stages["cartilage"].summary["femoral"]["coverage_area"]  # doctest: +SKIP
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .cartilage.params import HipParams
from .errors import CargenError, PipelineError
from .provenance import Provenance, file_hash, tool_versions

__all__ = ["PipelineOptions", "StageResult", "PipelineResult", "run_pipeline", "STAGES"]

log = logging.getLogger(__name__)

#: Stage names and their folders, in order.
STAGES = {"cartilage": "1_cartilage", "mesh": "2_mesh", "feb": "3_feb", "solve": "4_solve"}

#: What to try when a stage fails.
HINTS = {
    "cartilage": "check the bone files and their units; see measures.json of a good run, and "
                 "the README's Parameters section",
    "mesh": "--backend ftetwild, or check the cartilage surfaces in 1_cartilage/",
    "feb": "run 'cargen-fe check 3_feb/model.feb' for the list of problems",
    "solve": "open 4_solve/model.log; a smaller --displacement or the other material model",
}


@dataclass(frozen=True)
class PipelineOptions:
    """Choices for a pipeline run.

    Attributes
    ----------
    params : HipParams
        Cartilage parameters.
    units : str
        Units of the bone files (``auto``, ``mm``, ``cm``, ``m``).
    backend : str
        Bone mesher: ``tetgen`` or ``ftetwild``.
    layers : int
        Element layers through the cartilage.
    cartilage_cell : str
        ``penta6`` (wedges) or ``tet4``.
    scenario : Path or None
        Scenario TOML (default: hip stance).
    scenario_overrides : dict
        Values applied on top of the scenario (CLI flags).
    solve : bool
        Run FEBio (when found) and summarise.
    febio : str or None
        FEBio executable.
    timeout : float or None
        FEBio time limit (s).
    force : bool
        Redo every stage even if unchanged.
    """

    params: HipParams = field(default_factory=HipParams)
    units: str = "auto"
    backend: str = "tetgen"
    layers: int = 3
    cartilage_cell: str = "penta6"
    scenario: Path | None = None
    scenario_overrides: dict[str, Any] = field(default_factory=dict)
    solve: bool = False
    febio: str | None = None
    timeout: float | None = None
    force: bool = False


@dataclass
class StageResult:
    name: str
    status: str  # "ran", "skipped", "not run"
    folder: Path
    seconds: float = 0.0
    summary: dict[str, Any] = field(default_factory=dict)
    outputs: list[str] = field(default_factory=list)


@dataclass
class PipelineResult:
    outdir: Path
    stages: dict[str, StageResult] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"outdir": str(self.outdir), "notes": self.notes,
                "stages": {k: {"status": v.status, "folder": str(v.folder),
                               "seconds": round(v.seconds, 3), "summary": v.summary,
                               "outputs": v.outputs} for k, v in self.stages.items()}}


Progress = Callable[[str], None]


def _run_stage(name: str, outdir: Path, inputs: list[Path], config: dict[str, Any],
               func: Callable[[Path], tuple[list[Path], dict[str, Any]]], force: bool,
               progress: Progress) -> StageResult:
    folder = outdir / STAGES[name]
    hashes = {str(p): file_hash(p) for p in inputs}
    versions = tool_versions()
    fp = Provenance.fingerprint_of(name, hashes, config, versions)
    old = Provenance.read(folder)
    if (not force and old is not None and old.fingerprint == fp
            and all((folder / o).exists() for o in old.outputs)):
        progress(f"[{name}] unchanged since {old.finished}: skipped (use --force to redo)")
        return StageResult(name, "skipped", folder, 0.0, old.summary, old.outputs)
    progress(f"[{name}] running ...")
    folder.mkdir(parents=True, exist_ok=True)
    stale = folder / "provenance.json"
    if stale.exists():
        stale.unlink()  # a half-redone stage must not look finished
    t0 = time.perf_counter()
    try:
        outputs, summary = func(folder)
    except CargenError as exc:
        raise PipelineError(name, str(exc), HINTS.get(name, ""), exc.exit_code) from exc
    seconds = time.perf_counter() - t0
    rel = [str(Path(o).resolve().relative_to(folder.resolve())) for o in outputs]
    Provenance(name, fp, hashes, config, versions, rel, summary, seconds,
               Provenance.now()).write(folder)
    progress(f"[{name}] done in {seconds:.1f} s -> {folder}/")
    return StageResult(name, "ran", folder, seconds, summary, rel)


def _params_config(params: HipParams) -> dict[str, Any]:
    from .cartilage.params import params_to_toml

    return {"params_toml": params_to_toml(params)}


def run_pipeline(femur: str | Path, pelvis: str | Path, outdir: str | Path,
                 options: PipelineOptions | None = None, *,
                 progress: Progress | None = None,
                 stop_after: str | None = None) -> PipelineResult:
    """Run the pipeline; see the module docstring.

    Parameters
    ----------
    femur, pelvis : path-like
        Bone surface files.
    outdir : path-like
        Output folder; each stage writes a subfolder (``1_cartilage``, ``2_mesh``, ...).
    options : PipelineOptions, optional
    progress : callable, optional
        Receives one line per event.
    stop_after : str, optional
        Last stage to run.

    Returns
    -------
    PipelineResult

    Raises
    ------
    PipelineError
        Naming the failed stage; earlier stages' outputs are kept.
    """
    opt = options or PipelineOptions()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda s: log.info(s))
    res = PipelineResult(outdir)
    femur, pelvis = Path(femur), Path(pelvis)

    # ------------------------------------------------------------------ cartilage
    def cartilage(folder: Path):
        from .cli.cartilage import run_cartilage_stage

        hip, written = run_cartilage_stage(femur, pelvis, folder, opt.params, opt.units)
        return written, hip.measures_dict()

    for p in (femur, pelvis):
        if not p.is_file():
            raise PipelineError("cartilage", f"{p}: file not found", "check the path")
    res.stages["cartilage"] = _run_stage(
        "cartilage", outdir, [femur, pelvis],
        {**_params_config(opt.params), "units": opt.units}, cartilage, opt.force, say)
    if stop_after == "cartilage":
        return res
    cart_dir = outdir / STAGES["cartilage"]

    # ------------------------------------------------------------------ mesh + quality gate
    def mesh(folder: Path):
        from .meshing.hip import mesh_hip_stage

        return mesh_hip_stage(cart_dir, folder, backend=opt.backend, layers=opt.layers,
                              cell_type=opt.cartilage_cell, progress=say)

    res.stages["mesh"] = _run_stage(
        "mesh", outdir, [cart_dir / "cartilage.npz"],
        {"backend": opt.backend, "layers": opt.layers, "cell": opt.cartilage_cell}, mesh,
        opt.force, say)
    if stop_after == "mesh":
        return res
    mesh_dir = outdir / STAGES["mesh"]

    # ------------------------------------------------------------------ .feb
    def feb(folder: Path):
        from .febio.scenario import load_scenario
        from .febio.writer import write_feb
        from .meshing.store import read_parts

        scenario = load_scenario(opt.scenario)
        if opt.scenario_overrides:
            from .febio.scenario import apply_overrides

            scenario = apply_overrides(scenario, opt.scenario_overrides)
        from .errors import ValidationError
        from .febio.presolve import presolve_checks

        parts = read_parts(mesh_dir)
        findings = presolve_checks(parts, scenario)
        errors = [f for f in findings if f.severity == "error"]
        if errors:
            raise ValidationError(f"{len(errors)} pre-solve check(s) failed: "
                                  + "; ".join(str(e) for e in errors[:5]))
        w = write_feb(parts, scenario, folder / "model.feb")
        from .febio.scenario import write_scenario

        sc = write_scenario(scenario, folder / "scenario.toml")
        summary = {"feb": str(w.path), "nodes": w.n_nodes, "elements": w.n_elements,
                   "sliding_primary": w.sliding_primary,
                   "sliding_secondary": w.sliding_secondary,
                   "warnings": [str(p) for p in w.warnings]
                   + [str(f) for f in findings if f.severity == "warning"]}
        return [w.path, sc], summary

    feb_inputs = sorted(mesh_dir.glob("*.npz")) + ([opt.scenario] if opt.scenario else [])
    res.stages["feb"] = _run_stage(
        "feb", outdir, feb_inputs, {"overrides": opt.scenario_overrides}, feb, opt.force, say)
    if stop_after == "feb" or not opt.solve:
        return res
    feb_path = outdir / STAGES["feb"] / "model.feb"

    # ------------------------------------------------------------------ solve + report
    from .febio.runner import febio_version, find_febio

    try:
        exe = find_febio(opt.febio)
    except CargenError as exc:
        res.notes.append(f"not solved: {exc}")
        say(f"[solve] skipped: {exc}")
        return res

    def solve(folder: Path):
        from .results.report import solve_and_report

        return solve_and_report(feb_path, folder, febio=str(exe), timeout=opt.timeout,
                                progress=say)

    res.stages["solve"] = _run_stage(
        "solve", outdir, [feb_path], {"febio": febio_version(str(exe)) or str(exe),
                                      "timeout": opt.timeout}, solve, opt.force, say)
    return res
