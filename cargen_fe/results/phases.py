"""The results of a force-controlled model per load phase, beside the published ones.

A model written with a physiological load (``cargen-fe run --load ...``) has one FEBio step
per phase and a load record (``<model>.load.json``). :func:`phase_results` takes the state at
the end of each phase and reports the contact (peak, mean and 95th-percentile pressure, the
contact area and its share of the socket cartilage's area), the cartilages' von Mises
stress, and the held bone's reaction against the applied force; each phase is set beside the
published results for its case (:mod:`cargen_fe.loads.reference`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..joints import get_joint
from ..loads.cases import references_for
from ..records import Record
from .summary import ResultsSummary, StateSummary

__all__ = ["PhaseResult", "phase_results", "read_load_record", "load_record_path",
           "format_phases"]


def load_record_path(folder: str | os.PathLike[str], stem: str) -> Path:
    """``<folder>/<stem>.load.json``."""
    return Path(folder) / f"{stem}.load.json"


def read_load_record(folder: str | os.PathLike[str], stem: str) -> dict[str, Any] | None:
    """The load record beside a model, or None (no physiological load, or unreadable)."""
    p = load_record_path(folder, stem)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


@dataclass(frozen=True)
class PhaseResult(Record):
    """One phase's answer.

    Attributes
    ----------
    phase : str
        The load case.
    time : float
        The phase's end time in the model.
    reached : bool
        The solve reached the end of the phase.
    peak_mpa, mean_mpa, p95_mpa : float or None
        Contact pressure on the articulating surface that reports it.
    contact_area_mm2 : float or None
    area_share : float or None
        Contact area over the socket cartilage's articulating area.
    applied_n : (3,) float
        The force applied to the driven bone.
    reaction_n : (3,) float or None
        The held bone's reaction.
    reaction_error : float or None
        ``|reaction + applied| / |applied|`` (0 in equilibrium).
    von_mises : dict
        Per cartilage: ``{"max": ..., "p95": ...}`` (MPa).
    references : list of dict
        The published results for the case, each with the model's values beside them.
    """

    phase: str
    time: float
    reached: bool
    peak_mpa: float | None = None
    mean_mpa: float | None = None
    p95_mpa: float | None = None
    contact_area_mm2: float | None = None
    area_share: float | None = None
    applied_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    reaction_n: tuple[float, float, float] | None = None
    reaction_error: float | None = None
    von_mises: dict[str, dict[str, float]] = field(default_factory=dict)
    references: list[dict[str, Any]] = field(default_factory=list)


def _state_at(summary: ResultsSummary, t: float) -> StateSummary | None:
    for st in summary.states:
        if abs(st.time - t) <= 1e-6 * max(1.0, abs(t)):
            return st
    return None


def _within(value: float | None, rng: Any) -> bool | None:
    if value is None or rng is None:
        return None
    return bool(rng[0] <= value <= rng[1])


def phase_results(summary: ResultsSummary, record: Mapping[str, Any]
                  ) -> tuple[PhaseResult, ...]:
    """The answer of each load phase (see the module docstring)."""
    load = record.get("load", {})
    phases = load.get("phases", [])
    ends = record.get("phase_end_times", [])
    joint = get_joint(load.get("joint", "hip"))
    held = joint.fixed.bone_part
    socket_area = record.get("socket_cartilage_area_mm2")
    out = []
    for ph, t in zip(phases, ends, strict=False):
        push = tuple(float(c) for c in ph.get("push_n", (0.0, 0.0, 0.0)))
        st = _state_at(summary, float(t))
        if st is None:
            out.append(PhaseResult(ph.get("name", "?"), float(t), False, applied_n=push))  # type: ignore[arg-type]
            continue
        surf = max((s for s in st.surfaces if s.articulating),
                   key=lambda s: s.pressure_max or 0.0, default=None)
        # the logfile's reaction (FEBio's Rx;Ry;Rz) before the plot file's nodal reactions
        cands = [r for r in st.reactions if r.node_set.startswith(held)]
        react = min(cands, key=lambda r: r.source.startswith("plot"), default=None)
        rf = tuple(float(c) for c in react.force) if react is not None else None
        err = None
        if rf is not None and np.linalg.norm(push) > 0:
            err = float(np.linalg.norm(np.add(rf, push)) / np.linalg.norm(push))
        area = surf.contact_area if surf is not None else None
        share = (area / socket_area if area is not None and socket_area else None)
        vm = {d.domain: {"max": d.vm_max, "p95": d.vm_p95} for d in st.domains if d.cartilage}
        peak = surf.pressure_max if surf is not None else None
        mean = surf.pressure_mean if surf is not None else None
        refs = []
        for r in references_for(str(ph.get("name", ""))):
            refs.append({"study": r.study, "source": r.source, "text": r.text,
                         "peak_mpa": r.peak_mpa, "mean_mpa": r.mean_mpa,
                         "area_mm2": r.area_mm2, "area_share": r.area_share,
                         "peak_within": _within(peak, r.peak_mpa),
                         "mean_within": _within(mean, r.mean_mpa),
                         "area_within": _within(area, r.area_mm2)})
        out.append(PhaseResult(
            phase=str(ph.get("name", "?")), time=float(t), reached=True, peak_mpa=peak,
            mean_mpa=mean, p95_mpa=surf.pressure_p95 if surf is not None else None,
            contact_area_mm2=area, area_share=share, applied_n=push,  # type: ignore[arg-type]
            reaction_n=rf, reaction_error=err, von_mises=vm,  # type: ignore[arg-type]
            references=refs))
    return tuple(out)


def format_phases(phases: tuple[PhaseResult, ...]) -> str:
    """A text table of the phases (and the published values beside them)."""
    if not phases:
        return ""
    lines = [f"{'phase':<26}{'peak':>7}{'mean':>7}{'p95':>7}{'area':>8}{'share':>7}"
             f"{'|F| N':>8}{'R err':>7}   (MPa, mm^2)"]
    for p in phases:
        if not p.reached:
            lines.append(f"{p.phase:<26}  not reached")
            continue

        def f(v: float | None, w: int = 7, d: int = 2) -> str:
            return f"{v:>{w}.{d}f}" if v is not None else f"{'-':>{w}}"

        lines.append(f"{p.phase:<26}{f(p.peak_mpa)}{f(p.mean_mpa)}{f(p.p95_mpa)}"
                     f"{f(p.contact_area_mm2, 8, 0)}"
                     f"{f(None if p.area_share is None else 100 * p.area_share, 6, 0)}%"
                     f"{float(np.linalg.norm(p.applied_n)):>8.0f}"
                     f"{f(None if p.reaction_error is None else 100 * p.reaction_error, 6, 2)}%")
        for r in p.references:
            rng = r["peak_mpa"]
            extra = [] if not rng else [f"peak {rng[0]:.2f}-{rng[1]:.2f}"]
            if r["mean_mpa"]:
                extra.append(f"mean {r['mean_mpa'][0]:g}-{r['mean_mpa'][1]:g}")
            if r["area_mm2"]:
                extra.append(f"area {r['area_mm2'][0]:g}-{r['area_mm2'][1]:g} mm^2")
            if r["area_share"]:
                extra.append(f"area {100 * r['area_share']:.0f} % of the cartilage")
            lines.append(f"  {r['study']:<24}" + ", ".join(extra))
    return "\n".join(lines)
