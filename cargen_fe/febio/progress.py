"""Live progress of an FEBio solve, read from its output line by line.

FEBio's console stream flushes after every message, so its standard output read through a
pipe arrives as it is written (its ``.log`` file, by contrast, is block-buffered). A
:class:`ProgressReader` is fed those lines (or the lines of a finished ``.log``) and turns
them into :class:`SolveProgress` snapshots, one per event:

============  ==========================================================================
event         FEBio line
============  ==========================================================================
``step``      ``===== beginning time step 7 : 0.35 =====`` (also each retry of a step)
``iteration`` the convergence norms of a Newton iteration
``augmentation``  ``........................ augmentation # 2``
``converged`` ``------- converged at time : 0.35``
``failed``    ``------- failed to converge at time : 0.4``
``retry``     ``Retrying time step. Retry attempt 1 of max 10``
``finished``  ``N O R M A L   T E R M I N A T I O N`` / ``E R R O R   T E R M I N A T I O N``
``tick``      none: :meth:`ProgressReader.tick` (elapsed time brought up to date)
============  ==========================================================================

The remaining time is estimated from the wall time per unit of model time over the last few
converged steps (the first step includes FEBio's set-up, later steps with more contact
are slower than early ones, so a short window follows the trend). :func:`describe` makes
one plain line of a snapshot, :func:`progress_bar` a one-line bar.

Examples
--------
>>> r = ProgressReader(final_time=1.0, clock=iter(range(100)).__next__)
>>> _ = r.feed("===== beginning time step 1 : 0.5 =====")
>>> r.feed("------- converged at time : 0.5").event
'converged'
>>> describe(r.state).split(";")[0]
'FEBio t = 0.5 of 1 (50%): step 1 converged (0 iterations, 0 reformations)'
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

from ..records import Record

__all__ = ["SolveProgress", "ProgressReader", "describe", "progress_bar", "clock_text",
           "STEP_EVENTS"]

#: Events that mark a time step's progress (what a line-per-event display shows).
STEP_EVENTS = ("converged", "failed", "retry", "finished")

_NUM = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
_BEGIN = re.compile(r"=====\s*beginning time step\s+(\d+)\s*:\s*" + _NUM)
_CONVERGED = re.compile(r"-------\s*converged at time\s*:\s*" + _NUM)
_FAILED = re.compile(r"-------\s*failed to converge at time\s*:\s*" + _NUM)
_RETRY = re.compile(r"Retrying time step\. Retry attempt\s+(\d+)\s+of max\s+(\d+)")
_REFORM = re.compile(r"^Reforming stiffness matrix: reformation #\d+")
_ITER = re.compile(r"^ (\d+)\s*$")
_AUG = re.compile(r"\.{5,}\s*augmentation #\s*(\d+)")
_EQS = re.compile(r"Nr of equations\s*\.*\s*:\s*(\d+)")
_NORM = re.compile(r"^\s+(\S.*?)\s+" + _NUM + r"\s+" + _NUM + r"\s+" + _NUM + r"\s*$")
_NORMAL = re.compile(r"N O R M A L\s+T E R M I N A T I O N")
_ERROR = re.compile(r"E R R O R\s+T E R M I N A T I O N")
_CTRL_STEPS = re.compile(r"^\s*time_steps\s*\.+\s*:\s*(\d+)")
_CTRL_SIZE = re.compile(r"^\s*step_size\s*\.+\s*:\s*" + _NUM)
_ESCAPES = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b\][^\x07]*\x07")


@dataclass(frozen=True)
class SolveProgress(Record):
    """Where an FEBio solve stands: one snapshot, made at each event.

    Attributes
    ----------
    event : str
        What just happened (see the module docstring).
    time : float
        Last converged model time (0 before the first step converged).
    final_time : float or None
        End time of the analysis, when known.
    step : int
        Number of the time step being solved (1-based; the same on its retries).
    step_time : float or None
        The time the current step aims at.
    iterations, reformations, augmentations : int
        Newton iterations, stiffness reformations and augmentations of the current step
        attempt (at a ``converged`` event: of the step that just converged).
    retries : int
        Retry of the current step (0 on its first attempt).
    steps_converged : int
    total_iterations, total_reformations : int
        Over the run so far, failed attempts included.
    convergence : float or None
        The largest ratio current / required of the energy and displacement norms at the
        last iteration (at most 1 when the iteration converged).
    equations : int or None
        Number of equations, from FEBio's first stiffness reformation.
    elapsed : float
        Wall-clock seconds since the reader started.
    remaining : float or None
        Estimated seconds left; None until a step converged (and when the final time is
        unknown).
    termination : {"normal", "error"} or None
        Once FEBio printed its termination line.
    """

    JSON_EXTRA: ClassVar[tuple[str, ...]] = ("fraction",)

    event: str
    time: float = 0.0
    final_time: float | None = None
    step: int = 0
    step_time: float | None = None
    iterations: int = 0  # of the current step attempt
    reformations: int = 0
    augmentations: int = 0
    retries: int = 0  # of the current step
    steps_converged: int = 0  # over the run so far
    total_iterations: int = 0
    total_reformations: int = 0
    convergence: float | None = None
    equations: int | None = None
    elapsed: float = 0.0
    remaining: float | None = None
    termination: str | None = None

    @property
    def fraction(self) -> float | None:
        """Time reached over the final time, in [0, 1]; None when the final time is unknown."""
        if not self.final_time or self.final_time <= 0:
            return None
        return min(1.0, max(0.0, self.time / self.final_time))


class ProgressReader:
    """Turns FEBio's output, fed line by line, into :class:`SolveProgress` events.

    Parameters
    ----------
    final_time : float, optional
        End time of the analysis (the runner reads it from the ``.feb``); without it the
        reader takes ``time_steps`` x ``step_size`` from the control data a ``.log`` echoes.
    clock : callable
        Returns seconds (default :func:`time.monotonic`); tests pass a fake one.
    window : int
        Converged steps the remaining time is estimated over.

    Attributes
    ----------
    state : SolveProgress
        The latest snapshot.
    """

    def __init__(self, final_time: float | None = None, *,
                 clock: Callable[[], float] = time.monotonic, window: int = 3) -> None:
        self._clock = clock
        self._t0 = clock()
        self._window = max(1, int(window))
        self._final = final_time
        self._ctrl_steps: int | None = None
        self._marks: list[tuple[float, float]] = []  # (wall clock, model time) per step
        self._norms: dict[str, float] = {}
        self._partial = ""
        self.state = SolveProgress(event="start", final_time=final_time)

    # ------------------------------------------------------------------ feeding
    def feed_text(self, chunk: str) -> list[SolveProgress]:
        """Feed output in any chunking; return the events of the lines it completes."""
        self._partial += chunk
        *lines, self._partial = re.split(r"\r\n|\n|\r", self._partial)
        events = (self.feed(line) for line in lines)
        return [e for e in events if e is not None]

    def feed(self, line: str) -> SolveProgress | None:
        """Feed one line; return the new snapshot when the line is an event, else None."""
        line = _ESCAPES.sub("", line.rstrip("\r\n"))
        s = self.state
        if self._final is None and self._control(line):
            return None
        m = _BEGIN.search(line)
        if m:
            step = int(m.group(1))
            return self._emit("step", step=step, step_time=float(m.group(2)), iterations=0,
                              reformations=0, augmentations=0, convergence=None,
                              retries=s.retries if step == s.step else 0)
        if _REFORM.match(line):
            self._update(reformations=s.reformations + 1,
                         total_reformations=s.total_reformations + 1)
            return None
        m = _EQS.search(line)
        if m:
            if s.equations is None:
                self._update(equations=int(m.group(1)))
            return None
        if _ITER.match(line):
            self._norms = {}
            self._update(iterations=s.iterations + 1, total_iterations=s.total_iterations + 1)
            return None
        m = _NORM.match(line)
        if m and s.step and "CURRENT" not in line:
            name, current, required = m.group(1), float(m.group(3)), float(m.group(4))
            if name != "residual" and required > 0:
                self._norms[name] = current / required
            if name not in ("residual", "energy"):  # displacement (and further fields) last
                return self._emit("iteration", convergence=max(self._norms.values(),
                                                                  default=None))
            return None
        m = _AUG.search(line)
        if m:
            return self._emit("augmentation", augmentations=int(m.group(1)))
        m = _CONVERGED.search(line)
        if m:
            t = float(m.group(1))
            self._marks.append((self._clock(), t))
            return self._emit("converged", time=t, steps_converged=s.steps_converged + 1)
        if _FAILED.search(line):
            return self._emit("failed")
        m = _RETRY.search(line)
        if m:
            return self._emit("retry", retries=int(m.group(1)))
        if _NORMAL.search(line):
            return self._emit("finished", termination="normal")
        if _ERROR.search(line):
            return self._emit("finished", termination="error")
        return None

    def finish(self) -> SolveProgress:
        """Feed a last line left without its newline; return the final snapshot."""
        if self._partial:
            self.feed(self._partial)
            self._partial = ""
        return self.state

    def tick(self) -> SolveProgress:
        """A ``tick`` snapshot: the current state with the clock brought up to now."""
        return self._emit("tick")

    # ------------------------------------------------------------------ internals
    def _control(self, line: str) -> bool:
        """Pick the final time out of a log's echoed control data; True when consumed."""
        m = _CTRL_STEPS.match(line)
        if m:
            self._ctrl_steps = int(m.group(1))
            return True
        m = _CTRL_SIZE.match(line)
        if m:
            if self._ctrl_steps:
                self._final = self._ctrl_steps * float(m.group(1))
            return True
        return False

    def _remaining(self, now: float, reached: float) -> float | None:
        final = self._final
        if final is None or not self._marks:
            return None
        if reached >= final:
            return 0.0
        marks = self._marks[-(self._window + 1):]
        (w0, t0), (w1, t1) = (marks[0], marks[-1]) if len(marks) > 1 else (
            (self._t0, 0.0), marks[-1])
        if t1 <= t0:
            return None
        left = (w1 - w0) / (t1 - t0) * (final - reached) - max(0.0, now - w1)
        return max(left, 0.0) if math.isfinite(left) else None

    def _update(self, **changes) -> SolveProgress:
        now = self._clock()
        st = dataclasses.replace(self.state, **changes)
        self.state = dataclasses.replace(st, final_time=self._final, elapsed=now - self._t0,
                                         remaining=self._remaining(now, st.time))
        return self.state

    def _emit(self, event: str, **changes) -> SolveProgress:
        return self._update(event=event, **changes)


# ----------------------------------------------------------------------- presentation
def clock_text(seconds: float | None) -> str:
    """Seconds as ``m:ss`` or ``h:mm:ss`` (``?`` when unknown)."""
    if seconds is None or not math.isfinite(seconds):
        return "?"
    s = int(round(max(seconds, 0.0)))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def _n(count: int, word: str) -> str:
    return f"{count} {word}{'' if count == 1 else 's'}"


def describe(p: SolveProgress) -> str:
    """One plain line for a snapshot (what a line-per-event display prints)."""
    frac = p.fraction
    of = f" of {p.final_time:g} ({100 * frac:.0f}%)" if frac is not None else ""
    when = f"{clock_text(p.elapsed)} elapsed"
    if p.remaining is not None and p.termination is None:
        when += f", about {clock_text(p.remaining)} left"
    work = f"{_n(p.iterations, 'iteration')}, {_n(p.reformations, 'reformation')}"
    if p.augmentations:
        work += f", {_n(p.augmentations, 'augmentation')}"
    aim = f" t = {p.step_time:g}" if p.step_time is not None else ""
    if p.event == "converged":
        return f"FEBio t = {p.time:g}{of}: step {p.step} converged ({work}); {when}"
    if p.event == "failed":
        return f"FEBio step {p.step} failed to converge at{aim} ({work}); {when}"
    if p.event == "retry":
        return (f"FEBio step {p.step}: retry {p.retries} with a smaller time step, from "
                f"t = {p.time:g}{of}; {when}")
    if p.event == "finished":
        how = "finished normally" if p.termination == "normal" else "stopped (error)"
        return (f"FEBio {how} at t = {p.time:g}{of}: {_n(p.steps_converged, 'step')}, "
                f"{_n(p.total_iterations, 'iteration')}, "
                f"{_n(p.total_reformations, 'reformation')}; {when}")
    return f"FEBio t = {p.time:g}{of}: step {p.step}{aim}, {p.event} ({work}); {when}"


def progress_bar(p: SolveProgress, width: int = 100) -> str:
    """A one-line bar, e.g. ``FEBio [#####.....]  45% t 0.45/1 step 10 it 3 ...``.

    The bar is a fixed 20 characters; the line is cut to ``width``.
    """
    frac = p.fraction or 0.0
    k = int(round(20 * frac))
    final = f"/{p.final_time:g}" if p.final_time else ""
    parts = [f"FEBio [{'#' * k}{'.' * (20 - k)}] {100 * frac:3.0f}%",
             f"t {p.time:.4g}{final}", f"step {p.step}", f"it {p.iterations}",
             f"ref {p.reformations}"]
    if p.augmentations:
        parts.append(f"aug {p.augmentations}")
    if p.retries:
        parts.append(f"retry {p.retries}")
    when = f"{clock_text(p.elapsed)} elapsed"
    if p.remaining is not None and p.termination is None:
        when += f", ~{clock_text(p.remaining)} left"
    return (" ".join(parts) + " | " + when)[:width]
