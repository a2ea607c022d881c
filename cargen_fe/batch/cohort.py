"""A cohort: one row per subject, read from CSV or TOML and checked as a whole.

CSV: a header row, then one row per subject; blank lines and lines starting with ``#`` are
skipped, empty cells mean "not given". TOML: one ``[[subject]]`` table per subject with the
same keys (a subject's override columns may also be written as its own tables,
``[subject.<section>]``). A cohort may mix joints: a ``joint`` column names each subject's
(default: the command's ``--joint``, else the hip). Examples of both formats: the docs'
cohort tutorial (``docs/tutorials/cohort.md``)::

    id,joint,humerus,scapula,units,humeral.delta
    s01,shoulder,s01/humerus.stl,s01/scapula.stl,,4.5

=================  ==========================================================================
column             meaning
=================  ==========================================================================
``id``             the subject's name and folder (``OUTDIR/<id>/``): letters, digits, ``._-``
``joint``          ``hip`` or ``shoulder`` (as ``run --joint``)
bone columns       the joint's bone files by name (:attr:`cargen_fe.joints.Joint.bones`;
                   required: its head's and its socket's bone), and the secondary bone of a
                   gap layer its model may hold (as ``run --sacrum``)
``params``         a parameter TOML (applied over the command's parameters; the joint's
                   tables and ``[sacroiliac]``), or a preset name (``paper``) as ``run
                   --params``
``scenario``       a scenario TOML (applied over the command's scenario)
``units``          ``auto``, ``mm``, ``cm`` or ``m`` (as ``run --units``)
``backend``        ``tetgen`` or ``ftetwild`` (as ``run --backend``)
``layers``         cartilage element layers (as ``run --layers``)
``cartilage_cell`` ``penta6`` or ``tet4`` (as ``run --cartilage-cell``)
``body_mass_kg``   the subject's body mass (kg), for the load cases of ``batch --load``
                   (in % body weight)
``landmarks``      a landmark file for the subject's frames (as ``run --landmarks``)
``SECTION.KEY``    one parameter or scenario value (as ``run --set``), e.g. ``humeral.delta``,
                   ``sacroiliac.delta``, ``load.displacement``
=================  ==========================================================================

Relative paths are relative to the cohort file's folder. Every problem of the file (missing
or empty files, duplicate or malformed ids, unknown columns, bad values, unreadable
parameter or scenario files) is collected into one :class:`CohortError`, so a cohort is
either taken whole or refused before anything starts.
"""

from __future__ import annotations

import csv
import os
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..cartilage.params import PRESETS
from ..errors import CargenError, InputError
from ..joints import JOINTS, get_joint
from ..loads.joint_load import check_body_mass
from ..pipeline import Changes, PipelineOptions, with_values
from ..records import Record

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - python 3.10
    import tomli as tomllib

__all__ = ["Subject", "Cohort", "CohortError", "load_cohort", "subject_options",
           "cohort_options", "COLUMNS", "RESERVED_NAMES"]

#: The bone columns: every bone of every joint's model.
BONE_COLUMNS = tuple(dict.fromkeys(
    b for j in JOINTS.values()
    for b in (*j.bones, *(g.secondary for g in j.gap_layers if g.in_joint_model))))
#: The named columns (``SECTION.KEY`` override columns come on top).
COLUMNS = ("id", "joint", *BONE_COLUMNS, "params", "scenario", "units", "backend", "layers",
           "cartilage_cell", "body_mass_kg", "landmarks")
_FILES = (*BONE_COLUMNS, "params", "scenario", "landmarks")
_CHOICES = {"units": ("auto", "mm", "cm", "m"), "backend": ("tetgen", "ftetwild"),
            "cartilage_cell": ("penta6", "tet4")}
#: Names in ``OUTDIR`` that are not subject folders.
RESERVED_NAMES = ("cohort.csv", "cohort.json", "cohort.png", "batch.json")
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


class CohortError(InputError):
    """A cohort file with problems; ``problems`` lists every one of them."""

    def __init__(self, where: str, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        n = len(self.problems)
        super().__init__(f"{where}: {n} problem{'s' if n != 1 else ''}; nothing was started:\n"
                         + "\n".join(f"  {p}" for p in self.problems))


@dataclass(frozen=True)
class Subject(Record):
    """One row of a cohort (paths absolute).

    Attributes
    ----------
    id : str
    joint : str
    bones : tuple of (str, Path)
        The bone files by the joint's bone names, in the model's order (a ``sacrum`` adds
        the sacroiliac layer, as ``run --sacrum``).
    params, scenario : Path or None
        TOML files applied over the command's parameters / scenario.
    preset : str or None
        A named parameter set (:data:`cargen_fe.cartilage.params.PRESETS`) instead of a
        ``params`` file; it replaces the command's cartilage parameters.
    units, backend, cartilage_cell : str or None
    layers : int or None
    overrides : tuple of (str, value)
        ``SECTION.KEY`` values, in column order.
    body_mass_kg : float or None
    landmarks : Path or None
    where : str
        Where the row is in the cohort file (``row 4``, ``subject 3``), for messages.
    """

    id: str
    joint: str
    bones: tuple[tuple[str, Path], ...]
    params: Path | None = None
    scenario: Path | None = None
    units: str | None = None
    backend: str | None = None
    layers: int | None = None
    cartilage_cell: str | None = None
    overrides: tuple[tuple[str, Any], ...] = ()
    where: str = ""
    preset: str | None = None
    body_mass_kg: float | None = None
    landmarks: Path | None = None


@dataclass(frozen=True)
class Cohort(Record):
    """The subjects of a cohort file, in file order."""

    path: Path | None
    subjects: tuple[Subject, ...]

    @property
    def ids(self) -> list[str]:
        """The subjects' ids in cohort order."""
        return [s.id for s in self.subjects]

    def __len__(self) -> int:
        return len(self.subjects)


# ----------------------------------------------------------------------------- reading
def _csv_rows(path: Path, problems: list[str]
              ) -> tuple[list[str], list[tuple[str, dict[str, Any]]]]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise CohortError(str(path), [f"cannot read the file: {exc}"]) from None
    numbered = [(i, line) for i, line in enumerate(text.splitlines(), start=1)
                if line.strip() and not line.lstrip().startswith("#")]
    if not numbered:
        raise CohortError(str(path), ["no header row and no subjects"])
    table = []
    for lineno, line in numbered:  # one record per line, so problems have line numbers
        try:
            table.append(next(csv.reader([line]), []))
        except csv.Error as exc:
            raise CohortError(str(path), [f"row {lineno}: not valid CSV: {exc}"]) from None
    header = [h.strip() for h in table[0]]
    seen: set[str] = set()
    for h in header:
        if not h:
            problems.append("header: an empty column name")
        elif h in seen:
            problems.append(f"header: column {h!r} appears twice")
        seen.add(h)
    rows = []
    for (lineno, _), cells in zip(numbered[1:], table[1:], strict=True):
        where = f"row {lineno}"
        if len(cells) > len(header):
            problems.append(f"{where}: {len(cells)} cells but the header has {len(header)} "
                            "columns")
        row = {h: c.strip() for h, c in zip(header, cells, strict=False) if h and c.strip()}
        rows.append((where, row))
    return [h for h in header if h], rows


def _flat(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        else:
            out[key] = v
    return out


def _toml_rows(path: Path, problems: list[str]
               ) -> tuple[list[str], list[tuple[str, dict[str, Any]]]]:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise CohortError(str(path), [f"cannot read the file: {exc}"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise CohortError(str(path), [f"not valid TOML: {exc}"]) from None
    for key in data:
        if key not in ("subject", "subjects"):
            problems.append(f"top level: unknown key or table {key!r} (use [[subject]] tables)")
    subjects = data.get("subject", data.get("subjects", []))
    if not isinstance(subjects, list) or not all(isinstance(s, dict) for s in subjects):
        raise CohortError(str(path), ["'subject' must be an array of tables ([[subject]])"])
    rows = [(f"subject {i}", _flat(s)) for i, s in enumerate(subjects, start=1)]
    return list(dict.fromkeys(k for _, r in rows for k in r)), rows


# ----------------------------------------------------------------------------- checking
def _check_override(joint: str, key: str, value: Any) -> str | None:
    """None when ``key = value`` is a valid value of a subject of ``joint``, else the
    problem."""
    try:
        with_values(PipelineOptions.for_joint(joint), {key: value}, where="column")
    except InputError as exc:
        return str(exc)
    return None


def _subject(where: str, row: dict[str, Any], base: Path, problems: list[str],
             default_joint: str) -> Subject | None:
    """A checked subject, or None (its problems appended)."""
    n0 = len(problems)
    sid = str(row.get("id", "")).strip()
    label = f"{where} ({sid})" if sid else where
    if not sid:
        problems.append(f"{where}: no id")
    elif not _ID.match(sid):
        problems.append(f"{label}: id {sid!r} is not a folder name (letters, digits, '.', "
                        "'_', '-'; at most 100 characters, not starting with '.' or '-')")
    elif sid.lower() in RESERVED_NAMES:
        problems.append(f"{label}: id {sid!r} is a name cargen-fe uses in OUTDIR")
    jname = str(row.get("joint") or default_joint).strip().lower()
    if jname not in JOINTS:
        problems.append(f"{label}: joint {jname!r}: use one of {', '.join(JOINTS)}")
        jname = default_joint
    joint = get_joint(jname)
    model_bones = (*joint.bones, *(g.secondary for g in joint.gap_layers if g.in_joint_model))
    files: dict[str, Path | None] = {}
    preset = None
    for col in _FILES:
        value = row.get(col)
        if col in BONE_COLUMNS and col not in model_bones:
            if value not in (None, ""):
                problems.append(f"{label}: column {col!r}: not a bone of the {jname} "
                                f"(its bones: {', '.join(model_bones)})")
            continue
        if value is None or value == "":
            if col in joint.bones:
                problems.append(f"{label}: no {col} file (the {jname}'s "
                                f"{joint.side(col).shape} bone)")
            files[col] = None
            continue
        if col == "params" and str(value) in PRESETS and not (base / str(value)).exists():
            files[col], preset = None, str(value)
            continue
        p = Path(os.path.expanduser(str(value)))
        # absolute, links not resolved: workers see the same paths, not the same links
        p = Path(os.path.abspath(p if p.is_absolute() else base / p))
        files[col] = p
        if not p.is_file():
            problems.append(f"{label}: {col} file {value!r} not found ({p})")
        elif p.stat().st_size == 0:
            problems.append(f"{label}: {col} file {p} is empty")
        elif col in ("params", "scenario"):
            try:
                change = Changes(params_file=p) if col == "params" else Changes(scenario_file=p)
                change.apply(PipelineOptions.for_joint(jname))
            except CargenError as exc:
                problems.append(f"{label}: {col}: {exc}")
    choices: dict[str, str | None] = {}
    for col, allowed in _CHOICES.items():
        v = row.get(col)
        choices[col] = None if v in (None, "") else str(v).strip().lower()
        if choices[col] is not None and choices[col] not in allowed:
            problems.append(f"{label}: {col} {v!r}: use one of {', '.join(allowed)}")
    layers = None
    if row.get("layers") not in (None, ""):
        try:
            layers = int(str(row["layers"]).strip())
            if layers < 1:
                raise ValueError
        except ValueError:
            problems.append(f"{label}: layers {row['layers']!r}: need a whole number >= 1")
    mass = None
    if row.get("body_mass_kg") not in (None, ""):
        try:
            mass = check_body_mass(str(row["body_mass_kg"]).strip())
        except InputError as exc:
            problems.append(f"{label}: {exc}")
    overrides = []
    for key, value in row.items():
        if key in COLUMNS:
            continue
        if "." not in key:
            continue  # an unknown column: reported once for the whole file
        problem = _check_override(jname, key, value)
        if problem:
            problems.append(f"{label}: {problem}")
        overrides.append((key, value))
    if len(problems) > n0:
        return None
    bones = tuple((b, f) for b in model_bones if (f := files.get(b)) is not None)
    return Subject(sid, jname, bones, files["params"], files["scenario"], choices["units"],
                   choices["backend"], layers, choices["cartilage_cell"], tuple(overrides),
                   where, preset, mass, files["landmarks"])


def load_cohort(path: str | os.PathLike[str], joint: str = "hip") -> Cohort:
    """Read and check a cohort file (``.csv``, or ``.toml``); ``joint`` is the joint of the
    subjects whose row names none.

    Raises
    ------
    CohortError
        Listing every problem found; no subject is returned when there is one.
    """
    p = Path(path)
    if not p.is_file():
        raise CohortError(str(p), ["cohort file not found"])
    problems: list[str] = []
    columns, rows = (_toml_rows if p.suffix.lower() == ".toml" else _csv_rows)(p, problems)
    if not rows:
        problems.append("no subjects")
    unknown = [c for c in columns if c not in COLUMNS and "." not in c]
    for c in unknown:
        problems.append(f"column {c!r}: unknown; columns are {', '.join(COLUMNS)} and "
                        "SECTION.KEY values such as head.delta or load.displacement")
    missing = [] if "id" in columns else ["id"]
    if rows and missing:
        problems.append("no 'id' column")
    base = Path(os.path.abspath(p)).parent
    subjects = [] if missing else [_subject(w, r, base, problems, joint) for w, r in rows]
    first: dict[str, str] = {}
    for where, row in rows:
        sid = str(row.get("id", "")).strip()
        key = sid.lower()  # folders differing only in case clash on some file systems
        if not sid:
            continue
        if key in first:
            problems.append(f"{where} ({sid}): duplicate id (first on {first[key]})")
        else:
            first[key] = where
    if problems:
        raise CohortError(str(p), problems)
    return Cohort(Path(os.path.abspath(p)), tuple(s for s in subjects if s is not None))


# ----------------------------------------------------------------------------- options
def subject_options(subject: Subject, base: PipelineOptions,
                    changes: Changes | None = None) -> PipelineOptions:
    """The pipeline options of one subject.

    Layered: the command's options (``base``: the defaults of its joint, ``--params``,
    ``--set`` and the named flags) when the subject's joint is the command's, else the
    subject's joint's defaults with the command's ``changes`` applied again; then the
    subject's ``params`` / ``scenario`` files (or preset), then its own columns. The mesh,
    solver and run choices are always the command's.
    """
    if subject.joint == base.joint:
        opt = base
    else:
        opt = replace(PipelineOptions.for_joint(subject.joint), bone_mesh=base.bone_mesh,
                      mesh=base.mesh, solve=base.solve, solver=base.solver, force=base.force)
        opt = replace(opt, cartilage=replace(opt.cartilage, units=base.cartilage.units))
        opt = (changes or Changes()).apply(opt)
    if subject.preset is not None:
        opt = replace(opt, cartilage=replace(opt.cartilage, params=PRESETS[subject.preset]()))
    opt = Changes(subject.params, subject.scenario, subject.overrides).apply(opt)
    cartilage = replace(opt.cartilage, units=subject.units or opt.cartilage.units)
    mesh = opt.mesh
    if subject.backend is not None:
        mesh = replace(mesh, backend=subject.backend)
    if subject.layers is not None:
        mesh = replace(mesh, layers=subject.layers)
    if subject.cartilage_cell is not None:
        mesh = replace(mesh, cell_type=subject.cartilage_cell)
    load = opt.load
    if subject.body_mass_kg is not None:
        load = replace(load, body_mass_kg=subject.body_mass_kg)
    if subject.landmarks is not None:
        load = replace(load, landmarks=(*load.landmarks, subject.landmarks))
    load.check(subject.joint)
    return replace(opt, cartilage=cartilage, mesh=mesh, load=load)


def cohort_options(cohort: Cohort, base: PipelineOptions,
                   changes: Changes | None = None) -> list[PipelineOptions]:
    """:func:`subject_options` of every subject.

    Raises
    ------
    CohortError
        Listing every subject whose values do not combine with ``base``.
    """
    out, problems = [], []
    for s in cohort.subjects:
        try:
            out.append(subject_options(s, base, changes))
        except CargenError as exc:
            problems.append(f"{s.where} ({s.id}): {exc}")
    if problems:
        raise CohortError(str(cohort.path or "cohort"), problems)
    return out
