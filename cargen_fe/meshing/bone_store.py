"""The bones folder (``0_bones`` of a run): the bones every later stage works on.

Layout::

    femur.ply, pelvis.ply, [sacrum.ply]   the cleaned bones, adapted to their joints when
                                          graded (float64 PLY, mm)
    bones.json                            inputs, cleaning reports, what the adaptation did
                                          (per bone: faces in/out, distance to the
                                          segmented bone), times

``bones.json`` is written last: a folder without it was cut short and is not read.

Examples
--------
>>> from cargen_fe.meshing.bone_store import bone_files   # doctest: +SKIP
>>> bone_files("out/0_bones")["femur"]                     # doctest: +SKIP
PosixPath('out/0_bones/femur.ply')
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from .._atomic import staging_dir
from ..errors import InputError
from ..io import write_surface
from ..surface import Surface

__all__ = ["BONES_RECORD", "BONE_NAMES", "write_bones_dir", "read_bones_record", "bone_files"]

#: The record of the bones folder (written last).
BONES_RECORD = "bones.json"
#: The bones a folder may hold, in the order they are written.
BONE_NAMES = ("femur", "pelvis", "sacrum")


def write_bones_dir(outdir: str | os.PathLike[str], bones: dict[str, Surface],
                    record: dict[str, Any]) -> list[Path]:
    """Write the bones and their record atomically (staged, then moved in, record last).

    A ``sacrum.ply`` left by an earlier run with a sacrum is removed when ``bones`` has none.

    Parameters
    ----------
    outdir : path-like
    bones : dict of str to Surface
        ``{"femur": ..., "pelvis": ..., ["sacrum": ...]}``.
    record : dict
        JSON-able; written as ``bones.json``.

    Returns
    -------
    list of Path
        The files written, the record last.
    """
    outdir = Path(outdir)
    unknown = sorted(set(bones) - set(BONE_NAMES))
    if unknown:
        raise ValueError(f"unknown bone names {unknown}; expected {BONE_NAMES}")
    stage = staging_dir(outdir)
    try:
        names = []
        for key in BONE_NAMES:
            if key in bones:
                write_surface(stage / f"{key}.ply", bones[key])
                names.append(f"{key}.ply")
        (stage / BONES_RECORD).write_text(json.dumps(record, indent=2, default=float),
                                          encoding="utf-8")
        names.append(BONES_RECORD)
        stale = outdir / BONES_RECORD
        if stale.exists():
            stale.unlink()  # the folder is not trusted while it is being replaced
        for key in BONE_NAMES:
            if key not in bones and (outdir / f"{key}.ply").exists():
                (outdir / f"{key}.ply").unlink()
        written = []
        for name in names:
            os.replace(stage / name, outdir / name)
            written.append(outdir / name)
        return written
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def read_bones_record(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``bones.json`` of a bones folder.

    Raises
    ------
    InputError
        The folder has no (readable) record: it was never written or was cut short.
    """
    path = Path(folder) / BONES_RECORD
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{folder}: not a bones folder (no {BONES_RECORD}); "
                         "run 'cargen-fe bones' first") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: unreadable ({exc})") from exc


def bone_files(folder: str | os.PathLike[str]) -> dict[str, Path]:
    """The bone files of a bones folder, by name (``sacrum`` only when it has one).

    Raises
    ------
    InputError
        No record, or a bone file it lists is missing.
    """
    folder = Path(folder)
    record = read_bones_record(folder)
    out = {}
    for key in BONE_NAMES:
        if key in record.get("bones", {}):
            path = folder / f"{key}.ply"
            if not path.is_file():
                raise InputError(f"{path}: missing although {BONES_RECORD} lists it; "
                                 "run the bones stage again")
            out[key] = path
    if "femur" not in out or "pelvis" not in out:
        raise InputError(f"{folder / BONES_RECORD}: lists no femur and pelvis")
    return out
