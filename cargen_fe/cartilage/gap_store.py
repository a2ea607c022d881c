"""The gap cartilage folder: what ``cargen-fe gap`` writes (and ``run --sacrum`` in
``1_cartilage/sacroiliac/``), and what meshing reads.

Layout (staged in a hidden folder and moved in only when every file was written)::

    primary.ply, secondary.ply           the cleaned bones (float64 PLY)
    JOINT_cartilage.ply                  the closed layer (JOINT = sacroiliac or pubic)
    JOINT_bottom.ply, JOINT_top.ply      its faces on the primary and on the secondary
    gap.npz                              exact arrays (bones, footprint, tops)
    params.toml                          the parameters used (a derived delta as its value)
    measures.json                        measures and checks (written last)
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io import write_surface
from ..surface import Surface
from .gap import GapCartilage
from .gap_checks import GapChecks, GapMeasures
from .gap_params import GAP_JOINTS, GapParams, gap_params_to_toml, load_gap_params
from .store import _stage_dir, commit_staged, read_arrays

__all__ = ["write_gap_dir", "read_gap_dir", "GapDir", "gap_files"]


def gap_files(joint: str) -> tuple[str, ...]:
    """The files of a gap folder for ``joint``, in writing order (``measures.json`` last)."""
    return ("primary.ply", "secondary.ply", f"{joint}_cartilage.ply", f"{joint}_bottom.ply",
            f"{joint}_top.ply", "gap.npz", "params.toml", "measures.json")


@dataclass(frozen=True, eq=False)
class GapDir:
    """What :func:`read_gap_dir` returns."""

    joint: str
    layer: GapCartilage
    measures: dict[str, Any]


def write_gap_dir(outdir: str | os.PathLike[str], gc: GapCartilage, params: GapParams,
                  measures: GapMeasures, checks: GapChecks,
                  extra: dict[str, Any] | None = None) -> list[Path]:
    """Write a gap folder; returns the paths written.

    Parameters
    ----------
    outdir : path-like
    gc : GapCartilage
    params : GapParams
        All gap parameters (the layer's joint is written with the delta it used).
    measures, checks : GapMeasures, GapChecks
        Written to ``measures.json`` (see :func:`~cargen_fe.cartilage.gap_checks.gap_checks`).
    extra : dict, optional
        Added to ``measures.json`` (inputs, cleaning reports, timings).
    """
    outdir = Path(outdir)
    stage = _stage_dir(outdir)
    j = gc.joint
    try:
        write_surface(stage / "primary.ply", gc.primary)
        write_surface(stage / "secondary.ply", gc.secondary)
        write_surface(stage / f"{j}_cartilage.ply", gc.closed_surface)
        write_surface(stage / f"{j}_bottom.ply", gc.base_surface)
        write_surface(stage / f"{j}_top.ply", gc.top_surface)
        np.savez_compressed(
            stage / "gap.npz", joint=np.array(j), primary_points=gc.primary.points,
            primary_faces=gc.primary.faces, secondary_points=gc.secondary.points,
            secondary_faces=gc.secondary.faces, footprint=gc.footprint, vertices=gc.vertices,
            top_points=gc.top_points, top_faces=gc.top_faces)
        (stage / "params.toml").write_text(
            gap_params_to_toml(params, j, gc.info["delta"], gc.info["delta_note"]),
            encoding="utf-8")
        info = {k: v for k, v in gc.info.items() if k != "timings_s"}
        doc = {"joint": j, "primary": gc.primary.name, "secondary": gc.secondary.name,
               **measures.to_dict(), "checks": checks.to_dict(), "info": info,
               "timings_s": dict(gc.info.get("timings_s", {})),
               "units": {"length": "mm", "area": "mm^2", "volume": "mm^3"}}
        if extra:
            doc.update(extra)
        (stage / "measures.json").write_text(json.dumps(doc, indent=2, default=float),
                                             encoding="utf-8")
        return commit_staged(stage, outdir, list(gap_files(j)))
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def read_gap_dir(path: str | os.PathLike[str]) -> GapDir:
    """Read a gap folder written by :func:`write_gap_dir`.

    Raises
    ------
    InputError
        The folder or one of its files is missing or unreadable.
    """
    path = Path(path)
    a, measures = read_arrays(path, "gap.npz", "gap")
    joint = str(a["joint"])
    if joint not in GAP_JOINTS:
        raise InputError(f"{path / 'gap.npz'}: unknown joint {joint!r}")
    params = load_gap_params(path / "params.toml") if (path / "params.toml").exists() \
        else GapParams()
    prim = Surface(a["primary_points"], a["primary_faces"], str(measures.get("primary",
                                                                             "primary")))
    sec = Surface(a["secondary_points"], a["secondary_faces"],
                  str(measures.get("secondary", "secondary")))
    layer = GapCartilage.from_tops(joint, prim, sec, a["footprint"], a["vertices"],
                                   a["top_points"], a["top_faces"], params.joint(joint),
                                   dict(measures.get("info", {})))
    return GapDir(joint, layer, measures)
