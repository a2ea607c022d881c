"""The cartilage folder: what ``cargen-fe cartilage`` writes and the meshing stage reads.

Layout (all written together, atomically: files are staged in a hidden folder and moved in
only when every one of them was written)::

    femur.ply, pelvis.ply                 cleaned bones (float64 PLY)
    femoral_cartilage.ply                 closed cartilage surfaces
    femoral_base.ply, femoral_top.ply     bone-side and articulating surfaces
    acetabular_cartilage.ply, acetabular_base.ply, acetabular_top.ply
    cartilage.npz                         exact arrays (bones, footprints, thickness, normals)
    params.toml                           every parameter used, each with where it came from
                                          (default, derived from this hip, or user)
    measures.json                         the measures (written last)
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._atomic import staging_dir
from ..errors import InputError
from ..io import write_surface
from ..surface import Surface
from .generate import HipCartilage
from .model import Cartilage
from .params import params_to_toml

__all__ = ["write_cartilage_dir", "read_cartilage_dir", "CartilageDir", "CARTILAGE_FILES"]

CARTILAGE_FILES = (
    "femur.ply", "pelvis.ply",
    "femoral_cartilage.ply", "femoral_base.ply", "femoral_top.ply",
    "acetabular_cartilage.ply", "acetabular_base.ply", "acetabular_top.ply",
    "cartilage.npz", "params.toml", "measures.json",
)


@dataclass(frozen=True, eq=False)
class CartilageDir:
    """What :func:`read_cartilage_dir` returns."""

    femur: Surface
    pelvis: Surface
    femoral: Cartilage
    acetabular: Cartilage
    measures: dict


def _stage_dir(outdir: Path) -> Path:
    return staging_dir(outdir)


def commit_staged(stage: Path, outdir: Path, names: list[str]) -> list[Path]:
    """Move staged files into ``outdir`` (the last name last) and remove the stage."""
    written = []
    for name in names:
        os.replace(stage / name, outdir / name)
        written.append(outdir / name)
    shutil.rmtree(stage, ignore_errors=True)
    return written


def write_cartilage_dir(outdir: str | os.PathLike[str], hip: HipCartilage,
                        extra: dict | None = None) -> list[Path]:
    """Write the cartilage folder; returns the paths written.

    Parameters
    ----------
    outdir : path-like
    hip : HipCartilage
    extra : dict, optional
        Added to ``measures.json`` (for example the cleaning reports).
    """
    outdir = Path(outdir)
    stage = _stage_dir(outdir)
    try:
        write_surface(stage / "femur.ply", hip.femur)
        write_surface(stage / "pelvis.ply", hip.pelvis)
        arrays: dict[str, np.ndarray] = {
            "femur_points": hip.femur.points, "femur_faces": hip.femur.faces,
            "pelvis_points": hip.pelvis.points, "pelvis_faces": hip.pelvis.faces,
        }
        for c in (hip.femoral, hip.acetabular):
            write_surface(stage / f"{c.name}_cartilage.ply", c.closed_surface)
            write_surface(stage / f"{c.name}_base.ply", c.base_surface)
            write_surface(stage / f"{c.name}_top.ply", c.top_surface)
            for k in ("footprint", "vertices", "normals", "thickness", "extruded"):
                arrays[f"{c.name}_{k}"] = getattr(c, k)
        # uncompressed: compressing 6 MB of float64 costs more than the rest of the write
        np.savez(stage / "cartilage.npz", **arrays)  # type: ignore[arg-type]
        (stage / "params.toml").write_text(params_to_toml(hip.params, hip.param_notes()),
                                           encoding="utf-8")
        measures = hip.measures_dict()
        if extra:
            measures.update(extra)
        (stage / "measures.json").write_text(json.dumps(measures, indent=2, default=float),
                                             encoding="utf-8")
        return commit_staged(stage, outdir, list(CARTILAGE_FILES))
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def read_arrays(path: Path, npz_name: str, kind: str) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays of ``path/npz_name`` and ``path/measures.json`` of a ``kind`` folder
    (written by ``cargen-fe kind``).

    Raises
    ------
    InputError
        Either file is missing or unreadable.
    """
    npz = path / npz_name
    if not npz.exists() or not (path / "measures.json").exists():
        raise InputError(f"{path}: not a complete {kind} folder ({npz_name} or "
                         f"measures.json missing); run 'cargen-fe {kind}' again")
    try:
        with np.load(npz) as z:
            a = {k: z[k] for k in z.files}
        measures = json.loads((path / "measures.json").read_text(encoding="utf-8"))
    except Exception as exc:
        raise InputError(f"{npz}: unreadable ({exc})") from None
    return a, measures


def read_cartilage_dir(path: str | os.PathLike[str]) -> CartilageDir:
    """Read a cartilage folder written by :func:`write_cartilage_dir`.

    Raises
    ------
    InputError
        When the folder or one of its files is missing or unreadable.
    """
    path = Path(path)
    if not path.is_dir():
        raise InputError(f"{path}: cartilage folder not found (run 'cargen-fe cartilage' first)")
    a, measures = read_arrays(path, "cartilage.npz", "cartilage")
    femur = Surface(a["femur_points"], a["femur_faces"], "femur")
    pelvis = Surface(a["pelvis_points"], a["pelvis_faces"], "pelvis")
    carts = {}
    for name, bone in (("femoral", femur), ("acetabular", pelvis)):
        # cargen_fe 0.1 called the footprint "bone_faces"
        footprint = a[f"{name}_footprint"] if f"{name}_footprint" in a else a[f"{name}_bone_faces"]
        carts[name] = Cartilage(name, bone, footprint, a[f"{name}_vertices"],
                                a[f"{name}_normals"], a[f"{name}_thickness"],
                                a[f"{name}_extruded"])
    return CartilageDir(femur, pelvis, carts["femoral"], carts["acetabular"], measures)
