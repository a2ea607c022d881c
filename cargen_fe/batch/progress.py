"""The state of a running cohort, and the lines that show it.

:class:`CohortProgress` is fed the stage tasks' events and the subjects' outcomes; it gives
the one-line summary a terminal shows in place (:meth:`CohortProgress.line`: subjects done /
failed / running, the stage of each running subject, elapsed and estimated time left) and
the plain lines written otherwise (a subject finished or failed, a stage started again after
a lost worker).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

__all__ = ["CohortProgress", "format_seconds"]


def format_seconds(s: float | None) -> str:
    """``75`` -> ``1:15``, ``3725`` -> ``1:02:05``; None -> ``?``."""
    if s is None:
        return "?"
    s = int(round(max(0.0, s)))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


@dataclass
class CohortProgress:
    """Progress of a cohort run.

    Parameters
    ----------
    ids : list of str
        The subjects, in cohort order.
    slots : int
        Tasks that can run at once (worker processes x threads), for the estimate.
    started : float
        ``time.time()`` at the start.
    """

    ids: list[str]
    slots: int = 1
    started: float = field(default_factory=time.time)
    status: dict[str, str] = field(default_factory=dict)      # id -> ok / failed / ...
    running: dict[str, tuple[str, float]] = field(default_factory=dict)  # id -> stage, since
    attempts: dict[tuple[str, str], int] = field(default_factory=dict)
    worked: list[float] = field(default_factory=list)  # seconds of subjects that ran stages
    notes: dict[str, str] = field(default_factory=dict)  # id -> last progress line

    @property
    def done(self) -> int:
        return sum(1 for s in self.status.values() if s == "ok")

    @property
    def failed(self) -> int:
        return sum(1 for s in self.status.values() if s != "ok")

    @property
    def remaining(self) -> int:
        return len(self.ids) - len(self.status)

    def on_event(self, msg: dict[str, Any]) -> list[str]:
        """Take a stage task's event; return the plain lines worth showing."""
        sid, stage = str(msg.get("id")), str(msg.get("stage"))
        if sid in self.status:
            return []
        lines = []
        if msg.get("event") == "progress":
            if sid in self.running:
                self.notes[sid] = str(msg.get("line", "")).split("] ", 1)[-1].strip()
        elif msg.get("event") == "log":
            lines.append(f"{sid}: {stage}: {msg.get('level', '').lower()}: "
                         f"{msg.get('message')}")
        elif msg.get("event") == "start":
            n = self.attempts.get((sid, stage), 0) + 1
            self.attempts[(sid, stage)] = n
            self.running[sid] = (stage, float(msg.get("time", time.time())))
            self.notes.pop(sid, None)
            if n > 1:
                lines.append(f"{sid}: {stage} started again (attempt {n}) on "
                             f"{msg.get('worker')}")
        elif msg.get("event") == "end" and self.running.get(sid, ("",))[0] == stage:
            self.running.pop(sid, None)
            self.notes.pop(sid, None)
        return lines

    def on_subject(self, sid: str, status: str, records: list[dict[str, Any]],
                   now: float | None = None) -> str:
        """Record a finished subject; return its line."""
        self.status[sid] = status
        self.running.pop(sid, None)
        self.notes.pop(sid, None)
        ran = [r for r in records if r.get("status") == "ran" or r.get("status") == "failed"]
        if ran:
            self.worked.append(sum(float(r.get("seconds", 0.0)) for r in records))
        stages = ", ".join(f"{r['stage']} {r['status']}"
                           + (f" {r['seconds']:.1f} s" if r.get("status") == "ran" else "")
                           for r in records)
        head = f"{sid}: {status}"
        bad = next((r for r in records if r.get("status") == "failed"), None)
        if bad is not None:
            head += f" in {bad['stage']} ({bad.get('exit_class')}): {bad.get('message', '')}"
        return f"{head} [{stages}] - {self.counts(now)}"

    def eta(self, now: float | None = None) -> float | None:
        """Seconds left: the subjects not finished times the mean time of the subjects that
        ran, over the slots, less what the running ones have done; None before one ran."""
        if not self.worked:
            return None if self.remaining else 0.0
        now = time.time() if now is None else now
        mean = sum(self.worked) / len(self.worked)
        busy = sum(min(now - since, mean) for _, since in self.running.values())
        return max(0.0, (self.remaining * mean - busy) / max(1, min(self.slots,
                                                                    self.remaining or 1)))

    def counts(self, now: float | None = None) -> str:
        now = time.time() if now is None else now
        return (f"{self.done}/{len(self.ids)} done, {self.failed} failed, "
                f"{len(self.running)} running, elapsed {format_seconds(now - self.started)}, "
                f"left ~{format_seconds(self.eta(now))}")

    def line(self, now: float | None = None, width: int = 100) -> str:
        """The one-line summary, cut to ``width`` characters."""
        now = time.time() if now is None else now
        text = f"[batch] {self.counts(now)}"
        if self.running:
            text += " | " + ", ".join(
                f"{sid}: {stage} {format_seconds(now - since)}"
                + (f" ({self.notes[sid]})" if self.notes.get(sid) else "")
                for sid, (stage, since) in sorted(self.running.items()))
        return text if len(text) <= width else text[: max(0, width - 3)] + "..."
