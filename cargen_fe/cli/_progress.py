"""How the CLI shows a running solve: a progress bar, plain lines or JSON lines on stderr."""

from __future__ import annotations

import json
import sys
import time
from typing import TextIO

from ..febio.progress import STEP_EVENTS, SolveProgress, describe, progress_bar

__all__ = ["SolveDisplay", "solve_display"]


class SolveDisplay:
    """Shows :class:`~cargen_fe.febio.progress.SolveProgress` events on a stream.

    Parameters
    ----------
    mode : {"bar", "lines", "json"}
        ``bar``: one line redrawn in place (a terminal), at most every ``interval``
        seconds and at every time step; ``lines``: one line per time step, failed attempt
        and retry, and the end; ``json``: one JSON object per event (ticks excepted), for
        ``--json`` (stdout keeps the one summary).
    stream : text stream
        Default ``sys.stderr``.
    prefix : str
        Put before each plain line (``[solve] `` in the pipeline).
    """

    def __init__(self, mode: str, stream: TextIO | None = None, *, prefix: str = "",
                 interval: float = 0.25, width: int = 100) -> None:
        if mode not in ("bar", "lines", "json"):
            raise ValueError(f"unknown progress display mode {mode!r}")
        self.mode = mode
        self.stream = stream if stream is not None else sys.stderr
        self.prefix = prefix
        self.interval = interval
        self.width = width
        self._drawn = 0.0
        self._open = False

    def __call__(self, p: SolveProgress) -> None:
        if self.mode == "json":
            if p.event != "tick":
                self._write(json.dumps({"progress": "solve", **p.to_dict()}) + "\n")
            return
        if self.mode == "lines":
            if p.event in STEP_EVENTS:
                self._write(self.prefix + describe(p) + "\n")
            return
        now = time.monotonic()
        if p.event in ("tick", "iteration", "augmentation") and now - self._drawn < self.interval:
            return
        self._drawn = now
        line = progress_bar(p, self.width - 1)
        self._write("\r" + line.ljust(self.width - 1))
        self._open = True
        if p.event == "finished":
            self.close()

    def close(self) -> None:
        """End the bar's line (nothing to do for the other modes)."""
        if self._open:
            self._write("\n")
            self._open = False

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()


def solve_display(args, *, prefix: str = "") -> SolveDisplay | None:
    """The display the command-line flags ask for: none with ``--quiet``, JSON lines with
    ``--json``, a bar when stderr is a terminal, else plain lines."""
    if getattr(args, "quiet", False):
        return None
    if getattr(args, "json", False):
        return SolveDisplay("json")
    return SolveDisplay("bar" if sys.stderr.isatty() else "lines", prefix=prefix)
