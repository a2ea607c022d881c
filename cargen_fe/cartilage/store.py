"""The cartilage folder: what the cartilage and gap stages write and the meshing stage reads.

Layout (all written together, atomically: files are staged in a hidden folder and moved in
only when every one of them was written, ``measures.json`` last)::

    BONE.ply                              each bone (float64 PLY, mm), by the joint's names:
                                          its head's and socket's bones (and a gap layer's
                                          secondary bone); a gap layer on its own:
                                          primary.ply, secondary.ply
    LAYER_cartilage.ply                   each layer's closed surface, by the cartilage's or
                                          the gap layer's name (humeral_cartilage.ply, ...)
    LAYER_base.ply, LAYER_top.ply         its bone-side and articulating (top) surfaces
    cartilage.npz                         exact arrays (the layout's name, bones, footprints,
                                          thickness, normals, gap layers' tops)
    params.toml                           every parameter used, each with where it came from
                                          (default, derived from this joint, or user)
    measures.json                         the measures (written last)

Examples
--------
>>> from cargen_fe.cartilage.store import layer_files   # doctest: +SKIP
>>> layer_files("glenoid")
('glenoid_cartilage.ply', 'glenoid_base.ply', 'glenoid_top.ply')
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import commit_staged, staged
from ..errors import InputError
from ..io import write_surface
from ..layout import joint_layout, layout_of
from ..records import read_json
from ..surface import Surface
from .gap import GapCartilage
from .generate import JointCartilage
from .model import Cartilage
from .params import GapParams, gap_params_to_toml, load_gap_params, params_to_toml

__all__ = ["write_cartilage_dir", "read_cartilage_dir", "layer_files", "cartilage_files",
           "ARRAYS", "RECORD"]

#: The exact arrays of a cartilage folder.
ARRAYS = "cartilage.npz"
#: The folder's record (written last).
RECORD = "measures.json"
_LAYER_ARRAYS = ("footprint", "vertices", "normals", "thickness", "extruded")


def layer_files(layer: str) -> tuple[str, str, str]:
    """The surface files of a layer: closed, base, top."""
    return (f"{layer}_cartilage.ply", f"{layer}_base.ply", f"{layer}_top.ply")


def cartilage_files(jc: JointCartilage) -> list[str]:
    """The files of ``jc``'s cartilage folder, in writing order (the record last)."""
    names = [f"{b}.ply" for b in jc.bones]
    for layer in jc.layers:
        names += layer_files(layer)
    return [*names, ARRAYS, "params.toml", RECORD]


def _params_text(jc: JointCartilage) -> str:
    parts = []
    if jc.params is not None:
        parts.append(params_to_toml(jc.params, jc.param_notes()))
    for name, g in jc.gap.items():
        parts.append(gap_params_to_toml(g.params, name, g.layer.info["delta"],
                                        g.layer.info["delta_note"]))
    return "\n".join(parts)


def write_cartilage_dir(outdir: str | os.PathLike[str], jc: JointCartilage,
                        extra: dict | None = None, *, stale: tuple[str, ...] = ()
                        ) -> list[Path]:
    """Write the cartilage folder; returns the paths written.

    Parameters
    ----------
    outdir : path-like
    jc : JointCartilage
    extra : dict, optional
        Added to ``measures.json`` (for example the inputs and the cleaning reports).
    stale : tuple of str
        Files of an earlier run to remove if this one does not write them.
    """
    outdir = Path(outdir)
    names = cartilage_files(jc)
    with staged(outdir) as stage:
        arrays: dict[str, np.ndarray] = {"layout": np.array(jc.layout.name),
                                         "bones": np.array(list(jc.bones), dtype=str)}
        for bone, s in jc.bones.items():
            write_surface(stage / f"{bone}.ply", s)
            arrays[f"{bone}_points"], arrays[f"{bone}_faces"] = s.points, s.faces
        for name, c in jc.layers.items():
            closed, base, top = layer_files(name)
            write_surface(stage / closed, c.closed_surface)
            write_surface(stage / base, c.base_surface)
            write_surface(stage / top, c.top_surface)
            for k in _LAYER_ARRAYS:
                arrays[f"{name}_{k}"] = getattr(c, k)
            if isinstance(c, GapCartilage):
                arrays[f"{name}_top_points"] = c.top_points
                arrays[f"{name}_top_faces"] = c.top_faces
        # uncompressed: compressing 6 MB of float64 costs more than the rest of the write
        np.savez(stage / ARRAYS, **arrays)  # type: ignore[arg-type]
        (stage / "params.toml").write_text(_params_text(jc), encoding="utf-8")
        measures = jc.measures_dict()
        if extra:
            measures.update(extra)
        (stage / RECORD).write_text(json.dumps(measures, indent=2, default=float),
                                    encoding="utf-8")
        return commit_staged(stage, outdir, names, stale=stale)


def _read_arrays(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    npz = path / ARRAYS
    if not npz.exists():
        raise InputError(f"{path}: not a complete cartilage folder ({ARRAYS} missing); run "
                         "'cargen-fe cartilage' again")
    measures = read_json(path / RECORD, "cartilage folder record",
                         hint="run 'cargen-fe cartilage' again")
    try:
        with np.load(npz) as z:
            a = {k: z[k] for k in z.files}
    except Exception as exc:
        raise InputError(f"{npz}: unreadable ({exc})") from None
    return a, measures


def read_cartilage_dir(path: str | os.PathLike[str]) -> JointCartilage:
    """Read a cartilage folder written by :func:`write_cartilage_dir`.

    Returns
    -------
    JointCartilage
        The bones and layers; ``measures`` holds ``measures.json`` (the typed measures are
        not rebuilt).

    Raises
    ------
    InputError
        When the folder or one of its files is missing or unreadable.
    """
    path = Path(path)
    if not path.is_dir():
        raise InputError(f"{path}: cartilage folder not found (run 'cargen-fe cartilage' first)")
    a, measures = _read_arrays(path)
    layout = layout_of(str(a["layout"])) if "layout" in a else joint_layout("hip")
    bone_names = [str(b) for b in a["bones"]] if "bones" in a else [b.bone for b in layout.bones]
    try:
        bones = {b: Surface(a[f"{b}_points"], a[f"{b}_faces"], b) for b in bone_names}
        gap_params = (load_gap_params(path / "params.toml")
                      if (path / "params.toml").exists() else GapParams())
        layers: dict[str, Cartilage] = {}
        for spec in layout.layers:
            n = spec.name
            bone = bones[spec.bone]
            if spec.kind == "gap":
                sec = bones[spec.secondary or ""]
                layers[n] = GapCartilage.from_tops(
                    n, bone, sec, a[f"{n}_footprint"], a[f"{n}_vertices"], a[f"{n}_top_points"],
                    a[f"{n}_top_faces"], gap_params.layer(n), dict(measures.get(n, {}).get(
                        "info", {})))
            else:
                footprint, vertices, normals, thickness, extruded = (
                    a[f"{n}_{k}"] for k in _LAYER_ARRAYS)
                layers[n] = Cartilage(n, bone, footprint, vertices, normals, thickness,
                                      extruded)
    except KeyError as exc:
        raise InputError(f"{path / ARRAYS}: has no array {exc}; run 'cargen-fe cartilage' "
                         "again") from None
    return JointCartilage(layout, bones, layers, measures)
