"""The cohort table: one row per subject, built from what is on disk.

Everything comes from files, so ``cargen-fe batch --report OUTDIR`` rebuilds the same table
at any time (after a crash of the client too): the run's ``batch.json`` (the subjects in
cohort order), each subject's ``subject.json`` (its status and stage records from the last
run, written by the client) and the ``provenance.json`` of each finished stage (its time and
summary). A stage's figures are used only when the last run ran or skipped it (a stage after
a failed one may hold an older run's outputs).

The cartilage columns are named by the joint's cartilages (``humeral_coverage_mm2`` for a
shoulder): a cohort of one joint has that joint's
columns, a cohort that mixes joints has each joint's (empty in the others' rows).

Outliers: a subject's value of a measure is an outlier when it lies more than
:data:`OUTLIER_Z` robust standard deviations from the median of the subjects of the same
joint, the robust standard deviation being 1.4826 x the median absolute deviation (MAD), or,
when the MAD is 0, 1.2533 x the mean absolute deviation (Iglewicz and Hoaglin's modified
z-score). At least :data:`MIN_SUBJECTS` subjects with a value are needed.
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
from ..joints import get_joint
from ..pipeline import STAGES
from ..provenance import Provenance
from ..records import jsonable, read_json

__all__ = ["columns", "measures", "BATCH_FILE", "SUBJECT_FILE", "subject_row", "cohort_rows",
           "outliers", "robust_spread", "write_table", "read_batch", "write_subject_status",
           "OUTLIER_Z", "MIN_SUBJECTS", "cartilage_measures"]

BATCH_FILE = "batch.json"
SUBJECT_FILE = "subject.json"
OUTLIER_Z = 3.0
MIN_SUBJECTS = 4

def cartilage_measures(joint: str) -> dict[str, str]:
    """The cartilage columns of a joint: name -> label with unit (for the picture)."""
    out = {}
    for kind, what, unit in (("coverage", "coverage", "mm2"),
                             ("mean_thickness", "mean thickness", "mm")):
        for c in get_joint(joint).cartilages:
            out[f"{c}_{kind}_{unit}"] = f"{c} {what} ({unit.replace('mm2', 'mm^2')})"
    return out


#: The measures every joint has: name -> label with unit.
_COMMON = {
    "contact_area_mm2": "cartilage contact area (mm^2)",
    "min_gap_mm": "minimum bone gap (mm)",
    "elements": "elements",
    "nodes": "nodes",
    "worst_min_dihedral_deg": "worst min dihedral (deg)",
    "worst_max_dihedral_deg": "worst max dihedral (deg)",
    "worst_scaled_jacobian": "worst scaled Jacobian",
}
_SOLVE = {
    "reaction_N": "reaction force (N)",
    "contact_pressure_max_MPa": "peak contact pressure (MPa)",
    "contact_pressure_p95_MPa": "p95 contact pressure (MPa)",
    "contact_pressure_mean_MPa": "mean contact pressure (MPa)",
    "contact_area_share": "contact area / socket cartilage area",
    "von_mises_max_MPa": "peak cartilage von Mises (MPa)",
    "von_mises_p95_MPa": "p95 cartilage von Mises (MPa)",
    "fe_contact_area_mm2": "FE contact area (mm^2)",
}
_TIMES = [f"seconds_{s}" for s in STAGES]


def measures(joints: Sequence[str] = ("hip",)) -> dict[str, str]:
    """The numeric columns of a cohort of these joints: name -> label with unit."""
    out: dict[str, str] = {}
    for j in dict.fromkeys(joints):
        out.update(cartilage_measures(j))
    return {**out, **_COMMON, **_SOLVE}


def columns(joints: Sequence[str] = ("hip",)) -> list[str]:
    """Every column of a cohort of these joints, in order."""
    m = list(measures(joints))
    n = len(m) - len(_SOLVE)
    return ["id", "joint", "load", "body_mass_kg", "status", "failed_stage", "exit_class",
            "error_type", "message", "retries", *_TIMES, "seconds_total", *m[:n], "quality",
            "solve_status", *m[n:], "outliers"]


def _read_json(path: Path) -> Any:
    return read_json(path, "record", default=None)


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
    out: dict[str, Any] = {}
    for c in get_joint(s.get("joint", "hip")).cartilages:
        m = s.get(c, {})
        out[f"{c}_coverage_mm2"] = _finite(m.get("coverage_area"))
        out[f"{c}_mean_thickness_mm"] = _finite(m.get("mean_thickness"))
    return {**out, "contact_area_mm2": _finite(s.get("contact_area")),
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
    phases = [p for p in s.get("phases") or [] if p.get("reached")]
    if phases:  # a physiological load: its first phase, as the published studies report
        p = phases[0]
        vm = p.get("von_mises") or {}
        return {"solve_status": s.get("status"),
                "reaction_N": (float(np.linalg.norm(p["reaction_n"]))
                               if p.get("reaction_n") else None),
                "contact_pressure_max_MPa": p.get("peak_mpa"),
                "contact_pressure_p95_MPa": p.get("p95_mpa"),
                "contact_pressure_mean_MPa": p.get("mean_mpa"),
                "contact_area_share": p.get("area_share"),
                "von_mises_max_MPa": _max([v.get("max") for v in vm.values()]),
                "von_mises_p95_MPa": _max([v.get("p95") for v in vm.values()]),
                "fe_contact_area_mm2": p.get("contact_area_mm2")}
    final = s.get("final") or {}
    cart = [d for d in final.get("domains", []) if d.get("cartilage")]
    art = [x for x in final.get("surfaces", []) if x.get("articulating")]
    return {"solve_status": s.get("status"),
            "reaction_N": _max([r.get("magnitude") for r in final.get("reactions", [])]),
            "contact_pressure_max_MPa": _max([x["contact_pressure"].get("max") for x in art]),
            "contact_pressure_p95_MPa": _max([x["contact_pressure"].get("p95") for x in art]),
            "contact_pressure_mean_MPa": _max([x["contact_pressure"].get("mean") for x in art]),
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


def subject_row(outdir: str | os.PathLike[str], sid: str, joint: str = "hip"
                ) -> dict[str, Any]:
    """The table row of subject ``sid`` of the cohort folder ``outdir`` (see the module
    docstring); every column of its joint's :func:`columns` is present (None when unknown)."""
    folder = Path(outdir) / sid
    row: dict[str, Any] = dict.fromkeys(columns([joint]))
    row["id"] = sid
    row["joint"] = joint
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
            if s.get("load"):
                row["load"] = "+".join(s["load"].get("cases", []))
                row["body_mass_kg"] = s["load"].get("body_mass_kg")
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


def outliers(rows: Sequence[dict[str, Any]], names: Sequence[str] | None = None,
             z: float = OUTLIER_Z) -> dict[str, list[str]]:
    """``{measure: [ids]}`` of the outliers (see the module docstring) among ``ok`` rows,
    each joint's subjects against each other."""
    out: dict[str, list[str]] = {}
    ok = [r for r in rows if r.get("status") == "ok"]
    joints = list(dict.fromkeys(str(r.get("joint") or "hip") for r in ok))
    for m in names if names is not None else measures(joints or ["hip"]):
        for j in joints:
            pairs = [(r["id"], _finite(r.get(m))) for r in ok if (r.get("joint") or "hip") == j]
            pairs = [(i, v) for i, v in pairs if v is not None]
            if len(pairs) < MIN_SUBJECTS:
                continue
            v = np.array([p[1] for p in pairs])
            med, scale = robust_spread(v)
            if scale <= 1e-12 * max(1.0, abs(med)):
                continue
            ids = [i for (i, _), x in zip(pairs, v, strict=True) if abs(x - med) / scale > z]
            if ids:
                out.setdefault(m, []).extend(ids)
    return out


def cohort_rows(outdir: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of every subject of the cohort folder, with the ``outliers`` column."""
    info = read_batch(outdir)
    joints = info.get("joints") or {}
    rows = [subject_row(outdir, str(sid), str(joints.get(str(sid), "hip")))
            for sid in info["subjects"]]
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
    cols = columns(list(dict.fromkeys(str(r.get("joint") or "hip") for r in rows)) or ["hip"])
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    counts: dict[str, int] = {}
    for r in rows:
        counts[str(r.get("status"))] = counts.get(str(r.get("status")), 0) + 1
    doc = {"outdir": str(out), "subjects": len(rows), "status": counts,
           "outliers": outliers(rows), "outlier_rule": f"|x - median| > {OUTLIER_Z:g} x "
           "1.4826 x MAD (ok subjects of the same joint)", "columns": cols, "rows": list(rows)}
    return (write_text_atomic(out / "cohort.csv", buf.getvalue()),
            write_text_atomic(out / "cohort.json", json.dumps(jsonable(doc), indent=2)))
