"""The bones folder (``0_bones`` of a run): the bones every later stage works on.

Layout::

    BONE.ply      each bone by the joint's name (the shoulder: humerus.ply, scapula.ply),
                  cleaned and, when graded, adapted to
                  its joints (float64 PLY, mm)
    bones.json    the joint (or layer), the bones in order, inputs, cleaning reports, what the
                  adaptation did (per bone: faces in/out, distance to the segmented bone),
                  times

``bones.json`` is written last: a folder without it was cut short and is not read.

Examples
--------
>>> from cargen_fe.bones.store import bone_files   # doctest: +SKIP
>>> bone_files("out/0_bones")["humerus"]                   # doctest: +SKIP
PosixPath('out/0_bones/humerus.ply')
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .._atomic import commit_staged, staged
from ..errors import InputError
from ..io import write_surface
from ..records import read_json
from ..surface import Surface

__all__ = ["BONES_RECORD", "write_bones_dir", "read_bones_record", "bone_files"]

#: The record of the bones folder (written last).
BONES_RECORD = "bones.json"


def write_bones_dir(outdir: str | os.PathLike[str], bones: dict[str, Surface],
                    record: dict[str, Any]) -> list[Path]:
    """Write the bones and their record atomically (staged, then moved in, record last).

    Bone files an earlier run left that this one does not write (``sacrum.ply`` after a run
    with a sacrum) are removed.

    Parameters
    ----------
    outdir : path-like
    bones : dict of str to Surface
        By name, in the model's order.
    record : dict
        JSON-able; written as ``bones.json`` with ``"bones"`` (name -> faces) added.

    Returns
    -------
    list of Path
        The files written, the record last.
    """
    outdir = Path(outdir)
    before = read_bones_record(outdir).get("bones", {}) if (outdir / BONES_RECORD).exists() \
        else {}
    with staged(outdir) as stage:
        names = []
        for key, s in bones.items():
            write_surface(stage / f"{key}.ply", s)
            names.append(f"{key}.ply")
        doc = {**record, "bones": {k: int(b.n_faces) for k, b in bones.items()}}
        (stage / BONES_RECORD).write_text(json.dumps(doc, indent=2, default=float),
                                          encoding="utf-8")
        names.append(BONES_RECORD)
        return commit_staged(stage, outdir, names, stale=[f"{k}.ply" for k in before])


def read_bones_record(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``bones.json`` of a bones folder.

    Raises
    ------
    InputError
        The folder has no (readable) record: it was never written or was cut short.
    """
    doc = read_json(Path(folder) / BONES_RECORD, "bones record",
                    hint="run 'cargen-fe bones' first")
    if not isinstance(doc, dict):
        raise InputError(f"{Path(folder) / BONES_RECORD}: not a bones record")
    return doc


def bone_files(folder: str | os.PathLike[str]) -> dict[str, Path]:
    """The bone files of a bones folder by name, in the model's order.

    Raises
    ------
    InputError
        No record, or a bone file it lists is missing.
    """
    folder = Path(folder)
    record = read_bones_record(folder)
    out = {}
    for key in record.get("bones", {}):
        path = folder / f"{key}.ply"
        if not path.is_file():
            raise InputError(f"{path}: missing although {BONES_RECORD} lists it; "
                             "run the bones stage again")
        out[key] = path
    if len(out) < 2:
        raise InputError(f"{folder / BONES_RECORD}: lists fewer than two bones")
    return out
