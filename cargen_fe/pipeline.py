"""The stages joined: bones (cleaned, adapted to the joint) -> cartilage -> volumetric
meshes -> quality gate -> .feb -> (solve -> report), each in its own folder with a
provenance record.

A stage whose inputs (file hashes), configuration and tool versions are unchanged since its
last successful run is skipped (``force=True`` redoes it). A stage that fails raises
:class:`~cargen_fe.errors.PipelineError` naming the stage, and leaves the outputs of the
stages before it intact.

Examples
--------
>>> from cargen_fe.pipeline import PipelineOptions, run_pipeline   # doctest: +SKIP
>>> result = run_pipeline(["head.stl", "socket.stl"], "out", PipelineOptions())  # doctest: +SKIP
>>> result.stages["cartilage"].value.head_measures.coverage_area  # doctest: +SKIP
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from . import stages
from ._atomic import remove_stale_temporaries
from .bones.params import BoneMeshParams
from .bones.store import bone_files
from .cartilage.params import (
    GAP_SECTIONS,
    PRESETS,
    CartilageParams,
    gap_params_to_toml,
    load_params,
    param_sections,
    params_file_values,
    params_to_toml,
)
from .config import override, sections
from .errors import CargenError, InputError, PipelineError
from .febio.progress import STEP_EVENTS, SolveProgress, describe
from .febio.runner import febio_version, find_febio
from .febio.scenario import Scenario, load_scenario, scenario_for_joint, scenario_to_toml
from .joints import get_joint
from .loads.options import LoadOptions
from .meshing.joint import MeshOptions
from .provenance import Provenance, file_hash, tool_versions
from .stages import CartilageOptions, SolveOptions, StageOutput
from .stages.bones import BoneFiles

__all__ = ["PipelineOptions", "StageResult", "PipelineResult", "run_pipeline", "run_stage",
           "stage_names", "STAGES", "Changes", "with_values", "with_params_file",
           "with_scenario_file", "setting_sections"]

log = logging.getLogger(__name__)

#: Stage names and their folders, in order.
STAGES = {"bones": "0_bones", "cartilage": "1_cartilage", "mesh": "2_mesh", "feb": "3_feb",
          "solve": "4_solve"}
#: The stage whose folder each stage reads.
_PREVIOUS = {"cartilage": "bones", "mesh": "cartilage", "feb": "mesh", "solve": "feb"}

#: What to try when a stage fails.
HINTS = {
    "bones": "check the bone files and their units; --bone-mesh full keeps the bones as "
             "segmented",
    "cartilage": "check the bone files and their units; see measures.json of a good run, and "
                 "the parameter reference of the docs",
    "mesh": "--backend ftetwild, or check the cartilage surfaces in 1_cartilage/",
    "feb": "run 'cargen-fe check 3_feb/model.feb' for the list of problems",
    "solve": "open 4_solve/model.log; a smaller --displacement or the other material model",
}


@dataclass(frozen=True)
class PipelineOptions:
    """Choices for a pipeline run.

    Attributes
    ----------
    cartilage : CartilageOptions
        Cartilage parameters (``cartilage.params.joint`` is the run's joint) and the units of
        the bone files.
    bone_mesh : BoneMeshParams
        How the bones are meshed (the bones stage).
    mesh : MeshOptions
        Meshing choices (bone mesher, cartilage layers and cell type, quality gate, the
        mesher's time limit).
    scenario : Scenario
        The FEBio load case (default: the hip stance; :meth:`for_joint` takes the joint's).
    load : LoadOptions
        A physiological load (published cases per body weight, or a vector): replaces the
        scenario's ``[load]`` when it names one.
    solve : bool
        Run FEBio (when found) and summarise.
    solver : SolveOptions
        FEBio executable, FEBio's time limit, pictures.
    force : bool
        Redo every stage even if unchanged.
    """

    cartilage: CartilageOptions = field(default_factory=CartilageOptions)
    bone_mesh: BoneMeshParams = field(default_factory=BoneMeshParams)
    mesh: MeshOptions = field(default_factory=MeshOptions)
    scenario: Scenario = field(default_factory=Scenario)
    load: LoadOptions = field(default_factory=LoadOptions)
    solve: bool = False
    solver: SolveOptions = field(default_factory=SolveOptions)
    force: bool = False

    @property
    def joint(self) -> str:
        """The joint preset of these options (``hip``, ``shoulder``)."""
        return self.cartilage.params.joint

    @classmethod
    def for_joint(cls, joint: str, **kw: Any) -> PipelineOptions:
        """The defaults of a joint: its parameter preset and its scenario template."""
        name = get_joint(joint).name
        kw.setdefault("cartilage", CartilageOptions(CartilageParams.for_joint(name)))
        kw.setdefault("scenario", scenario_for_joint(name))
        return cls(**kw)


def setting_sections(joint: str = "hip") -> dict[str, tuple[str, ...]]:
    """The ``SECTION`` names a ``SECTION.KEY`` value may start with, by owner: the joint's
    cartilage parameters (in its names), the gap layers', the bones stage's (``bone_mesh``)
    and the scenario's."""
    return {"parameter": param_sections(joint), "gap layer": GAP_SECTIONS,
            "bone mesh": ("bone_mesh",), "scenario": tuple(sections(Scenario()))}


def with_values(opt: PipelineOptions, values: Mapping[str, Any], *, where: str = "--set"
                ) -> PipelineOptions:
    """``opt`` with dotted ``SECTION.KEY`` values applied, each to the tree its section
    belongs to (the one routing of ``--set``, cohort columns and the Python API).

    Raises
    ------
    InputError
        A section no tree has (listing the sections there are), or a bad value.
    """
    groups: dict[str, dict[str, Any]] = {"parameter": {}, "gap layer": {}, "bone mesh": {},
                                         "scenario": {}}
    known = setting_sections(opt.joint)
    aliases = {"head", "socket"}
    for key, value in values.items():
        section = key.split(".", 1)[0]
        owner = next((o for o, names in known.items() if section in names), None)
        if owner is None and section in aliases:
            owner = "parameter"
        if owner is None or "." not in key:
            shown = ", ".join(n for names in known.values() for n in names)
            raise InputError(f"{where} {key!r}: unknown section {section!r} for the "
                             f"{opt.joint}; sections: {shown}")
        groups[owner][key] = value
    cart = opt.cartilage
    params = override(cart.params, groups["parameter"], what="parameter")
    gap = override(cart.gap_params, groups["gap layer"], what="parameter")
    bone_mesh = override(_BoneMeshTree(opt.bone_mesh), groups["bone mesh"],
                         what="parameter").bone_mesh
    scenario = override(opt.scenario, groups["scenario"], what="scenario")
    return replace(opt, cartilage=replace(cart, params=params, gap_params=gap),
                   bone_mesh=bone_mesh, scenario=scenario)


@dataclass(frozen=True)
class _BoneMeshTree:
    """A tree holding the bones stage's section, so that :func:`override` takes it."""

    bone_mesh: BoneMeshParams


def with_params_file(opt: PipelineOptions, path: str | os.PathLike[str]) -> PipelineOptions:
    """``opt`` with a parameter TOML applied: the joint's cartilage tables, the gap layers'
    (``[sacroiliac]``), ``[bone_mesh]``; or a preset name (``paper``), which replaces the
    cartilage parameters.

    Raises
    ------
    InputError
        Naming the file and the problem.
    """
    name = os.fspath(path)
    if name in PRESETS and not os.path.exists(name):
        return replace(opt, cartilage=replace(
            opt.cartilage, params=load_params(name, opt.cartilage.params)))
    values = params_file_values(path, opt.joint)
    try:
        return with_values(opt, values, where="parameter")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def with_scenario_file(opt: PipelineOptions, path: str | os.PathLike[str]) -> PipelineOptions:
    """``opt`` with a scenario TOML applied over its scenario."""
    return replace(opt, scenario=load_scenario(path, base=opt.scenario))


@dataclass(frozen=True)
class Changes:
    """What a command or a cohort row changes, in the order it is applied: a parameter file,
    a scenario file, then ``SECTION.KEY`` values.

    Kept as given (not folded into options) so the same changes can be applied to another
    joint's defaults: a cohort may mix joints.
    """

    params_file: Path | None = None
    scenario_file: Path | None = None
    values: tuple[tuple[str, Any], ...] = ()

    def apply(self, opt: PipelineOptions) -> PipelineOptions:
        """These changes applied to ``opt`` (files first, then the values)."""
        if self.params_file is not None:
            opt = with_params_file(opt, self.params_file)
        if self.scenario_file is not None:
            opt = with_scenario_file(opt, self.scenario_file)
        return with_values(opt, dict(self.values))


@dataclass
class StageResult:
    name: str
    status: str  # "ran", "skipped", "not run"
    folder: Path
    seconds: float = 0.0
    summary: dict[str, Any] = field(default_factory=dict)
    outputs: list[str] = field(default_factory=list)
    note: str = ""  # why a stage was not run


@dataclass
class PipelineResult:
    """What :func:`run_pipeline` did: the output folder, each stage's result, notes."""

    outdir: Path
    stages: dict[str, StageResult] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-able dict (each stage's status, folder, time, summary, outputs)."""
        return {"outdir": str(self.outdir), "notes": self.notes,
                "stages": {k: {"status": v.status, "folder": str(v.folder),
                               "seconds": round(v.seconds, 3), "summary": v.summary,
                               "outputs": v.outputs} for k, v in self.stages.items()}}


Progress = Callable[[str], None]


def _run_stage(name: str, outdir: Path, inputs: list[Path], config: dict[str, Any],
               func: Callable[[Path], StageOutput], force: bool,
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
    remove_stale_temporaries(folder)  # left by a process killed while writing
    t0 = time.perf_counter()
    try:
        out = func(folder)
    except CargenError as exc:
        raise PipelineError(name, str(exc), HINTS.get(name, ""), exc.exit_code) from exc
    seconds = time.perf_counter() - t0
    rel = [str(Path(o).resolve().relative_to(folder.resolve())) for o in out.written]
    Provenance(name, fp, hashes, config, versions, rel, out.summary, seconds,
               Provenance.now()).write(folder)
    progress(f"[{name}] done in {seconds:.1f} s -> {folder}/")
    return StageResult(name, "ran", folder, seconds, out.summary, rel)


def _mesh_config(m: MeshOptions) -> dict[str, Any]:
    return {"backend": m.backend, "layers": m.layers, "cell": m.cell_type,
            "grading": m.grading, "thresholds": asdict(m.thresholds)}


def _solve_progress(say: Progress) -> Callable[[SolveProgress], None]:
    """One line per time step: ``[solve] FEBio t = 0.35 of 1 (35%): step 7 converged (...);
    3:10 elapsed, about 5:40 left`` (and a line for each failed attempt and retry)."""

    def on_event(p: SolveProgress) -> None:
        if p.event in STEP_EVENTS and p.event != "finished":
            say(f"[solve] {describe(p)}")

    return on_event


def _finished(folder: Path) -> bool:
    """True when ``folder`` holds a stage that finished: a readable provenance record whose
    outputs all exist (the record is written last, so a stage cut short has none)."""
    old = Provenance.read(folder)
    return old is not None and all((folder / o).exists() for o in old.outputs)


def stage_names(options: PipelineOptions | None = None) -> list[str]:
    """The stages a run with ``options`` goes through, in order (solve only with ``solve``)."""
    names = ["bones", "cartilage", "mesh", "feb"]
    return [*names, "solve"] if (options or PipelineOptions()).solve else names


def run_stage(name: str, bones: BoneFiles, outdir: str | Path,
              options: PipelineOptions | None = None, *,
              progress: Progress | None = None,
              solve_progress: Callable[[SolveProgress], None] | None = None) -> StageResult:
    """Run one named stage of one subject, with provenance; skipped when unchanged.

    The unit both :func:`run_pipeline` and the cohort runner (:mod:`cargen_fe.batch`, one
    Dask task per stage) call. The stage before ``name`` must have finished in ``outdir``
    (a valid ``provenance.json``): a folder a killed process left half-written is never
    read by the next stage, and is redone when its own stage runs again.

    Parameters
    ----------
    name : {"bones", "cartilage", "mesh", "feb", "solve"}
    bones : mapping or sequence of path-like
        The subject's bone files by the joint's bone names or roles (a gap layer's secondary
        bone, the hip's ``sacrum``, adds that layer), or the head's and the socket's bone
        (see :func:`run_pipeline`).
    outdir : path-like
        The subject's output folder (stage subfolders ``0_bones``, ``1_cartilage``, ...).
    options : PipelineOptions, optional
    progress : callable, optional
        Receives one line per event.
    solve_progress : callable, optional
        Receives every :class:`~cargen_fe.febio.progress.SolveProgress` event of the solve
        stage (see :func:`run_pipeline`).

    Returns
    -------
    StageResult
        ``status`` is ``"ran"``, ``"skipped"``, or for ``solve`` without FEBio ``"not run"``
        (``note`` says why).

    Raises
    ------
    PipelineError
        Naming the stage: it failed, or the stage before it has not finished.
    """
    if name not in STAGES:
        raise ValueError(f"unknown stage {name!r}; stages: {', '.join(STAGES)}")
    opt = options or PipelineOptions()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda s: log.info(s))
    try:
        joint = get_joint(opt.joint)
        files = {k: Path(v) for k, v in joint.order_bones(bones).items()}
    except InputError as exc:
        raise PipelineError(name, str(exc), "check the bones and --joint", exc.exit_code
                            ) from exc
    folders = {k: outdir / v for k, v in STAGES.items()}
    prev = _PREVIOUS.get(name)
    if prev is not None and not _finished(folders[prev]):
        raise PipelineError(name, f"the {prev} stage has not finished in {folders[prev]}/ "
                            "(no valid provenance.json)", f"run the {prev} stage first")

    if name == "bones":
        for p in files.values():
            if not p.is_file():
                raise PipelineError("bones", f"{p}: file not found", "check the path")
        bone_opt = stages.BonesOptions(joint.name, opt.bone_mesh, opt.cartilage.units)
        return _run_stage(
            "bones", outdir, list(files.values()),
            {"joint": joint.name, "bones": list(files), "bone_mesh": asdict(bone_opt.params),
             "units": bone_opt.units},
            lambda folder: stages.bones_stage(files, folder, bone_opt, progress=say),
            opt.force, say)
    if name == "cartilage":
        try:
            made = bone_files(folders["bones"])
        except CargenError as exc:
            raise PipelineError("cartilage", str(exc), "run the bones stage again") from exc
        if list(made) != list(files):
            raise PipelineError("cartilage", f"{folders['bones']}/ holds the bones "
                                f"{', '.join(made)}, this run has {', '.join(files)}",
                                "run the bones stage again")
        config: dict[str, Any] = {"params_toml": params_to_toml(opt.cartilage.params)}
        if joint.layers_for(files):
            config["gap_params_toml"] = gap_params_to_toml(opt.cartilage.gap_params)
        cart_opt = replace(opt.cartilage, units="mm")  # the bones folder is in mm
        # messages name the subject's files, not the bones folder's copies
        labels = {k: p.name for k, p in files.items()}
        return _run_stage(
            "cartilage", outdir, list(made.values()), config,
            lambda folder: stages.cartilage_stage(made, folder, cart_opt, progress=say,
                                                  labels=labels),
            opt.force, say)
    if name == "mesh":
        return _run_stage(
            "mesh", outdir, [folders["cartilage"] / "cartilage.npz"], _mesh_config(opt.mesh),
            lambda folder: stages.mesh_stage(folders["cartilage"], folder, opt.mesh,
                                             progress=say),
            opt.force, say)
    if name == "feb":
        feb_config: dict[str, Any] = {"scenario_toml": scenario_to_toml(opt.scenario)}
        if opt.load.active:
            feb_config["load"] = opt.load.to_dict()
        return _run_stage(
            "feb", outdir, [*sorted(folders["mesh"].glob("*.npz")), *opt.load.files()],
            feb_config,
            lambda folder: stages.feb_stage(folders["mesh"], folder / "model.feb",
                                            opt.scenario, load=opt.load, progress=say),
            opt.force, say)

    feb_path = folders["feb"] / "model.feb"
    try:
        exe = find_febio(opt.solver.febio)
    except CargenError as exc:
        say(f"[solve] skipped: {exc}")
        return StageResult("solve", "not run", folders["solve"], note=f"not solved: {exc}")
    solver = SolveOptions(str(exe), opt.solver.timeout, opt.solver.pictures, opt.solver.vtu,
                          opt.solver.renderer)

    def solve(folder: Path) -> StageOutput:
        out = stages.solve_stage(feb_path, folder, solver,
                                 progress=solve_progress or _solve_progress(say))
        say(f"[solve] {out.summary['message']}")
        return out

    return _run_stage(
        "solve", outdir, [feb_path], {"febio": febio_version(str(exe)) or str(exe),
                                      "timeout": opt.solver.timeout}, solve, opt.force, say)


def run_pipeline(bones: BoneFiles, outdir: str | Path,
                 options: PipelineOptions | None = None, *,
                 progress: Progress | None = None,
                 stop_after: str | None = None,
                 solve_progress: Callable[[SolveProgress], None] | None = None
                 ) -> PipelineResult:
    """Run the pipeline; see the module docstring.

    Parameters
    ----------
    bones : mapping or sequence of path-like
        The bone surface files: the head's and the socket's bone (``["head.stl",
        "socket.stl"]``), or by the joint's bone names or roles. A gap layer's secondary
        bone (the hip's ``{"sacrum": ...}``) adds that layer: it and its bone are generated,
        meshed and put in the model, the layer tied to both bones, and that bone is driven
        instead (docs: tutorials/gap-layers).
    outdir : path-like
        Output folder; each stage writes a subfolder (``0_bones``, ``1_cartilage``, ...).
    options : PipelineOptions, optional
        Default: the hip's (:meth:`PipelineOptions.for_joint` gives another joint's).
    progress : callable, optional
        Receives one line per event.
    stop_after : str, optional
        Last stage to run.
    solve_progress : callable, optional
        Receives every :class:`~cargen_fe.febio.progress.SolveProgress` event of the solve
        (a progress bar, JSON lines); by default the solve reports one ``[solve]`` line per
        time step through ``progress``.

    Returns
    -------
    PipelineResult

    Raises
    ------
    PipelineError
        Naming the failed stage; earlier stages' outputs are kept.
    """
    opt = options or PipelineOptions()
    try:
        load = stages.model_load(opt.load, opt.scenario)
        if load is not None:
            load.check(opt.joint)
    except InputError as exc:
        raise PipelineError("feb", str(exc), "give --body-mass KG, or see 'cargen-fe loads'",
                            exc.exit_code) from exc
    res = PipelineResult(Path(outdir))
    for name in stage_names(opt):
        result = run_stage(name, bones, outdir, opt, progress=progress,
                           solve_progress=solve_progress)
        if result.status == "not run":
            res.notes.append(result.note)
            break
        res.stages[name] = result
        if stop_after == name:
            break
    return res
