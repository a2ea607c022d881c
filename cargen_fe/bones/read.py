"""The bones of a model, read and cleaned: one value from the bone files to the cartilage.

:func:`read_bones` reads and cleans every bone file of a model (:func:`cargen_fe.io.read_surface`)
and returns a :class:`JointBones`: the bones by the names the joint gives them
(:attr:`cargen_fe.joints.Joint.bones`; ``primary``, ``secondary`` for a gap layer), with the
cleaning reports; :func:`~cargen_fe.bones.adapt.adapt_bones` returns the same value with the
adaptation reports added.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..cleaning import CleanReport
from ..io import read_surface
from ..surface import Surface

__all__ = ["JointBones", "read_bones"]


@dataclass(frozen=True, eq=False)
class JointBones:
    """A model's bones by name.

    Attributes
    ----------
    bones : dict of str to Surface
        Cleaned (and, after :func:`~cargen_fe.bones.adapt.adapt_bones`, adapted) bones, mm.
    cleaning : dict of str to CleanReport
        What cleaning did to each bone file.
    adaptation : dict of str to AdaptReport
        What the adaptation did to each bone (empty when the bones are kept as segmented).
    seconds : float
        Time to read and clean.
    """

    bones: dict[str, Surface]
    cleaning: dict[str, CleanReport] = field(default_factory=dict)
    adaptation: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    def __getitem__(self, name: str) -> Surface:
        return self.bones[name]

    @property
    def faces(self) -> dict[str, int]:
        """The triangle count of each bone by name."""
        return {k: int(b.n_faces) for k, b in self.bones.items()}


def read_bones(files: Mapping[str, str | os.PathLike[str]], units: str = "auto", *,
               labels: Mapping[str, str] | None = None,
               progress: Callable[[str], None] | None = None) -> JointBones:
    """Read and clean named bone files.

    Parameters
    ----------
    files : mapping of str to path-like
        Bone name -> surface file (any format meshio reads), in the model's order.
    units : {"auto", "mm", "cm", "m"}
        Units of the files.
    labels : mapping, optional
        Bone name -> the label used in messages (default: the file name).
    progress : callable, optional
        Receives one line per file.

    Raises
    ------
    InputError
        Naming the file and what is wrong with it.
    """
    say = progress or (lambda _: None)
    t0 = time.perf_counter()
    bones: dict[str, Surface] = {}
    reports: dict[str, CleanReport] = {}
    for name, path in files.items():
        say(f"reading {path} ...")
        s, rep = read_surface(Path(path), units, name=(labels or {}).get(name))
        bones[name], reports[name] = s, rep
    seconds = time.perf_counter() - t0
    say("  " + ", ".join(f"{k} {b.n_faces} faces" for k, b in bones.items())
        + f" ({seconds:.2f} s)")
    return JointBones(bones, reports, {}, seconds)
