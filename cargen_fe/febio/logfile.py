"""Readers for FEBio's text outputs: logfile data files and the main ``.log``.

A logfile data file (declared in the .feb's ``<Output><logfile>``, for example
``<element_data data="effective stress;sx" file="m_stress.txt" elem_set="humerus_cart"/>``)
holds one block per output step::

    *Step  = 1
    *Time  = 0.1
    *Data  = effective stress;sx
    109,0.0123,0.001
    110,...

The main ``.log`` is FEBio's run record: banner, model echo, one ``beginning time step`` /
``converged at time`` pair per step, error boxes, and ``N O R M A L   T E R M I N A T I O N``
or ``E R R O R   T E R M I N A T I O N`` at the end. :func:`parse_febio_log` extracts what a
run classification needs from it (or from captured standard output, which echoes the log).

Examples
--------
>>> from cargen_fe.febio.logfile import read_logfile
>>> stress = read_logfile("model_stress.txt")               # doctest: +SKIP
>>> ids, vm = stress.column("effective stress")             # last step  # doctest: +SKIP
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..errors import ResultsError
from ..records import Record

__all__ = [
    "LogBlock",
    "LogData",
    "FebioLog",
    "read_logfile",
    "parse_logfile",
    "read_febio_log",
    "parse_febio_log",
    "read_declared_logfiles",
]

def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class LogBlock:
    """One output step of a logfile data file.

    Parameters
    ----------
    step : int
        FEBio's step counter (0 for the initial state).
    time : float
    ids : (n,) int64
        Node, element or face ids (surface data: the surface's id).
    values : (n, k) float64
        One column per name in :attr:`LogData.columns`.
    """

    step: int
    time: float
    ids: np.ndarray
    values: np.ndarray


@dataclass(frozen=True, eq=False)
class LogData:
    """A parsed logfile data file.

    Parameters
    ----------
    path : Path
    columns : tuple of str
        Data names from the ``*Data`` line (``("ux", "uy", "uz")``).
    blocks : tuple of LogBlock
        One per step, in file order.
    kind : str
        ``"node"``, ``"element"``, ``"face"``, ``"surface"`` ... when known (from the .feb),
        else ``""``.
    set_name : str
        The node set, element set or surface the data was written for, when known.
    """

    path: Path
    columns: tuple[str, ...]
    blocks: tuple[LogBlock, ...]
    kind: str = ""
    set_name: str = ""

    @property
    def times(self) -> np.ndarray:
        """(s,) float64: time of each block."""
        return np.array([b.time for b in self.blocks], dtype=np.float64)

    @property
    def steps(self) -> np.ndarray:
        """(s,) int64: step number of each block."""
        return np.array([b.step for b in self.blocks], dtype=np.int64)

    def has(self, name: str) -> bool:
        return name in self.columns

    def index(self, name: str) -> int:
        try:
            return self.columns.index(name)
        except ValueError:
            raise KeyError(f"{self.path.name}: no column {name!r}; columns: "
                           f"{', '.join(self.columns)}") from None

    def column(self, name: str, block: int = -1) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(ids, values)`` of column ``name`` in block ``block`` (default: last).

        Returns
        -------
        ids : (n,) int64
        values : (n,) float64
        """
        if not self.blocks:
            raise KeyError(f"{self.path.name}: no data blocks")
        b = self.blocks[block]
        return b.ids, b.values[:, self.index(name)]

    def stacked(self, name: str) -> np.ndarray:
        """(s, n) float64: column ``name`` for every block (ids must not change)."""
        if not self.blocks:
            return np.zeros((0, 0))
        n0 = self.blocks[0].ids
        for b in self.blocks[1:]:
            if b.ids.shape != n0.shape or not np.array_equal(b.ids, n0):
                raise ResultsError(f"{self.path}: ids change between steps; use column()")
        j = self.index(name)
        return np.stack([b.values[:, j] for b in self.blocks])


_HEADER_RE = re.compile(r"^\*(\w+)\s*=\s*(.*?)\s*$")


def parse_logfile(text: str, path: str | os.PathLike[str] = "<text>", *, kind: str = "",
                  set_name: str = "", delim: str | None = None) -> LogData:
    """Parse the text of a logfile data file (see the module docstring).

    Parameters
    ----------
    text : str
    path : path-like
        Used in messages and kept on the result.
    kind, set_name : str
        Stored on the result (from the .feb declaration).
    delim : str, optional
        Field separator; by default commas and whitespace both separate.

    Raises
    ------
    ResultsError
        A block has rows of the wrong width or non-numeric values.
    """
    path = Path(path)
    blocks: list[LogBlock] = []
    columns: tuple[str, ...] | None = None
    head: dict[str, str] = {}
    rows: list[str] = []
    line_no = 0
    start_line = 0

    def flush() -> None:
        nonlocal columns
        if not head:
            if any(r.strip() for r in rows):
                raise ResultsError(f"{path}: data before the first '*Step' header "
                                   f"(line {start_line})")
            return
        cols = tuple(c.strip() for c in head.get("Data", "").split(";") if c.strip())
        if columns is None:
            columns = cols
        elif cols and cols != columns:
            raise ResultsError(f"{path}: line {start_line}: columns change from "
                               f"{';'.join(columns)} to {';'.join(cols)}")
        ids, vals = _parse_rows(rows, len(columns or ()), path, start_line, delim)
        try:
            step = int(float(head.get("Step", "nan")))
        except ValueError:
            step = len(blocks)
        try:
            time = float(head.get("Time", "nan"))
        except ValueError:
            time = float("nan")
        blocks.append(LogBlock(step=step, time=time, ids=_frozen(ids), values=_frozen(vals)))

    for line in text.splitlines():
        line_no += 1
        if line.startswith("*"):
            m = _HEADER_RE.match(line)
            if m is None:
                continue
            key, value = m.group(1), m.group(2)
            if key == "Step":
                if head or rows:
                    flush()
                head, rows, start_line = {}, [], line_no
            head[key] = value
        elif line.strip():
            if not rows:
                start_line = start_line or line_no
            rows.append(line)
    if head or rows:
        flush()
    return LogData(path=path, columns=columns or (), blocks=tuple(blocks), kind=kind,
                   set_name=set_name)


def _parse_rows(rows: list[str], k: int, path: Path, line: int,
                delim: str | None) -> tuple[np.ndarray, np.ndarray]:
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, k), dtype=np.float64)
    text = "\n".join(rows)
    if delim and delim.strip():
        text = text.replace(delim, " ")
    else:
        text = text.replace(",", " ")
    width = k + 1
    flat = None
    try:
        tokens = text.split()
        if len(tokens) == len(rows) * width:
            flat = np.array(tokens, dtype=np.float64)
    except ValueError:
        flat = None
    if flat is None:
        # slow path: find the offending row for a useful message
        out = []
        for i, r in enumerate(rows):
            parts = (r.replace(delim, " ") if delim and delim.strip()
                     else r.replace(",", " ")).split()
            if len(parts) != width:
                raise ResultsError(f"{path}: block at line {line}: row {i + 1} has "
                                   f"{len(parts)} fields, expected {width} (id + {k} values): "
                                   f"{r.strip()[:80]!r}")
            try:
                out.append([float(x) for x in parts])
            except ValueError:
                raise ResultsError(f"{path}: block at line {line}: row {i + 1} is not "
                                   f"numeric: {r.strip()[:80]!r}") from None
        flat = np.array(out, dtype=np.float64).ravel()
    table = flat.reshape(len(rows), width)
    return table[:, 0].astype(np.int64), np.ascontiguousarray(table[:, 1:])


def _read_text(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise ResultsError(f"{path}: {what} not found") from None
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read {what}: {exc}") from None


def read_logfile(path: str | os.PathLike[str], *, kind: str = "", set_name: str = "",
                 delim: str | None = None) -> LogData:
    """Read a logfile data file; see :func:`parse_logfile`.

    Raises
    ------
    ResultsError
        The file is missing or malformed.
    """
    path = Path(path)
    return parse_logfile(_read_text(path, "logfile"), path, kind=kind, set_name=set_name,
                         delim=delim)


# --- the main .log -----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FebioLog(Record):
    """What a run's ``.log`` (or its standard output) says about how it went.

    Parameters
    ----------
    termination : {"normal", "error"} or None
        From the ``T E R M I N A T I O N`` line; None when the text has none (still running,
        killed, crashed, or an input error).
    version : str or None
        FEBio version from the banner.
    input_failed : bool
        ``Reading file ... FAILED!`` was printed (the .feb did not parse).
    converged_times : (s,) float64
        ``converged at time`` values in order.
    failed_times : (f,) float64
        ``failed to converge at time`` values in order.
    started_times : (b,) float64
        ``beginning time step n : t`` values in order.
    errors : tuple of str
        Messages of the ERROR boxes, in order, repeats removed.
    warnings : tuple of str
        Messages of the WARNING boxes, repeats removed.
    negative_jacobians : int
        Largest count in ``N negative jacobians detected`` (0 when none).
    negative_jacobian_elements : (e,) int64
        Element ids FEBio named (only printed with ``-output_negative_jacobians``).
    max_retries_reached, max_reformations_reached : bool
    time_steps_completed, total_iterations, total_reformations, total_rhs : int or None
        From the closing statistics.
    elapsed_seconds : float or None
        ``Total elapsed time`` in seconds.
    """

    termination: str | None
    version: str | None = None
    input_failed: bool = False
    converged_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    failed_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    started_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    errors: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    negative_jacobians: int = 0
    negative_jacobian_elements: np.ndarray = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64))
    max_retries_reached: bool = False
    max_reformations_reached: bool = False
    time_steps_completed: int | None = None
    total_iterations: int | None = None
    total_reformations: int | None = None
    total_rhs: int | None = None
    elapsed_seconds: float | None = None

    JSON_EXTRA: ClassVar[tuple[str, ...]] = ("last_converged_time", "last_failed_time")

    @property
    def last_converged_time(self) -> float:
        """Time of the last converged step (0.0 when none)."""
        return float(self.converged_times[-1]) if self.converged_times.size else 0.0

    @property
    def last_failed_time(self) -> float | None:
        return float(self.failed_times[-1]) if self.failed_times.size else None



_NUM = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?nan|[-+]?inf)"
_RE = {
    "normal": re.compile(r"N\s?O\s?R\s?M\s?A\s?L\s+T\s?E\s?R\s?M\s?I\s?N\s?A\s?T\s?I\s?O\s?N"),
    "error": re.compile(r"E\s?R\s?R\s?O\s?R\s+T\s?E\s?R\s?M\s?I\s?N\s?A\s?T\s?I\s?O\s?N"),
    "version": re.compile(r"^\s*version\s+(\d+\.\d+(?:\.\d+)?)", re.M),
    "version2": re.compile(r"FEBio version\s*=\s*(\d+\.\d+(?:\.\d+)?)"),
    "input_failed": re.compile(r"Reading file .*?FAILED", re.S),
    "converged": re.compile(r"converged at time\s*:\s*" + _NUM),
    "failed": re.compile(r"failed to converge at time\s*:\s*" + _NUM),
    "begin": re.compile(r"beginning time step\s+\d+\s*:\s*" + _NUM),
    "negjac": re.compile(r"(\d+)\s+negative jacobians? detected", re.I),
    "negjac_el": re.compile(r"egative jacobian (?:was )?detected at element\s+(\d+)", re.I),
    "negjac_el2": re.compile(r"egative jacobian detected at integration point \d+ of element "
                             r"(\d+)", re.I),
    "retries": re.compile(r"Max\.? nr of retries reached", re.I),
    "reforms": re.compile(r"Max\.? nr of reformations reached", re.I),
    "steps": re.compile(r"Number of time steps completed\s*\.*\s*:\s*(\d+)"),
    "iters": re.compile(r"Total number of equilibrium iterations\s*\.*\s*:\s*(\d+)"),
    "reformations": re.compile(r"Total number of stiffness reformations\s*\.*\s*:\s*(\d+)"),
    "rhs": re.compile(r"Total number of right hand evaluations\s*\.*\s*:\s*(\d+)"),
    "elapsed": re.compile(r"Total elapsed time\s*\.*\s*:\s*[\d:]+\s*\(\s*" + _NUM + r"\s*sec"),
    "box": re.compile(r"^\s*\*{20,}\s*\n\s*\*\s*(FATAL ERROR|ERROR|WARNING)\s*\*\s*\n"
                      r"((?:\s*\*[^\n]*\n)*?)\s*\*{20,}", re.M),
}
_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b\][^\x07]*\x07")


def _floats(rx: re.Pattern, text: str) -> np.ndarray:
    return np.array([float(m) for m in rx.findall(text)], dtype=np.float64)


def _last_int(rx: re.Pattern, text: str) -> int | None:
    found = rx.findall(text)
    return int(found[-1]) if found else None


def _dedupe(items: list[str]) -> tuple[str, ...]:
    seen: dict[str, None] = {}
    for it in items:
        seen.setdefault(it, None)
    return tuple(seen)


def parse_febio_log(text: str) -> FebioLog:
    """Parse the text of an FEBio ``.log`` or of its captured standard output.

    Parameters
    ----------
    text : str

    Returns
    -------
    FebioLog
    """
    text = _ANSI.sub("", text.replace("\r\n", "\n").replace("\r", "\n"))
    termination = None
    # the last termination line wins (a restarted run appends to the log)
    last_normal = max((m.start() for m in _RE["normal"].finditer(text)), default=-1)
    last_error = max((m.start() for m in _RE["error"].finditer(text)), default=-1)
    if last_normal >= 0 or last_error >= 0:
        termination = "normal" if last_normal > last_error else "error"
    errors: list[str] = []
    warnings: list[str] = []
    for m in _RE["box"].finditer(text):
        lines = [ln.strip().strip("*").strip() for ln in m.group(2).splitlines()]
        msg = " ".join(ln for ln in lines if ln)
        (warnings if m.group(1) == "WARNING" else errors).append(msg)
    ver = _RE["version"].search(text) or _RE["version2"].search(text)
    negs = [int(x) for x in _RE["negjac"].findall(text)]
    els = [int(x) for x in _RE["negjac_el"].findall(text)]
    els += [int(x) for x in _RE["negjac_el2"].findall(text)]
    elapsed = _RE["elapsed"].findall(text)
    return FebioLog(
        termination=termination,
        version=ver.group(1) if ver else None,
        input_failed=bool(_RE["input_failed"].search(text)),
        converged_times=_frozen(_floats(_RE["converged"], text)),
        failed_times=_frozen(_floats(_RE["failed"], text)),
        started_times=_frozen(_floats(_RE["begin"], text)),
        errors=_dedupe(errors),
        warnings=_dedupe(warnings),
        negative_jacobians=max(negs, default=0),
        negative_jacobian_elements=_frozen(np.unique(np.array(els, dtype=np.int64))),
        max_retries_reached=bool(_RE["retries"].search(text)),
        max_reformations_reached=bool(_RE["reforms"].search(text)),
        time_steps_completed=_last_int(_RE["steps"], text),
        total_iterations=_last_int(_RE["iters"], text),
        total_reformations=_last_int(_RE["reformations"], text),
        total_rhs=_last_int(_RE["rhs"], text),
        elapsed_seconds=float(elapsed[-1]) if elapsed else None,
    )


def read_febio_log(path: str | os.PathLike[str]) -> FebioLog:
    """Read and parse an FEBio ``.log``; see :func:`parse_febio_log`.

    Raises
    ------
    ResultsError
        The file is missing or unreadable.
    """
    return parse_febio_log(_read_text(Path(path), "FEBio log"))


def read_declared_logfiles(specs, folder: str | os.PathLike[str], *,
                           missing_ok: bool = True) -> Mapping[str, LogData]:
    """Read the logfile data files a .feb declares.

    Parameters
    ----------
    specs : iterable of LogfileSpec
        From :func:`cargen_fe.febio.febfile.read_feb_info`.
    folder : path-like
        Where FEBio wrote them (the model's folder).
    missing_ok : bool
        Skip files that do not exist (a run that stopped early) instead of raising.

    Returns
    -------
    mapping of file name to LogData
    """
    out: dict[str, LogData] = {}
    folder = Path(folder)
    for spec in specs:
        p = folder / spec.file
        if not p.exists() and missing_ok:
            continue
        out[spec.file] = read_logfile(p, kind=spec.kind, set_name=spec.set_name,
                                      delim=spec.delim)
    return out
