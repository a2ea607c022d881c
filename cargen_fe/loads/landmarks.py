"""Anatomical landmarks: reading them and placing them on the bones.

Formats read by :func:`read_landmarks` (the ones 3D Slicer users have):

* 3D Slicer markups JSON (``.mrk.json``): ``markups[].controlPoints[]`` with ``label`` and
  ``position``, the ``coordinateSystem`` (``LPS`` or ``RAS``) of each markup;
* 3D Slicer fiducial CSV (``.fcsv``): ``#`` header lines (``# CoordinateSystem = RAS``,
  ``LPS`` or the older codes ``0`` = RAS, ``1`` = LPS), then
  ``id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,...``;
* a plain CSV (``.csv``, ``.txt``): ``label,x,y,z`` per line, an optional header line.

Labels are matched without regard to case, spaces, dashes or underscores, with an optional
side (``ASIS_R``, ``R_ASIS``, ``RASIS``, ``ASIS right``, ``Right ASIS``); a label with an
abbreviation in parentheses is matched by it (``Intercondylar Notch (ICN)``). The names and
their synonyms are the joint presets' (:attr:`cargen_fe.joints.Joint.landmarks`); the frames
built from them are the joints' frame rules (:data:`~.joint_load.FRAME_RULES`).

The landmarks and the bones must share coordinates. :func:`place_landmarks` checks that
the surface landmarks lie on the bones; when they lie on them only after the RAS <-> LPS
change (x and y negated, the difference between Slicer's markups and many mesh exports), it
applies that change and says so.
"""

from __future__ import annotations

import csv
import json
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..joints import JOINTS
from ..records import Record
from ..surface import Surface

__all__ = ["Landmarks", "read_landmarks", "place_landmarks", "missing_landmarks",
           "LANDMARK_NAMES", "canonical"]

#: Canonical landmark names and their synonyms (normalised: upper case, letters and digits),
#: of every joint preset.
LANDMARK_NAMES: dict[str, tuple[str, ...]] = {
    name: syn for j in JOINTS.values() for name, syn in j.landmarks}
#: Labels inside a bone (not checked for lying on its surface).
_INSIDE = {name for j in JOINTS.values() for name in j.inner_landmarks}
_ON_BONE = 5.0  # mm: a surface landmark this far from its bone is misplaced


def _norm(label: str) -> str:
    return re.sub(r"[^A-Z0-9]", "", label.upper())


def canonical(label: str) -> str:
    """The canonical name of a landmark label, with ``_L``/``_R`` for a side (``"r asis"``
    -> ``"ASIS_R"``, ``"Left Pubic Tubercle (PT)"`` -> ``"PT_L"``), or the label
    normalised if it is none of :data:`LANDMARK_NAMES`."""
    raw = label.strip().upper()
    side = ""
    words = re.findall(r"[A-Z0-9]+", raw)
    if "LEFT" in words or "RIGHT" in words:
        side = "L" if "LEFT" in words else "R"
        raw = re.sub(r"\b(LEFT|RIGHT)\b", " ", raw)
    abbr = re.search(r"\(([A-Z0-9_\- ]+)\)", raw)
    if abbr:
        raw = abbr.group(1)
    candidates = [(_norm(raw), side)]
    m = re.fullmatch(r"(.*?)[\s_\-]*(R|L)", raw.strip())
    m2 = re.fullmatch(r"(R|L)[\s_\-]*(.*)", raw.strip())
    if m and not side:
        candidates.append((_norm(m.group(1)), m.group(2)))
    if m2 and not side:
        candidates.append((_norm(m2.group(2)), m2.group(1)))
    for name, sd in candidates:
        for canon, syn in LANDMARK_NAMES.items():
            if name == canon or name in syn:
                return f"{canon}_{sd}" if sd else canon
    if m and not side and _norm(m.group(1)):
        return f"{_norm(m.group(1))}_{m.group(2)}"
    core = _norm(raw)
    return f"{core}_{side}" if side else core


@dataclass(frozen=True)
class Landmarks(Record):
    """Named points read from a file.

    Attributes
    ----------
    points : dict of str to (3,) float
        By canonical label (:func:`canonical`).
    path : str
        Where they were read from (for messages).
    system : str
        ``RAS``, ``LPS`` or ``""`` (not stated in the file).
    labels : dict of str to str
        Canonical label -> the label as written in the file.
    note : str
        What :func:`place_landmarks` did to them (empty before).
    """

    points: dict[str, np.ndarray]
    path: str = ""
    system: str = ""
    labels: dict[str, str] = field(default_factory=dict)
    note: str = ""

    def get(self, name: str, side: str = "") -> np.ndarray | None:
        """The point ``name`` (with ``_L``/``_R`` of ``side`` when only that exists)."""
        if name in self.points:
            return self.points[name]
        if side and f"{name}_{side[0].upper()}" in self.points:
            return self.points[f"{name}_{side[0].upper()}"]
        return None

    def find_set(self, sets: Sequence[Sequence[str]], side: str = "") -> tuple[str, ...] | None:
        """The first set of labels that all exist (with the side's suffix where needed)."""
        for want in sets:
            if all(self.get(w, side) is not None for w in want):
                return tuple(want)
        return None

    def merged(self, other: Landmarks) -> Landmarks:
        """Both files' landmarks (``other``'s win on a repeated label)."""
        return Landmarks(points={**self.points, **other.points},
                         path=", ".join(p for p in (self.path, other.path) if p),
                         system=self.system or other.system,
                         labels={**self.labels, **other.labels}, note=self.note or other.note)


def _add(points: dict, labels: dict, label: str, xyz: Iterable[float | str], path: Path
         ) -> None:
    try:
        p = np.array([float(v) for v in xyz], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{path}: landmark {label!r} has coordinates that are not numbers"
                         ) from None
    if p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"{path}: landmark {label!r} needs three finite coordinates")
    if not label.strip():
        raise InputError(f"{path}: a landmark has no label")
    key = canonical(label)
    if key in points:
        raise InputError(f"{path}: landmark {label!r} is given twice")
    points[key] = p
    labels[key] = label


def _read_mrk_json(path: Path) -> tuple[dict, dict, str]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: not a readable markups JSON file ({e})") from None
    markups = doc.get("markups") if isinstance(doc, dict) else None
    if not isinstance(markups, list):
        raise InputError(f"{path}: no 'markups' list (is this a 3D Slicer .mrk.json file?)")
    points: dict = {}
    labels: dict = {}
    systems = set()
    for mk in markups:
        systems.add(str(mk.get("coordinateSystem", "LPS")).upper())
        for cp in mk.get("controlPoints", []) or []:
            if cp.get("positionStatus", "defined") != "defined":
                continue
            _add(points, labels, str(cp.get("label", "")), cp.get("position", ()), path)
    if len(systems) > 1:
        raise InputError(f"{path}: markups in different coordinate systems "
                         f"({', '.join(sorted(systems))})")
    return points, labels, (systems.pop() if systems else "")


def _read_csv(path: Path) -> tuple[dict, dict, str]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read the landmark file ({e})") from None
    system = ""
    rows = []
    for line in text.splitlines():
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = re.match(r"#\s*CoordinateSystem\s*=\s*(\S+)", s, re.IGNORECASE)
            if m:
                system = {"0": "RAS", "1": "LPS"}.get(m.group(1), m.group(1).upper())
            continue
        rows.append(next(csv.reader([s])))
    points: dict = {}
    labels: dict = {}
    fcsv = path.suffix.lower() == ".fcsv"
    for i, row in enumerate(rows):
        cells = [c.strip() for c in row]
        if fcsv:
            if len(cells) < 12:
                raise InputError(f"{path}: line {i + 1} has {len(cells)} columns; a .fcsv "
                                 "line has id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,...")
            _add(points, labels, cells[11], cells[1:4], path)
            continue
        if len(cells) < 4:
            raise InputError(f"{path}: line {i + 1} has {len(cells)} columns; expected "
                             "label,x,y,z")
        try:
            [float(c) for c in cells[1:4]]
        except ValueError:
            if i == 0:
                continue  # a header line
            raise InputError(f"{path}: line {i + 1}: the coordinates of {cells[0]!r} are not "
                             "numbers") from None
        _add(points, labels, cells[0], cells[1:4], path)
    return points, labels, system


def read_landmarks(path: str | os.PathLike[str]) -> Landmarks:
    """Read a landmark file (``.mrk.json``, ``.fcsv``, or a ``label,x,y,z`` CSV).

    Raises
    ------
    InputError
        The file is missing, unreadable, malformed, or holds no landmark.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: landmark file not found")
    name = p.name.lower()
    if name.endswith(".json"):
        points, labels, system = _read_mrk_json(p)
    elif name.endswith((".fcsv", ".csv", ".txt")):
        points, labels, system = _read_csv(p)
    else:
        raise InputError(f"{p}: unknown landmark format (use .mrk.json, .fcsv or a "
                         "label,x,y,z .csv)")
    if not points:
        raise InputError(f"{p}: no landmarks in the file")
    return Landmarks(points=points, path=str(p), system=system, labels=labels)


def place_landmarks(marks: Landmarks, bones: Mapping[str, Surface],
                    tolerance: float = _ON_BONE) -> Landmarks:
    """Check the landmarks lie on the bones; apply RAS <-> LPS if that puts them there.

    A file may hold landmarks of bones the model does not have (the other side's, a
    neighbour's): the convention that puts more surface landmarks within ``tolerance`` of the
    bones wins, and at least one must.

    Parameters
    ----------
    marks : Landmarks
    bones : mapping of str to Surface
        The bones the landmarks belong to.
    tolerance : float
        mm.

    Returns
    -------
    Landmarks
        ``note`` says how many lie on the bones and whether they were converted.

    Raises
    ------
    InputError
        No landmark lies on the bones in either convention.
    """
    from scipy.spatial import cKDTree

    on = [k for k in marks.points if k.split("_")[0] not in _INSIDE]
    if not on:
        return marks
    pts = np.stack([marks.points[k] for k in on])
    tree = cKDTree(np.concatenate([b.points for b in bones.values()]))
    flip = np.array([-1.0, -1.0, 1.0])
    d0, d1 = tree.query(pts)[0], tree.query(pts * flip)[0]
    n0, n1 = int((d0 <= tolerance).sum()), int((d1 <= tolerance).sum())
    if max(n0, n1) == 0:
        raise InputError(f"{marks.path}: no landmark lies within {tolerance:g} mm of the "
                         f"bones (the nearest {d0.min():.0f} mm away, {d1.min():.0f} mm with "
                         "x and y negated); they must be in the bones' coordinates (mm)")
    if n0 >= n1:
        return Landmarks(marks.points, marks.path, marks.system, marks.labels,
                         note=f"{n0} of {len(on)} on the bones (within {tolerance:g} mm; "
                              f"median {np.median(d0[d0 <= tolerance]):.1f} mm)")
    other = {"RAS": "LPS", "LPS": "RAS"}.get(marks.system, "the other convention")
    return Landmarks({k: v * flip for k, v in marks.points.items()}, marks.path,
                     marks.system, marks.labels,
                     note=f"converted from {marks.system or 'their'} coordinates to {other} "
                          f"(x and y negated): then {n1} of {len(on)} on the bones (within "
                          f"{tolerance:g} mm; median {np.median(d1[d1 <= tolerance]):.1f} mm)")


def missing_landmarks(marks: Landmarks, sets: Sequence[Sequence[str]], side: str,
                      what: str) -> str:
    """The message for a frame ``what`` whose landmark ``sets`` the file does not complete:
    what it needs and what the file has."""
    have = ", ".join(marks.labels.get(k, k) for k in sorted(marks.points)) or "none"
    need = " or ".join("+".join(s) for s in sets)
    return (f"{marks.path}: the {what} frame needs the landmarks {need} "
            f"(side {side or 'any'}); the file has {have}")
