"""The stages of a hip model, one function each: the pipeline and the CLI both call them.

==================  ====================================================  ===============
stage               what it does                                          folder (``run``)
==================  ====================================================  ===============
``bones_stage``      bone files -> cleaned bones adapted to their joints   ``0_bones``
                     (graded; or as segmented), ``bones.json``
``cartilage_stage``  bones -> both cartilages (and the sacroiliac layer),  ``1_cartilage``
                     ``params.toml``, ``measures.json``
``mesh_stage``       cartilage folder -> meshed parts, quality report      ``2_mesh``
``feb_stage``        mesh folder + scenario -> validated ``model.feb``     ``3_feb``
``solve_stage``      ``model.feb`` -> FEBio's outputs, summary, pictures   ``4_solve``
``report_stage``     results of an earlier solve -> summary, pictures      (``report``)
==================  ====================================================  ===============

Each takes typed options (no argparse here) and returns a :class:`StageOutput`: the value it
made (for the Python API), the files it wrote and a JSON-able summary. Files only appear at
the edges: each stage reads its input folder and writes its output folder atomically.

Examples
--------
>>> from cargen_fe.stages import bones_stage, cartilage_stage   # doctest: +SKIP
>>> from cargen_fe.stages import mesh_stage, feb_stage             # doctest: +SKIP
>>> b = bones_stage("femur.stl", "pelvis.stl", "out/0_bones")            # doctest: +SKIP
>>> c = cartilage_stage("out/0_bones/femur.ply", "out/0_bones/pelvis.ply",
...                     "out/1_cartilage")                               # doctest: +SKIP
>>> m = mesh_stage("out/1_cartilage", "out/2_mesh")                      # doctest: +SKIP
>>> f = feb_stage("out/2_mesh", "out/3_feb/model.feb")                   # doctest: +SKIP
>>> f.summary["elements"]                                                # doctest: +SKIP
"""

from __future__ import annotations

import logging
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Generic, TypeVar

from .cartilage.gap import GapCartilage, generate_gap_cartilage
from .cartilage.gap_checks import (
    GapChecks,
    GapMeasures,
    gap_checks,
    gap_measures,
    require_gap_checks,
)
from .cartilage.gap_params import GapParams
from .cartilage.gap_store import read_gap_dir, write_gap_dir
from .cartilage.generate import HipCartilage, generate_hip_cartilage
from .cartilage.params import BoneMeshParams, HipParams
from .cartilage.store import read_cartilage_dir, write_cartilage_dir
from .cleaning import CleanReport
from .errors import CargenError, InputError, QualityError, ValidationError
from .febio.gap_writer import write_gap_feb
from .febio.presolve import presolve_checks
from .febio.progress import SolveProgress
from .febio.runner import run_febio
from .febio.scenario import Scenario, write_scenario
from .febio.validate import Problem
from .febio.writer import FebWriteResult, write_feb
from .io import read_surface
from .meshing.adapt import AdaptedBones, adapt_bones
from .meshing.bone_store import write_bones_dir
from .meshing.gap import mesh_gap, mesh_hip_with_sacrum
from .meshing.hip import HipMesh, HipMeshOptions, mesh_hip
from .meshing.quality import require_quality
from .meshing.store import read_parts, write_parts, write_report_json, write_report_table
from .part import PRIMARY_BONE
from .render import quality_histograms
from .results.locate import ResultSet, load_results
from .results.outputs import Outputs, summarise_results, write_outputs
from .results.summary import ResultsSummary
from .results.tables import format_table
from .surface import Surface

__all__ = ["StageOutput", "BonesOptions", "bones_stage", "CartilageOptions", "SolveOptions",
           "PresolveError",
           "cartilage_stage", "mesh_stage", "feb_stage", "solve_stage", "report_stage",
           "scenario_file_of", "GapOptions", "GapLayer", "gap_stage", "SACROILIAC_DIR"]

log = logging.getLogger(__name__)

T = TypeVar("T")
Progress = Callable[[str], None]


def _quiet(_: str) -> None:
    return None


@dataclass(frozen=True, eq=False)
class StageOutput(Generic[T]):
    """What a stage made.

    Attributes
    ----------
    value : object
        The in-memory result (:class:`HipCartilage`, :class:`HipMesh`,
        :class:`FebWriteResult`, :class:`ResultsSummary`).
    written : tuple of Path
        Every file the stage wrote.
    summary : dict
        JSON-able figures (also what the pipeline records in ``provenance.json``).
    """

    value: T
    written: tuple[Path, ...]
    summary: dict[str, Any] = field(default_factory=dict)


# ----------------------------------------------------------------------------- bones
@dataclass(frozen=True)
class BonesOptions:
    """Choices of the bones stage.

    Attributes
    ----------
    params : BoneMeshParams
        ``mode`` ``"graded"`` adapts the bones to their joints, ``"full"`` keeps the cleaned
        segmentation; the sizes (see :mod:`cargen_fe.meshing.adapt`).
    units : {"auto", "mm", "cm", "m"}
        Units of the bone files.
    """

    params: BoneMeshParams = field(default_factory=BoneMeshParams)
    units: str = "auto"


def bones_stage(femur: str | os.PathLike[str], pelvis: str | os.PathLike[str],
                outdir: str | os.PathLike[str], options: BonesOptions | None = None,
                *, progress: Progress | None = None,
                sacrum: str | os.PathLike[str] | None = None) -> StageOutput[AdaptedBones]:
    """Read and clean the bones and adapt them to their joints: the bones of the model.

    With ``params.mode = "graded"`` each bone is remeshed to a size field set by its joints
    (:func:`~cargen_fe.meshing.adapt.adapt_bones`: the femur's is the hip joint, the
    pelvis's the hip and, with a sacrum, the sacroiliac joint); with ``"full"`` the cleaned
    bones are kept as segmented. Written to ``outdir`` (see
    :mod:`cargen_fe.meshing.bone_store`) for the cartilage stage.

    Parameters
    ----------
    femur, pelvis : path-like
        Bone surface files (any format meshio reads).
    outdir : path-like
        The bones folder.
    options : BonesOptions, optional
    progress : callable, optional
        Receives one line per step.
    sacrum : path-like, optional
        The sacrum (adapted to the sacroiliac joint).

    Returns
    -------
    StageOutput
        ``value`` the :class:`~cargen_fe.meshing.adapt.AdaptedBones` (``reports`` empty
        when ``full``); ``summary`` ``{"bone_mesh": {"mode", "femur": report, ...},
        "faces": {...}, "seconds": {...}}``.
    """
    opt = options or BonesOptions()
    say = progress or _quiet
    femur, pelvis, outdir = Path(femur), Path(pelvis), Path(outdir)
    read = _read_hip_bones(femur, pelvis, sacrum, opt.units, say)
    fem, pel, sac = read.femur, read.pelvis, read.sacrum
    t_read = read.seconds
    inputs = {"femur": str(femur), "pelvis": str(pelvis)}
    if sacrum is not None:
        inputs["sacrum"] = str(sacrum)
    cleaning = {k: rep.to_dict() for k, rep in read.reports.items()}
    bm = opt.params
    adapted: dict[str, Any] = {"mode": bm.mode}
    ab = AdaptedBones(fem, pel, sac, {})
    t_adapt = 0.0
    if bm.mode == "graded":
        say(f"adapting the bones: {bm.joint_size:g} mm in the joint, up to {bm.far_size:g} mm "
            "away from it ...")
        t1 = time.perf_counter()
        ab = adapt_bones(fem, pel, bm, sacrum=sac, progress=say)
        t_adapt = time.perf_counter() - t1
        adapted.update({k: r.to_dict() for k, r in ab.reports.items()})
    surfaces = {"femur": ab.femur, "pelvis": ab.pelvis}
    if ab.sacrum is not None:
        surfaces["sacrum"] = ab.sacrum
    faces = {k: int(b.n_faces) for k, b in surfaces.items()}
    seconds = {"read and clean": round(t_read, 3), "adapt": round(t_adapt, 3)}
    record = {"inputs": inputs, "cleaning": cleaning, "bone_mesh": adapted,
              "bones": faces, "seconds": seconds}
    written = write_bones_dir(outdir, surfaces, record)
    return StageOutput(ab, tuple(written), {"bone_mesh": adapted, "faces": faces,
                                            "seconds": seconds})


# ----------------------------------------------------------------------------- cartilage
@dataclass(frozen=True)
class CartilageOptions:
    """Choices of the cartilage stage.

    Attributes
    ----------
    params : HipParams
        Cartilage parameters.
    units : {"auto", "mm", "cm", "m"}
        Units of the bone files (``auto``: mm, or metres with a warning for a bone smaller
        than 1 unit across).
    picture : bool
        Also render ``cartilage.png``.
    gap_params : GapParams
        Parameters of the sacroiliac layer (used when a sacrum is given).
    """

    params: HipParams = field(default_factory=HipParams)
    units: str = "auto"
    picture: bool = False
    gap_params: GapParams = field(default_factory=GapParams)


#: Where the cartilage stage puts the sacroiliac layer (a gap folder) when given a sacrum.
SACROILIAC_DIR = "sacroiliac"


def _read_bones(a: Path, b: Path, units: str, say: Progress,
                names: tuple[str | None, str | None] = (None, None)
                ) -> tuple[Any, Any, float]:
    """Read and clean two bone files: ((surface, report), (surface, report), seconds)."""
    t0 = time.perf_counter()
    say(f"reading {a} and {b} ...")
    ra, rb = read_surface(a, units, name=names[0]), read_surface(b, units, name=names[1])
    return ra, rb, time.perf_counter() - t0


@dataclass(frozen=True, eq=False)
class _HipBones:
    """The cleaned bones of a hip as read (``reports``: the cleaning reports by bone)."""

    femur: Surface
    pelvis: Surface
    sacrum: Surface | None
    reports: dict[str, CleanReport]
    seconds: float


def _read_hip_bones(femur: Path, pelvis: Path, sacrum: str | os.PathLike[str] | None,
                    units: str, say: Progress, names: dict[str, str] | None = None
                    ) -> _HipBones:
    """Read and clean the femur, the pelvis and, when given, the sacrum (``names``: labels
    of the bones in messages, default the file names)."""
    label = names or {}
    (fem, rep_f), (pel, rep_p), seconds = _read_bones(
        femur, pelvis, units, say, (label.get("femur"), label.get("pelvis")))
    say(f"  femur {fem.n_faces} faces, pelvis {pel.n_faces} faces ({seconds:.2f} s)")
    reports = {"femur": rep_f, "pelvis": rep_p}
    sac = None
    if sacrum is not None:
        say(f"reading {sacrum} ...")
        t0 = time.perf_counter()
        sac, reports["sacrum"] = read_surface(sacrum, units, name=label.get("sacrum"))
        seconds += time.perf_counter() - t0
    return _HipBones(fem, pel, sac, reports, seconds)


def cartilage_stage(femur: str | os.PathLike[str], pelvis: str | os.PathLike[str],
                    outdir: str | os.PathLike[str], options: CartilageOptions | None = None,
                    *, progress: Progress | None = None,
                    sacrum: str | os.PathLike[str] | None = None,
                    names: dict[str, str] | None = None) -> StageOutput[HipCartilage]:
    """Read and clean the bones, generate both cartilages, write the cartilage folder.

    The bones are used as given: in a run they are the bones stage's (``0_bones``, adapted
    to their joints by :func:`bones_stage`); the cleaned (and, under the cartilage,
    repaired) bones are written as ``femur.ply``, ``pelvis.ply`` and are *the* bones of the
    mesh stage.

    Parameters
    ----------
    femur, pelvis : path-like
        Bone surface files (any format meshio reads).
    outdir : path-like
        The cartilage folder (see :mod:`cargen_fe.cartilage.store`).
    options : CartilageOptions, optional
    progress : callable, optional
        Receives one line per step.
    sacrum : path-like, optional
        The sacrum: the sacroiliac layer between the pelvis (primary) and the sacrum is
        generated too and written as a gap folder in ``outdir/sacroiliac``
        (see :mod:`cargen_fe.cartilage.gap_store`).
    names : dict, optional
        Labels of the bones in messages (``{"femur": ..., "pelvis": ..., "sacrum": ...}``;
        default the file names): a run gives the names of the files the bones stage read.

    Returns
    -------
    StageOutput
        ``value`` the :class:`HipCartilage`; ``summary`` its measures (and the sacroiliac
        layer's under ``"sacroiliac"``).
    """
    opt = options or CartilageOptions()
    say = progress or _quiet
    femur, pelvis, outdir = Path(femur), Path(pelvis), Path(outdir)
    read = _read_hip_bones(femur, pelvis, sacrum, opt.units, say, names)
    pel, sac, rep_s = read.pelvis, read.sacrum, read.reports.get("sacrum")
    say("generating cartilage ...")
    hip = generate_hip_cartilage(read.femur, pel, opt.params)
    hip.timings["read and clean"] = read.seconds
    written = write_cartilage_dir(outdir, hip, extra={
        "inputs": {"femur": str(femur), "pelvis": str(pelvis)},
        "cleaning": {"femur": read.reports["femur"].to_dict(),
                     "pelvis": read.reports["pelvis"].to_dict()}})
    if opt.picture:
        from .cartilage.picture import cartilage_picture

        written.append(cartilage_picture(hip, outdir / "cartilage.png"))
    summary = hip.measures_dict()
    stale = outdir / SACROILIAC_DIR
    if sacrum is None and (stale / "gap.npz").exists():
        shutil.rmtree(stale)  # an earlier run's layer: meshing would pick it up
    if sacrum is not None and sac is not None and rep_s is not None:
        say("generating the sacroiliac layer ...")
        si = _gap_layer(pel, sac, "sacroiliac", opt.gap_params)
        written += write_gap_dir(outdir / SACROILIAC_DIR, si.layer, opt.gap_params,
                                 si.measures, si.checks, extra={
                                     "inputs": {"primary": str(pelvis), "secondary": str(sacrum)},
                                     "cleaning": {"secondary": rep_s.to_dict()}})
        if opt.picture:
            from .cartilage.gap_picture import gap_picture

            written.append(gap_picture(si.layer, outdir / SACROILIAC_DIR / "cartilage.png"))
        summary["sacroiliac"] = {**si.measures.to_dict(), "checks": si.checks.to_dict()}
    return StageOutput(hip, tuple(written), summary)


# ----------------------------------------------------------------------------- gap
@dataclass(frozen=True)
class GapOptions:
    """Choices of the gap stage (``cargen-fe gap``).

    Attributes
    ----------
    joint : {"sacroiliac", "pubic"}
    params : GapParams
    units : {"auto", "mm", "cm", "m"}
    picture : bool
        Also render ``cartilage.png``.
    """

    joint: str = "sacroiliac"
    params: GapParams = field(default_factory=GapParams)
    units: str = "auto"
    picture: bool = False


@dataclass(frozen=True, eq=False)
class GapLayer:
    """A checked gap layer with its measures (what :func:`gap_stage` makes)."""

    layer: GapCartilage
    measures: GapMeasures
    checks: GapChecks


def _gap_layer(primary: Surface, secondary: Surface, joint: str, params: GapParams,
               read_seconds: float = 0.0) -> GapLayer:
    """Generate, check (raising on a failed check) and measure a gap layer."""
    gc = generate_gap_cartilage(primary, secondary, joint, params)
    checks = gap_checks(gc)
    require_gap_checks(gc, checks)
    gc.info.setdefault("timings_s", {})["checks"] = checks.seconds
    if read_seconds:
        gc.info["timings_s"]["read and clean"] = read_seconds
    return GapLayer(gc, gap_measures(gc), checks)


def gap_stage(primary: str | os.PathLike[str], secondary: str | os.PathLike[str],
              outdir: str | os.PathLike[str], options: GapOptions | None = None, *,
              progress: Progress | None = None) -> StageOutput[GapLayer]:
    """Read and clean two bones, generate the gap layer of a joint, check it, write the gap
    folder (:mod:`cargen_fe.cartilage.gap_store`).

    Parameters
    ----------
    primary, secondary : path-like
        Sacroiliac: the hemipelvis and the sacrum; pubic: the left and the right hemipelvis.
    outdir : path-like
    options : GapOptions, optional
    progress : callable, optional

    Returns
    -------
    StageOutput
        ``value`` the :class:`GapLayer`; ``summary`` its measures and checks.

    Raises
    ------
    CartilageError
        No joint, bones closer than the minimum thickness, or a failed check (nothing is
        written then).
    """
    opt = options or GapOptions()
    say = progress or _quiet
    primary, secondary, outdir = Path(primary), Path(secondary), Path(outdir)
    (prim, rep_p), (sec, rep_s), t_read = _read_bones(primary, secondary, opt.units, say)
    say(f"  {prim.n_faces} and {sec.n_faces} faces ({t_read:.2f} s); generating the "
        f"{opt.joint} layer ...")
    gl = _gap_layer(prim, sec, opt.joint, opt.params, t_read)
    written = write_gap_dir(outdir, gl.layer, opt.params, gl.measures, gl.checks, extra={
        "inputs": {"primary": str(primary), "secondary": str(secondary)},
        "cleaning": {"primary": rep_p.to_dict(), "secondary": rep_s.to_dict()}})
    if opt.picture:
        from .cartilage.gap_picture import gap_picture

        written.append(gap_picture(gl.layer, outdir / "cartilage.png"))
    summary = {**gl.measures.to_dict(), "checks": gl.checks.to_dict(),
               "info": {k: v for k, v in gl.layer.info.items()}}
    return StageOutput(gl, tuple(written), summary)


# ----------------------------------------------------------------------------- mesh
def mesh_stage(cartilage_dir: str | os.PathLike[str], outdir: str | os.PathLike[str],
               options: HipMeshOptions | None = None, *, histograms: bool = True,
               progress: Progress | None = None) -> StageOutput[HipMesh]:
    """Mesh the bones and cartilages of a cartilage folder; write the mesh folder and the
    quality report.

    A cartilage folder with a ``sacroiliac`` gap folder inside (``run --sacrum``) gives six
    parts (the hip's four, ``si_cart`` and ``sacrum_bone``); a gap folder (``cargen-fe gap``)
    gives the three parts of a gap joint (see :mod:`cargen_fe.meshing.gap`).

    Parameters
    ----------
    cartilage_dir, outdir : path-like
    options : HipMeshOptions, optional
    histograms : bool
        Write ``histograms/PART_METRIC.png``.
    progress : callable, optional

    Returns
    -------
    StageOutput
        ``value`` the :class:`HipMesh`; ``summary`` per-part timings, counts, repair and
        optimisation reports, and the quality verdicts.

    Raises
    ------
    QualityError
        When a part fails the gate, after everything is written (so it can be inspected).
    """
    opt = options or HipMeshOptions()
    if opt.layers < 1:
        raise InputError(f"--layers must be at least 1, got {opt.layers}")
    out = Path(outdir)
    t0 = time.perf_counter()
    cdir = Path(cartilage_dir)
    if (cdir / "gap.npz").exists() and not (cdir / "cartilage.npz").exists():
        hm = mesh_gap(read_gap_dir(cdir).layer, opt, progress=progress)
    elif (cdir / SACROILIAC_DIR / "gap.npz").exists():
        hm = mesh_hip_with_sacrum(read_cartilage_dir(cdir),
                                  read_gap_dir(cdir / SACROILIAC_DIR).layer, opt,
                                  progress=progress)
    else:
        hm = mesh_hip(read_cartilage_dir(cdir), opt, progress=progress)
    written = write_parts(out, hm.parts, hm.reports, extra={"mesh": hm.summary})
    written.append(write_report_json(out / "quality.json", hm.reports,
                                     extra={"info": hm.summary}))
    written.append(write_report_table(out / "quality.txt", hm.reports))
    if histograms:
        for r in hm.reports:
            written.extend(quality_histograms(out / "histograms", r))
    summary = dict(hm.summary)
    summary["seconds"] = round(time.perf_counter() - t0, 3)
    summary["quality"] = {r.part: {"passed": r.passed, "cells": r.n_cells,
                                   "min_dihedral": r.metrics["min_dihedral"].min,
                                   "max_dihedral": r.metrics["max_dihedral"].max,
                                   "min_scaled_jacobian": r.metrics["scaled_jacobian"].min,
                                   "failures": [g.describe(r.part, r.n_cells)
                                                for g in r.failures]}
                          for r in hm.reports}
    if not hm.passed:
        try:
            require_quality(hm.reports)
        except QualityError as exc:
            raise QualityError(f"{exc}\n(meshes and report written to {out}/)") from None
    return StageOutput(hm, tuple(written), summary)


# ----------------------------------------------------------------------------- feb
class PresolveError(ValidationError):
    """Pre-solve checks found errors; nothing was written. ``findings`` has them all."""

    def __init__(self, findings: list[Problem]) -> None:
        self.findings = findings
        errors = [f for f in findings if f.severity == "error"]
        super().__init__(f"{len(errors)} pre-solve check(s) failed: "
                         + "; ".join(str(e) for e in errors[:5]))


def scenario_file_of(feb: str | os.PathLike[str]) -> Path:
    """Where the scenario used is written beside a model: ``<model>.scenario.toml``."""
    p = Path(feb)
    return p.with_name(f"{p.stem}.scenario.toml")


def feb_stage(mesh_dir: str | os.PathLike[str], feb: str | os.PathLike[str],
              scenario: Scenario | None = None, *, force: bool = False,
              progress: Progress | None = None) -> StageOutput[FebWriteResult]:
    """Write the FEBio model of a meshed hip, and the scenario used beside it.

    A hip meshed with the sacrum gets the sacroiliac layer tied to the pelvis and the sacrum,
    and the sacrum is driven instead of the pelvis (see :func:`~cargen_fe.febio.writer.
    write_feb`); a gap joint meshed on its own is written by
    :func:`~cargen_fe.febio.gap_writer.write_gap_feb` (primary held, secondary moved).

    Parameters
    ----------
    mesh_dir : path-like
        A folder written by :func:`mesh_stage`.
    feb : path-like
        The ``.feb`` to write; ``<stem>.scenario.toml`` goes beside it.
    scenario : Scenario, optional
        The load case (default: the hip stance).
    force : bool
        Write the model even when a pre-solve check finds an error (the summary lists them).

    Returns
    -------
    StageOutput
        ``value`` the :class:`FebWriteResult`.

    Raises
    ------
    PresolveError
        A pre-solve check failed (and ``force`` is off); nothing is written.
    ValidationError
        The written model breaks a schema or parser rule; nothing is left behind.
    """
    say = progress or _quiet
    scenario = scenario or Scenario()
    say(f"reading the meshed parts from {mesh_dir} ...")
    parts = read_parts(mesh_dir)
    findings = presolve_checks(parts, scenario)
    errors = [f for f in findings if f.severity == "error"]
    if errors and not force:
        raise PresolveError(findings)
    if any(p.name == PRIMARY_BONE for p in parts):  # a gap joint meshed on its own
        res = write_gap_feb(parts, scenario, feb)
    else:
        res = write_feb(parts, scenario, feb)
    sc = write_scenario(scenario, scenario_file_of(res.path))
    warnings = [f.message for f in findings if f.severity == "warning"] + [
        w.message for w in res.warnings]
    summary = {"feb": str(res.path), "scenario": str(sc), "nodes": res.n_nodes,
               "elements": res.n_elements, "domains": len(parts),
               "sliding_primary": res.sliding_primary,
               "sliding_secondary": res.sliding_secondary, "logfiles": res.logfiles,
               "findings": [str(f) for f in findings], "errors_forced": len(errors),
               "warnings": warnings, "seconds": round(res.seconds, 3)}
    return StageOutput(res, (res.path, sc), summary)


# ----------------------------------------------------------------------------- solve, report
@dataclass(frozen=True)
class SolveOptions:
    """Choices of the solve and report stages.

    Attributes
    ----------
    febio : str or None
        FEBio executable (else ``FEBIO_PATH``, else ``febio4`` on ``PATH``).
    timeout : float or None
        FEBio's time limit in seconds.
    pictures, vtu : bool
        Render PNG pictures; export every state as VTU for ParaView.
    renderer : {None, "pyvista", "matplotlib"}
        Force a picture renderer (None: pyvista when OpenGL works here).
    """

    febio: str | None = None
    timeout: float | None = None
    pictures: bool = True
    vtu: bool = False
    renderer: str | None = None


def _report(rs: ResultSet, outdir: Path, opt: SolveOptions, run: dict | None = None
            ) -> tuple[ResultsSummary, Outputs]:
    summary = summarise_results(rs, run=run)
    outputs = write_outputs(summary, rs, outdir, pictures=opt.pictures, vtu=opt.vtu,
                            renderer=opt.renderer)
    return summary, outputs


def _summary_dict(summary: ResultsSummary, outputs: Outputs) -> dict[str, Any]:
    d = summary.to_dict()
    d["table"] = format_table(summary)
    d["outputs"] = outputs.to_dict()
    return d


def solve_stage(feb: str | os.PathLike[str], outdir: str | os.PathLike[str] | None = None,
                options: SolveOptions | None = None, *,
                progress: Callable[[SolveProgress], None] | None = None
                ) -> StageOutput[ResultsSummary]:
    """Run FEBio on ``feb`` and summarise.

    FEBio runs in ``outdir`` on a copy of the model (default: the model's own folder), so
    every output lands there. An abnormal ending does not raise: the summary's ``status``
    says how the run ended (``"normal"``, ``"error_termination"``, ...) and ``exit_code``
    what the CLI exits with.

    Parameters
    ----------
    feb : path-like
    outdir : path-like, optional
    options : SolveOptions, optional
    progress : callable, optional
        Receives a :class:`~cargen_fe.febio.progress.SolveProgress` at every event of the
        solve (see :func:`~cargen_fe.febio.runner.run_febio`).

    Raises
    ------
    FebioNotFoundError
        No FEBio (exit code 3).
    """
    opt = options or SolveOptions()
    result = run_febio(feb, febio=opt.febio, timeout=opt.timeout, workdir=outdir,
                       progress=progress)
    try:
        rs = load_results(result.feb)
    except CargenError as exc:  # e.g. a plot file cut short by a crash
        rs = ResultSet(folder=result.workdir, stem=result.feb.stem, plot=None, info=None,
                       notes=(f"results not readable: {exc}",))
    summary, outputs = _report(rs, result.workdir, opt, run=result.to_dict())
    files = [result.feb, result.stdout_path]
    files += [p for p in (result.log_path, result.plot_path) if p is not None]
    if rs.info is not None:
        files += [rs.folder / s.file for s in rs.info.logfiles
                  if s.file and (rs.folder / s.file).exists()]
    files += [outputs.json, outputs.csv, *outputs.pictures, *outputs.vtu]
    d = _summary_dict(summary, outputs)
    d["exit_code"] = result.outcome.exit_code
    d["message"] = result.message
    return StageOutput(summary, tuple(dict.fromkeys(files)), d)


def report_stage(path: str | os.PathLike[str], outdir: str | os.PathLike[str] | None = None,
                 options: SolveOptions | None = None) -> StageOutput[ResultsSummary]:
    """Summarise the results of an earlier run (a results folder, an ``.xplt`` or a ``.feb``).

    Writes ``<stem>_summary.json``, ``<stem>_summary.csv`` and the pictures into ``outdir``
    (default: beside the results).
    """
    opt = replace(options or SolveOptions(), febio=None, timeout=None)
    rs = load_results(path)
    summary, outputs = _report(rs, Path(outdir) if outdir else rs.folder, opt)
    return StageOutput(summary, (outputs.json, outputs.csv, *outputs.pictures, *outputs.vtu),
                       _summary_dict(summary, outputs))
