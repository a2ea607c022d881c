"""The cohort table: one row per subject, built from what is on disk.

Everything comes from files, so ``cargen-fe batch --report OUTDIR`` rebuilds the same table
at any time (after a crash of the client too): the run's ``batch.json`` (the subjects in
cohort order), each subject's ``subject.json`` (its status and stage records from the last
run, written by the client) and the ``provenance.json`` of each finished stage (its time and
summary). A stage's figures are used only when the last run ran or skipped it (a stage after
a failed one may hold an older run's outputs).

Outliers: a subject's value of a measure is an outlier when it lies more than
:data:`OUTLIER_Z` robust standard deviations from the cohort median, the robust standard
deviation being 1.4826 x the median absolute deviation (MAD), or, when the MAD is 0,
1.2533 x the mean absolute deviation (Iglewicz and Hoaglin's modified z-score). At least
:data:`MIN_SUBJECTS` subjects with a value are needed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import write_text_atomic
from ..errors import InputError
from ..pipeline import STAGES
from ..provenance import Provenance
from ..records import jsonable

__all__ = ["COLUMNS", "MEASURES", "BATCH_FILE", "SUBJECT_FILE", "subject_row", "cohort_rows",
           "outliers", "robust_spread", "write_table", "read_batch", "write_subject_status",
           "OUTLIER_Z", "MIN_SUBJECTS"]

BATCH_FILE = "batch.json"
SUBJECT_FILE = "subject.json"
OUTLIER_Z = 3.0
MIN_SUBJECTS = 4

#: The measures (numeric columns) of the table: name -> label with unit (for the picture).
MEASURES = {
    "femoral_coverage_mm2": "femoral coverage (mm^2)",
    "acetabular_coverage_mm2": "acetabular coverage (mm^2)",
    "femoral_mean_thickness_mm": "femoral mean thickness (mm)",
    "acetabular_mean_thickness_mm": "acetabular mean thickness (mm)",
    "contact_area_mm2": "cartilage contact area (mm^2)",
    "min_gap_mm": "minimum bone gap (mm)",
    "elements": "elements",
    "nodes": "nodes",
    "worst_min_dihedral_deg": "worst min dihedral (deg)",
    "worst_max_dihedral_deg": "worst max dihedral (deg)",
    "worst_scaled_jacobian": "worst scaled Jacobian",
    "reaction_N": "reaction force (N)",
    "contact_pressure_max_MPa": "peak contact pressure (MPa)",
    "contact_pressure_p95_MPa": "p95 contact pressure (MPa)",
    "von_mises_max_MPa": "peak cartilage von Mises (MPa)",
    "von_mises_p95_MPa": "p95 cartilage von Mises (MPa)",
    "fe_contact_area_mm2": "FE contact area (mm^2)",
}
_TIMES = [f"seconds_{s}" for s in STAGES]
#: Every column, in order.
COLUMNS = ["id", "status", "failed_stage", "exit_class", "error_type", "message", "retries",
           *_TIMES, "seconds_total", *list(MEASURES)[:11], "quality", "solve_status",
           *list(MEASURES)[11:], "outliers"]


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def read_batch(outdir: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``batch.json`` of a cohort folder.

    Raises
    ------
    InputError
        ``outdir`` is not a folder written by ``cargen-fe batch``.
    """
    data = _read_json(Path(outdir) / BATCH_FILE)
    if not isinstance(data, dict) or not isinstance(data.get("subjects"), list):
        raise InputError(f"{outdir}: not a cohort folder ({BATCH_FILE} missing or unreadable; "
                         "made by 'cargen-fe batch COHORT -o OUTDIR')")
    return data


def write_subject_status(folder: str | os.PathLike[str], status: dict[str, Any]) -> Path:
    """Write a subject's ``subject.json`` (atomically)."""
    return write_text_atomic(Path(folder) / SUBJECT_FILE,
                             json.dumps(jsonable(status), indent=2, default=str))


def _finite(v: Any) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _max(values: Sequence[Any]) -> float | None:
    vals = [f for f in (_finite(v) for v in values) if f is not None]
    return max(vals) if vals else None


def _cartilage_figures(s: dict[str, Any]) -> dict[str, Any]:
    fem, ace = s.get("femoral", {}), s.get("acetabular", {})
    return {"femoral_coverage_mm2": _finite(fem.get("coverage_area")),
            "acetabular_coverage_mm2": _finite(ace.get("coverage_area")),
            "femoral_mean_thickness_mm": _finite(fem.get("mean_thickness")),
            "acetabular_mean_thickness_mm": _finite(ace.get("mean_thickness")),
            "contact_area_mm2": _finite(s.get("contact_area")),
            "min_gap_mm": _finite(s.get("min_bone_distance"))}


def _mesh_figures(s: dict[str, Any]) -> dict[str, Any]:
    q = s.get("quality", {})
    if not q:
        return {}
    mins = [v.get("min_dihedral") for v in q.values()]
    maxs = [v.get("max_dihedral") for v in q.values()]
    jac = [v.get("min_scaled_jacobian") for v in q.values()]
    lo = [f for f in (_finite(v) for v in mins) if f is not None]
    lj = [f for f in (_finite(v) for v in jac) if f is not None]
    return {"elements": int(sum(int(v.get("cells", 0)) for v in q.values())),
            "worst_min_dihedral_deg": min(lo) if lo else None,
            "worst_max_dihedral_deg": _max(maxs),
            "worst_scaled_jacobian": min(lj) if lj else None,
            "quality": "pass" if all(v.get("passed") for v in q.values()) else "fail"}


def _solve_figures(s: dict[str, Any]) -> dict[str, Any]:
    final = s.get("final") or {}
    cart = [d for d in final.get("domains", []) if d.get("cartilage")]
    art = [x for x in final.get("surfaces", []) if x.get("articulating")]
    return {"solve_status": s.get("status"),
            "reaction_N": _max([r.get("magnitude") for r in final.get("reactions", [])]),
            "contact_pressure_max_MPa": _max([x["contact_pressure"].get("max") for x in art]),
            "contact_pressure_p95_MPa": _max([x["contact_pressure"].get("p95") for x in art]),
            "von_mises_max_MPa": _max([d["von_mises"].get("max") for d in cart]),
            "von_mises_p95_MPa": _max([d["von_mises"].get("p95") for d in cart]),
            "fe_contact_area_mm2": _max([x["contact_area"].get("value") for x in art])}


def _finished_stages(folder: Path) -> list[str]:
    """Stages with a valid provenance, from the first, stopping at the first without."""
    out = []
    for name, sub in STAGES.items():
        prov = Provenance.read(folder / sub)
        if prov is None or not all((folder / sub / o).exists() for o in prov.outputs):
            break
        out.append(name)
    return out


def subject_row(outdir: str | os.PathLike[str], sid: str) -> dict[str, Any]:
    """The table row of subject ``sid`` of the cohort folder ``outdir`` (see the module
    docstring); every column of :data:`COLUMNS` is present (None when unknown)."""
    folder = Path(outdir) / sid
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row["id"] = sid
    st = _read_json(folder / SUBJECT_FILE)
    records: list[dict[str, Any]] = []
    if isinstance(st, dict):
        row["status"] = st.get("status")
        records = [r for r in st.get("stages", []) if isinstance(r, dict)]
        bad = next((r for r in records if r.get("status") == "failed"), None)
        if bad is not None:
            row.update(failed_stage=bad.get("stage"), exit_class=bad.get("exit_class"),
                       error_type=bad.get("error_type"), message=bad.get("message"))
        row["retries"] = sum(max(0, int(r.get("attempts", 1)) - 1) for r in records)
        usable = [r["stage"] for r in records if r.get("status") in ("ran", "skipped")]
    else:
        row["status"] = "not run" if not folder.is_dir() else "unknown"
        usable = _finished_stages(folder)
    total = 0.0
    for name in usable:
        prov = Provenance.read(folder / STAGES[name])
        if prov is None:
            continue
        row[f"seconds_{name}"] = round(prov.seconds, 2)
        total += prov.seconds
        s = prov.summary
        if name == "cartilage":
            row.update(_cartilage_figures(s))
        elif name == "mesh":
            row.update(_mesh_figures(s))
        elif name == "feb":
            row["nodes"] = s.get("nodes")
            row["elements"] = s.get("elements", row["elements"])
        elif name == "solve":
            row.update(_solve_figures(s))
    row["seconds_total"] = round(total, 2) if usable else None
    return row


def robust_spread(values: np.ndarray) -> tuple[float, float]:
    """The median of ``values (n,)`` and their robust standard deviation (see the module
    docstring; 0 for fewer than two values)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return math.nan, 0.0
    med = float(np.median(v))
    dev = np.abs(v - med)
    mad = float(np.median(dev))
    return med, (1.4826 * mad if mad > 0 else 1.2533 * float(dev.mean()))


def outliers(rows: Sequence[dict[str, Any]], measures: Sequence[str] = tuple(MEASURES),
             z: float = OUTLIER_Z) -> dict[str, list[str]]:
    """``{measure: [ids]}`` of the outliers (see the module docstring) among ``ok`` rows."""
    out: dict[str, list[str]] = {}
    ok = [r for r in rows if r.get("status") == "ok"]
    for m in measures:
        pairs = [(r["id"], _finite(r.get(m))) for r in ok]
        pairs = [(i, v) for i, v in pairs if v is not None]
        if len(pairs) < MIN_SUBJECTS:
            continue
        v = np.array([p[1] for p in pairs])
        med, scale = robust_spread(v)
        if scale <= 1e-12 * max(1.0, abs(med)):
            continue
        ids = [i for (i, _), x in zip(pairs, v, strict=True) if abs(x - med) / scale > z]
        if ids:
            out[m] = ids
    return out


def cohort_rows(outdir: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of every subject of the cohort folder, with the ``outliers`` column."""
    info = read_batch(outdir)
    rows = [subject_row(outdir, str(sid)) for sid in info["subjects"]]
    flagged = outliers(rows)
    for r in rows:
        r["outliers"] = ";".join(m for m, ids in flagged.items() if r["id"] in ids) or None
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v).replace("\n", " ")


def write_table(outdir: str | os.PathLike[str], rows: Sequence[dict[str, Any]]
                ) -> tuple[Path, Path]:
    """Write ``cohort.csv`` and ``cohort.json`` (atomically); return their paths."""
    out = Path(outdir)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in COLUMNS])
    counts: dict[str, int] = {}
    for r in rows:
        counts[str(r.get("status"))] = counts.get(str(r.get("status")), 0) + 1
    doc = {"outdir": str(out), "subjects": len(rows), "status": counts,
           "outliers": outliers(rows), "outlier_rule": f"|x - median| > {OUTLIER_Z:g} x "
           "1.4826 x MAD (ok subjects only)", "columns": COLUMNS, "rows": list(rows)}
    return (write_text_atomic(out / "cohort.csv", buf.getvalue()),
            write_text_atomic(out / "cohort.json", json.dumps(jsonable(doc), indent=2)))
