"""Write a :class:`~cargen_fe.results.summary.ResultsSummary` as JSON, CSV and a text table.

The JSON is the whole summary (:meth:`ResultsSummary.to_dict`). The CSV is long format,
one quantity per row, so any state, region or quantity is one filter away::

    state,time,kind,region,quantity,value,unit
    10,1,domain,humerus_cart,von_mises_max,1.12733,MPa

Both are written atomically (:mod:`cargen_fe._atomic`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterator, Mapping
from pathlib import Path

from .._atomic import write_text_atomic
from .summary import ResultsSummary, StateSummary

__all__ = ["summary_json", "summary_rows", "write_summary_json", "write_summary_csv",
           "format_table"]

CSV_COLUMNS = ("state", "time", "kind", "region", "quantity", "value", "unit")


def _clean(v):
    """Replace NaN and infinities (not JSON) by None, recursively."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, Mapping):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def summary_json(summary: ResultsSummary, extra: Mapping | None = None) -> str:
    """The summary as indented JSON text; ``extra`` keys are added at the top level.

    NaN and infinite values are written as ``null``.
    """
    d = summary.to_dict()
    if extra:
        d.update(extra)
    return json.dumps(_clean(d), indent=2, allow_nan=False) + "\n"


def write_summary_json(summary: ResultsSummary, path: str | os.PathLike[str],
                       extra: Mapping | None = None) -> Path:
    """Write :func:`summary_json` to ``path`` atomically; return the path."""
    return write_text_atomic(path, summary_json(summary, extra))


def summary_rows(summary: ResultsSummary) -> Iterator[tuple]:
    """Yield the long-format CSV rows (see the module docstring)."""
    for st in summary.states:
        yield from _state_rows(st)


#: The CSV rows of a surface's pressure smoothness: ContactSmoothness field -> (quantity, unit).
_SMOOTHNESS_ROWS = {"p99": ("contact_pressure_p99", "MPa"),
                    "peak_ratio": ("pressure_peak_ratio", ""),
                    "jump_median": ("pressure_jump_median", ""),
                    "jump_p95": ("pressure_jump_p95", ""),
                    "holes": ("pressure_holes", ""),
                    "checkerboard": ("pressure_checkerboard", "")}


def _state_rows(st: StateSummary) -> Iterator[tuple]:
    t = f"{st.time:.9g}"
    for d in st.domains:
        base = (st.index, t, "domain", d.domain)
        for q, v, u in (("n_elements", d.n_elements, ""),
                        ("von_mises_max", d.vm_max, "MPa"),
                        ("von_mises_p99", d.vm_p99, "MPa"),
                        ("von_mises_p95", d.vm_p95, "MPa"),
                        ("von_mises_mean", d.vm_mean, "MPa"),
                        ("max_element_id", d.max_element_id, ""),
                        ("max_x", d.max_position[0], "mm"),
                        ("max_y", d.max_position[1], "mm"),
                        ("max_z", d.max_position[2], "mm"),
                        ("peak_ratio", d.peak_ratio, ""),
                        ("max_neighbour_jump", d.max_jump, "MPa"),
                        ("jump_ratio", d.jump_ratio, ""),
                        ("spurious_peak", int(d.spurious_peak), "")):
            yield (*base, q, _fmt(v), u)
    for s in st.surfaces:
        base = (st.index, t, "surface", s.surface)
        for q, v, u in (("articulating", int(s.articulating), ""),
                        ("contact_pressure_max", s.pressure_max, "MPa"),
                        ("contact_pressure_mean", s.pressure_mean, "MPa"),
                        ("contact_pressure_p95", s.pressure_p95, "MPa"),
                        ("contact_area", s.contact_area, "mm^2"),
                        ("faces_in_contact", s.faces_in_contact, "")):
            yield (*base, q, _fmt(v), u)
        if s.smoothness is not None:
            for key, (q, u) in _SMOOTHNESS_ROWS.items():
                yield (*base, q, _fmt(getattr(s.smoothness, key)), u)
    for r in st.reactions:
        base = (st.index, t, "node_set", r.node_set)
        for q, v in (("reaction_x", r.force[0]), ("reaction_y", r.force[1]),
                     ("reaction_z", r.force[2]), ("reaction_magnitude", r.magnitude)):
            yield (*base, q, _fmt(v), "N")


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, int)):
        return str(int(v))
    return f"{float(v):.7g}"


def write_summary_csv(summary: ResultsSummary, path: str | os.PathLike[str]) -> Path:
    """Write the long-format CSV to ``path`` atomically; return the path."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    w.writerows(summary_rows(summary))
    return write_text_atomic(path, buf.getvalue())


def _g(v, width: int = 9, digits: int = 4) -> str:
    if v is None:
        return "-".rjust(width)
    return f"{v:.{digits}g}".rjust(width)


def format_table(summary: ResultsSummary, state: int = -1) -> str:
    """A readable table of one state (default: the last) plus the run status and notes."""
    lines: list[str] = []
    run = summary.run
    if run is not None:
        lines.append(f"run: {run.get('status')} - {run.get('message')}")
    if summary.plot_file is not None:
        lines.append(f"results: {summary.plot_file}")
    if not summary.states:
        lines.append("no result states")
        lines += [f"note: {n}" for n in summary.notes]
        return "\n".join(lines) + "\n"
    st = summary.states[state]
    lines.append(f"state {st.index} of {len(summary.states)} written, t = {st.time:g}"
                 f"{'' if st.status == 0 else f' (status {st.status})'}")
    if st.domains:
        lines.append("")
        lines.append("von Mises stress (MPa)")
        head = (f"{'domain':<16}{'elements':>9}{'max':>9}{'p99':>9}{'p95':>9}{'mean':>9}"
                f"  {'max at element (x, y, z mm)':<36}{'max/p99':>8}{'jump':>9}  flag")
        lines.append(head)
        lines.append("-" * len(head))
        for d in st.domains:
            where = (f"{d.max_element_id} ({d.max_position[0]:.3g}, {d.max_position[1]:.3g}, "
                     f"{d.max_position[2]:.3g})")
            name = d.domain + (" *" if d.cartilage else "")
            lines.append(f"{name:<16}{d.n_elements:>9d}{_g(d.vm_max)}{_g(d.vm_p99)}"
                         f"{_g(d.vm_p95)}{_g(d.vm_mean)}  {where:<36}"
                         f"{_g(d.peak_ratio, 8, 3)}{_g(d.max_jump)}  "
                         f"{'PEAK?' if d.spurious_peak else ''}")
        lines.append("(* cartilage; jump = largest difference between face neighbours)")
    shown = [s for s in st.surfaces if s.articulating] or list(st.surfaces)
    if shown:
        lines.append("")
        lines.append("contact" + (" (articulating surfaces)" if shown != list(st.surfaces)
                                  else ""))
        head = (f"{'surface':<22}{'role':<13}{'p max MPa':>10}{'p mean MPa':>11}"
                f"{'p95 MPa':>9}{'area mm^2':>11}{'faces in contact':>18}{'max/p99':>8}"
                f"{'jump':>7}  flag")
        lines.append(head)
        lines.append("-" * len(head))
        for s in shown:
            role = "articulating" if s.articulating else "tied/other"
            sm = s.smoothness
            jump = f"{100 * sm.jump_median:.0f}%" if sm and sm.jump_median is not None else "-"
            lines.append(f"{s.surface:<22}{role:<13}{_g(s.pressure_max, 10)}"
                         f"{_g(s.pressure_mean, 11)}{_g(s.pressure_p95)}"
                         f"{_g(s.contact_area, 11)}"
                         f"{f'{s.faces_in_contact}/{s.n_faces}':>18}"
                         f"{_g(sm.peak_ratio if sm else None, 8, 3)}{jump:>7}  "
                         f"{'CHECKERBOARD?' if sm and sm.checkerboard else ''}")
        lines.append("(jump = median difference between neighbouring faces / mean pressure "
                     "in contact)")
    if st.reactions:
        lines.append("")
        lines.append("reaction force (N)")
        for r in st.reactions:
            lines.append(f"  {r.node_set:<20} ({r.force[0]:.4g}, {r.force[1]:.4g}, "
                         f"{r.force[2]:.4g})  |R| = {r.magnitude:.4g}  [{r.source}]")
    if summary.notes:
        lines.append("")
        lines += [f"note: {n}" for n in summary.notes]
    return "\n".join(lines) + "\n"
