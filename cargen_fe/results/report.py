"""Solve a model and report on it in one call (the pipeline's ``solve`` stage).

:func:`solve_and_report` runs FEBio on ``feb`` inside ``folder`` (on a copy of the model, so
every output lands in ``folder``), summarises the results and writes the summary files and
pictures there. It does not raise when FEBio ends abnormally: the returned summary's
``status`` says how the run ended (``"normal"``, ``"error_termination"``, ...).

Examples
--------
>>> from cargen_fe.results.report import solve_and_report
>>> files, summary = solve_and_report("3_feb/model.feb", "4_solve")   # doctest: +SKIP
>>> summary["status"]                                                 # doctest: +SKIP
'normal'
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ..errors import CargenError
from ..febio.runner import run_febio
from .locate import ResultSet, load_results
from .outputs import summarise_results, write_outputs
from .tables import format_table

__all__ = ["solve_and_report"]


def solve_and_report(feb: str | os.PathLike[str], folder: str | os.PathLike[str], *,
                     febio: str | None = None, timeout: float | None = None,
                     progress: Callable[[str], None] | None = None, pictures: bool = True,
                     vtu: bool = False) -> tuple[list[Path], dict]:
    """Run FEBio on ``feb`` in ``folder`` and summarise.

    Parameters
    ----------
    feb : path-like
    folder : path-like
        Working folder; receives the model copy and every output.
    febio : str, optional
        FEBio executable (else ``FEBIO_PATH``, else ``febio4`` on ``PATH``).
    timeout : float, optional
        Time limit in seconds.
    progress : callable, optional
        Receives one-line progress messages.
    pictures, vtu : bool
        Render PNG pictures; export VTU.

    Returns
    -------
    files : list of Path
        Everything written in ``folder``.
    summary : dict
        :meth:`ResultsSummary.to_dict` plus ``"table"`` (the readable table) and
        ``"outputs"``.

    Raises
    ------
    FebioNotFoundError
        No FEBio.
    """
    folder = Path(folder)
    last = [-1.0]

    def on_time(t: float, final: float | None) -> None:
        if progress is None:
            return
        frac = t / final if final else None
        if frac is not None and frac < 1.0 and frac - last[0] < 0.1:
            return
        last[0] = frac if frac is not None else last[0]
        of = f" of {final:g} ({100 * frac:.0f}%)" if frac is not None else ""
        progress(f"[solve] FEBio t = {t:g}{of}")

    result = run_febio(feb, febio=febio, timeout=timeout, workdir=folder,
                       progress=on_time)
    if progress is not None:
        progress(f"[solve] {result.message}")
    try:
        rs = load_results(result.feb)
    except CargenError as exc:
        rs = ResultSet(folder=result.workdir, stem=result.feb.stem, plot=None, info=None,
                       notes=(f"results not readable: {exc}",))
    summary = summarise_results(rs, run=result.to_dict())
    outputs = write_outputs(summary, rs, result.workdir, pictures=pictures, vtu=vtu)
    files = [result.feb, result.stdout_path]
    files += [p for p in (result.log_path, result.plot_path) if p is not None]
    if rs.info is not None:
        files += [rs.folder / s.file for s in rs.info.logfiles
                  if s.file and (rs.folder / s.file).exists()]
    files += [outputs.json, outputs.csv, *outputs.pictures, *outputs.vtu]
    d = summary.to_dict()
    d["table"] = format_table(summary)
    d["outputs"] = outputs.to_dict()
    return list(dict.fromkeys(files)), d
