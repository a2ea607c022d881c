"""Find and load a result set: the plot file, its model, logfiles and the run's log.

``load_results`` accepts a results folder, an ``.xplt`` or a ``.feb``. From the model it
reads the declared logfiles; from the ``.log`` (or the runner's captured
``<stem>.stdout.txt`` when there is no log) it classifies how the run ended.

Examples
--------
>>> from cargen_fe.results.locate import load_results
>>> rs = load_results("runs/hip01")                 # doctest: +SKIP
>>> rs.outcome.status, rs.plot.n_states             # doctest: +SKIP
('normal', 11)
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError, ResultsError
from ..febio.febfile import FebInfo, read_feb_info
from ..febio.logfile import LogData, read_declared_logfiles
from ..febio.runner import NORMAL, RunOutcome, classify_run
from ..febio.xplt import PlotFile, read_xplt

__all__ = ["ResultSet", "find_result_files", "load_results"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class ResultSet:
    """Everything known about one run's results.

    Parameters
    ----------
    folder : Path
    stem : str
        The model's file stem (``model`` for ``model.feb``).
    plot : PlotFile or None
        None when FEBio wrote no plot file (input error, early failure).
    info : FebInfo or None
        None when the .feb is not beside the results.
    logfiles : mapping of str to LogData
    outcome : RunOutcome or None
        From the log; None when there is no log either.
    notes : tuple of str
        What looked odd (stale files, a truncated plot file).
    """

    folder: Path
    stem: str
    plot: PlotFile | None
    info: FebInfo | None
    logfiles: Mapping[str, LogData] = field(default_factory=dict)
    outcome: RunOutcome | None = None
    notes: tuple[str, ...] = ()


def find_result_files(path: str | os.PathLike[str]) -> tuple[Path, Path | None, Path | None]:
    """Resolve ``path`` to ``(folder/stem base, plot file or None, .feb or None)``.

    Raises
    ------
    InputError
        ``path`` does not exist, or a folder is ambiguous or holds no results.
    """
    p = Path(path).expanduser()
    if not p.exists():
        raise InputError(f"{p}: no such file or folder")
    if p.is_file():
        if p.suffix.lower() == ".xplt":
            feb = p.with_suffix(".feb")
            return p.with_suffix(""), p, feb if feb.is_file() else None
        if p.suffix.lower() == ".feb":
            info = read_feb_info(p)
            return p.with_suffix(""), info.plot_file if info.plot_file.exists() else None, p
        raise InputError(f"{p}: expected a results folder, an .xplt or a .feb")
    plots = sorted(p.glob("*.xplt"))
    if len(plots) == 1:
        feb = plots[0].with_suffix(".feb")
        return plots[0].with_suffix(""), plots[0], feb if feb.is_file() else None
    if len(plots) > 1:
        raise InputError(f"{p}: {len(plots)} plot files ({', '.join(x.name for x in plots)}); "
                         f"pass the one to report")
    febs = sorted(p.glob("*.feb"))
    if len(febs) == 1:
        return febs[0].with_suffix(""), None, febs[0]
    logs = sorted(p.glob("*.log"))
    if len(logs) == 1:
        return logs[0].with_suffix(""), None, None
    raise InputError(f"{p}: no FEBio results here (no .xplt, and not exactly one .feb or .log)")


def load_results(path: str | os.PathLike[str]) -> ResultSet:
    """Load the results at ``path`` (a folder, an ``.xplt`` or a ``.feb``).

    A plot file of a run that did not end normally is read leniently (a truncated last
    state is dropped); otherwise truncation is an error.

    Raises
    ------
    InputError
        Nothing to report at ``path``.
    ResultsError
        The plot file is unreadable.
    """
    base, plot_path, feb = find_result_files(path)
    folder, stem = base.parent, base.name
    notes: list[str] = []
    info = read_feb_info(feb) if feb is not None else None
    log_path = info.log_file if info is not None else base.with_suffix(".log")
    log_text = log_path.read_text(encoding="utf-8", errors="replace") \
        if log_path.is_file() else None
    out_text = None
    for name in (f"{stem}.stdout.txt", f"{stem}.stdout"):  # the runner's, a shell redirect
        if (folder / name).is_file():
            out_text = (folder / name).read_text(encoding="utf-8", errors="replace")
            break
    outcome = None
    if log_text is not None or out_text is not None:
        outcome = classify_run(log_text, out_text,
                               final_time=info.final_time if info is not None else None)
    if plot_path is not None and outcome is not None and outcome.status == "input_error":
        notes.append(f"{plot_path.name} is left from an earlier run (this run did not read "
                     f"its input); ignored")
        plot_path = None
    if plot_path is not None and feb is not None and log_path.is_file():
        if plot_path.stat().st_mtime + 2 < feb.stat().st_mtime:
            notes.append(f"{plot_path.name} is older than {feb.name}: the model changed "
                         f"after these results were computed")
    plot = None
    if plot_path is not None:
        lenient = outcome is not None and outcome.status != NORMAL
        plot = read_xplt(plot_path, strict=not lenient)
    elif outcome is None:
        raise ResultsError(f"{base}: no plot file and no log to report")
    logfiles: Mapping[str, LogData] = {}
    if info is not None:
        logfiles = read_declared_logfiles(info.logfiles, folder)
    for n in notes:
        logger.warning("%s", n)
    return ResultSet(folder=folder, stem=stem, plot=plot, info=info, logfiles=logfiles,
                     outcome=outcome, notes=tuple(notes))
