"""A cohort: one row per subject, read from CSV or TOML and checked as a whole.

CSV: a header row, then one row per subject; blank lines and lines starting with ``#`` are
skipped, empty cells mean "not given"::

    id,femur,pelvis,units,femoral.delta
    s01,s01/femur.stl,s01/pelvis.stl,,
    s02,/data/s02_femur.stl,/data/s02_pelvis.stl,m,4.5

TOML: one ``[[subject]]`` table per subject with the same keys (a subject's override
columns may also be written as its own tables, ``[subject.femoral]``)::

    [[subject]]
    id = "s01"
    femur = "s01/femur.stl"
    pelvis = "s01/pelvis.stl"
    "femoral.delta" = 4.5

=================  ==========================================================================
column             meaning
=================  ==========================================================================
``id``             the subject's name and folder (``OUTDIR/<id>/``): letters, digits, ``._-``
``femur``          femur surface file (required)
``pelvis``         hemipelvis surface file (required)
``sacrum``         sacrum surface file (as ``run --sacrum``: the sacroiliac layer too)
``params``         a parameter TOML (applied over the command's parameters; hip tables and
                   ``[sacroiliac]``), or a preset name (``paper``) as ``run --params``
``scenario``       a scenario TOML (applied over the command's scenario)
``units``          ``auto``, ``mm``, ``cm`` or ``m`` (as ``run --units``)
``backend``        ``tetgen`` or ``ftetwild`` (as ``run --backend``)
``layers``         cartilage element layers (as ``run --layers``)
``cartilage_cell`` ``penta6`` or ``tet4`` (as ``run --cartilage-cell``)
``SECTION.KEY``    one parameter or scenario value (as ``run --set``), e.g. ``femoral.delta``,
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

from ..cartilage.gap_params import GAP_SECTIONS, GapParams, load_gap_params
from ..cartilage.params import PRESETS, HipParams
from ..cartilage.params import SECTIONS as PARAM_SECTIONS
from ..config import load_toml_overrides, override, sections
from ..errors import CargenError, InputError
from ..febio.scenario import Scenario
from ..pipeline import PipelineOptions
from ..records import Record

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - python 3.10
    import tomli as tomllib

__all__ = ["Subject", "Cohort", "CohortError", "load_cohort", "subject_options",
           "cohort_options", "COLUMNS", "RESERVED_NAMES"]

#: The named columns (``SECTION.KEY`` override columns come on top).
COLUMNS = ("id", "femur", "pelvis", "sacrum", "params", "scenario", "units", "backend",
           "layers", "cartilage_cell")
_REQUIRED = ("id", "femur", "pelvis")
_FILES = ("femur", "pelvis", "sacrum", "params", "scenario")
_CHOICES = {"units": ("auto", "mm", "cm", "m"), "backend": ("tetgen", "ftetwild"),
            "cartilage_cell": ("penta6", "tet4")}
#: Names in ``OUTDIR`` that are not subject folders.
RESERVED_NAMES = ("cohort.csv", "cohort.json", "cohort.png", "batch.json")
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
_SCENARIO_SECTIONS = tuple(sections(Scenario()))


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
    femur, pelvis : Path
    sacrum : Path or None
        With a sacrum the subject also gets the sacroiliac layer (``run --sacrum``).
    params, scenario : Path or None
        TOML files applied over the command's parameters / scenario.
    preset : str or None
        A named parameter set (:data:`cargen_fe.cartilage.params.PRESETS`) instead of a
        ``params`` file; it replaces the command's cartilage parameters.
    units, backend, cartilage_cell : str or None
    layers : int or None
    overrides : tuple of (str, value)
        ``SECTION.KEY`` values, in column order.
    where : str
        Where the row is in the cohort file (``row 4``, ``subject 3``), for messages.
    """

    id: str
    femur: Path
    pelvis: Path
    sacrum: Path | None = None
    params: Path | None = None
    scenario: Path | None = None
    units: str | None = None
    backend: str | None = None
    layers: int | None = None
    cartilage_cell: str | None = None
    overrides: tuple[tuple[str, Any], ...] = ()
    where: str = ""
    preset: str | None = None


@dataclass(frozen=True)
class Cohort(Record):
    """The subjects of a cohort file, in file order."""

    path: Path | None
    subjects: tuple[Subject, ...]

    @property
    def ids(self) -> list[str]:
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
def _check_override(key: str, value: Any) -> str | None:
    """None when ``key = value`` is a valid parameter or scenario value, else the problem."""
    section = key.split(".", 1)[0]
    try:
        if section in PARAM_SECTIONS:
            override(HipParams(), {key: value}, what="parameter")
        elif section in GAP_SECTIONS:
            override(GapParams(), {key: value}, what="parameter")
        elif section in _SCENARIO_SECTIONS:
            override(Scenario(), {key: value}, what="scenario")
        else:
            return (f"column {key!r}: unknown section {section!r} (parameter sections "
                    f"{', '.join((*PARAM_SECTIONS, *GAP_SECTIONS))}; scenario sections "
                    f"{', '.join(_SCENARIO_SECTIONS)})")
    except InputError as exc:
        return str(exc)
    return None


def _subject(where: str, row: dict[str, Any], base: Path, problems: list[str]
             ) -> Subject | None:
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
    files: dict[str, Path | None] = {}
    preset = None
    for col in _FILES:
        value = row.get(col)
        if value is None or value == "":
            if col in _REQUIRED:
                problems.append(f"{label}: no {col} file")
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
        elif col == "params":
            try:
                _params_file(p, HipParams(), GapParams())
            except CargenError as exc:
                problems.append(f"{label}: params: {exc}")
        elif col == "scenario":
            try:
                override(Scenario(), load_toml_overrides(p), what=f"scenario {p}")
            except CargenError as exc:
                problems.append(f"{label}: scenario: {exc}")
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
    overrides = []
    for key, value in row.items():
        if key in COLUMNS:
            continue
        if "." not in key:
            continue  # an unknown column: reported once for the whole file
        problem = _check_override(key, value)
        if problem:
            problems.append(f"{label}: {problem}")
        overrides.append((key, value))
    if len(problems) > n0:
        return None
    assert files["femur"] is not None and files["pelvis"] is not None
    return Subject(sid, files["femur"], files["pelvis"], files["sacrum"], files["params"],
                   files["scenario"], choices["units"], choices["backend"], layers,
                   choices["cartilage_cell"], tuple(overrides), where, preset)


def load_cohort(path: str | os.PathLike[str]) -> Cohort:
    """Read and check a cohort file (``.csv``, or ``.toml``).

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
                        "SECTION.KEY values such as femoral.delta or load.displacement")
    missing = [c for c in _REQUIRED if c not in columns]
    if rows and missing:
        problems.append(f"no {', '.join(repr(c) for c in missing)} column")
    base = Path(os.path.abspath(p)).parent
    subjects = [] if missing else [_subject(w, r, base, problems) for w, r in rows]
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
def _params_file(path: Path, hip: HipParams, gap: GapParams) -> tuple[HipParams, GapParams]:
    """A parameter TOML (hip tables, ``[sacroiliac]``/``[pubic]``) applied over ``hip`` and
    ``gap``."""
    values = {k: v for k, v in load_toml_overrides(path).items()
              if k.split(".", 1)[0] not in GAP_SECTIONS}
    try:
        hip = override(hip, values, what="parameter")
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    return hip, load_gap_params(path, base=gap)


def subject_options(subject: Subject, base: PipelineOptions) -> PipelineOptions:
    """The pipeline options of one subject.

    Layered from the command's options (``base``: defaults, ``--params``, ``--set`` and the
    named flags), then the subject's ``params`` / ``scenario`` files, then its own columns.
    """
    params, gap = base.cartilage.params, base.cartilage.gap_params
    if subject.preset is not None:
        params = PRESETS[subject.preset]()
    if subject.params is not None:
        params, gap = _params_file(subject.params, params, gap)
    scenario = base.scenario
    if subject.scenario is not None:
        scenario = override(scenario, load_toml_overrides(subject.scenario),
                            what=f"scenario {subject.scenario}")
    own: dict[str, dict[str, Any]] = {"hip": {}, "gap": {}, "scenario": {}}
    for k, v in subject.overrides:
        section = k.split(".", 1)[0]
        own["hip" if section in PARAM_SECTIONS else "gap" if section in GAP_SECTIONS
            else "scenario"][k] = v
    params = override(params, own["hip"], what="parameter")
    gap = override(gap, own["gap"], what="parameter")
    scenario = override(scenario, own["scenario"], what="scenario")
    cartilage = replace(base.cartilage, params=params, gap_params=gap,
                        units=subject.units or base.cartilage.units)
    mesh = base.mesh
    if subject.backend is not None:
        mesh = replace(mesh, backend=subject.backend)
    if subject.layers is not None:
        mesh = replace(mesh, layers=subject.layers)
    if subject.cartilage_cell is not None:
        mesh = replace(mesh, cell_type=subject.cartilage_cell)
    return replace(base, cartilage=cartilage, mesh=mesh, scenario=scenario)


def cohort_options(cohort: Cohort, base: PipelineOptions) -> list[PipelineOptions]:
    """:func:`subject_options` of every subject.

    Raises
    ------
    CohortError
        Listing every subject whose values do not combine with ``base``.
    """
    out, problems = [], []
    for s in cohort.subjects:
        try:
            out.append(subject_options(s, base))
        except CargenError as exc:
            problems.append(f"{s.where} ({s.id}): {exc}")
    if problems:
        raise CohortError(str(cohort.path or "cohort"), problems)
    return out
