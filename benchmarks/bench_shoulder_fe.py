"""The shoulder's FE model on RoboShoulder RS001 (both sides): ``cargen-fe run --joint
shoulder --solve`` with the defaults - the scapula held far from the glenoid, the humerus
pushed into it with 444 N along the glenoid's axis (``compression-444``, Warner et al. 1998).

Run: python benchmarks/bench_shoulder_fe.py [WORKDIR] [--side l|r] [--case CASE]

The bones come from ``$CARGEN_DEV_DATA`` (``RS001_{l,r}_{humerus,scapula}.stl``; CC BY-NC,
never part of the repository). Per side it prints the time to the model, the elements, the
frames (side, the glenoid's extents, the angle of each frame to the scan axes), FEBio's time
and status, the peak / mean / p95 contact pressure, the contact area and its share of the
glenoid cartilage, and the reaction's error against the applied force, then the published
results beside them. Needs FEBio (``FEBIO_PATH``) for the solves; without it, the models.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from _table import markdown_table, solve_row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("work", nargs="?", default="bench_shoulder_fe_out", type=Path)
    ap.add_argument("--side", choices=["l", "r"], action="append")
    ap.add_argument("--case", default=None, help="a shoulder load case (default: the "
                    "scenario's, compression-444)")
    args = ap.parse_args()
    dev = os.environ.get("CARGEN_DEV_DATA")
    if not dev:
        raise SystemExit("set CARGEN_DEV_DATA to the folder with the RS001 bones")
    from cargen_fe.febio.runner import find_febio
    from cargen_fe.loads.cases import references_for
    from cargen_fe.loads.options import LoadOptions
    from cargen_fe.pipeline import PipelineOptions, run_pipeline

    d = Path(dev)
    d = d / "RS001" if (d / "RS001").is_dir() else d
    try:
        febio: str | None = str(find_febio())
    except Exception as exc:  # noqa: BLE001 - report and go on without solves
        print(f"no FEBio ({exc}): models only")
        febio = None
    rows = []
    for side in args.side or ["l", "r"]:
        out = args.work / f"RS001_{side}"
        opt = PipelineOptions.for_joint("shoulder")
        if args.case:
            opt = PipelineOptions.for_joint("shoulder", load=LoadOptions(cases=(args.case,)))
        t0 = time.perf_counter()
        res = run_pipeline([d / f"RS001_{side}_humerus.stl", d / f"RS001_{side}_scapula.stl"],
                           out, opt, stop_after="feb")
        feb = res.stages["feb"]
        rec = json.loads((feb.folder / "model.load.json").read_text(encoding="utf-8"))
        frames = rec["load"]["frames"]
        row = {"side": side, "model_s": round(time.perf_counter() - t0, 1),
               "elements": feb.summary["elements"],
               "case": rec["load"]["phases"][0]["name"],
               "force_N": round(rec["load"]["phases"][0]["magnitude_n"], 1),
               "seat_mm": rec["seat"]["seat_mm"],
               "scapula_side": frames["socket"]["side"],
               "glenoid_extent_mm": frames["socket"]["details"]["glenoid_extent_mm"],
               "scapula_max_scan_deg": round(max(a["angle_deg"] for a in
                                                 frames["socket"]["scan_angles"]), 1)}
        if febio is not None:
            row.update(solve_row(feb.folder / "model.feb", out / "4_solve", febio))
        rows.append(row)
        print(json.dumps(row), flush=True)
    args.work.mkdir(parents=True, exist_ok=True)
    (args.work / "bench_shoulder_fe.json").write_text(json.dumps(rows, indent=1))
    print()
    print(markdown_table(rows, [
        ("side", "side", ""), ("elements", "elements", "{:d}"), ("|F| N", "force_N", "{:.0f}"),
        ("model s", "model_s", "{:.0f}"), ("solve s", "solve_s", "{:.0f}"),
        ("status", "status", ""), ("peak MPa", "peak_MPa", "{:.2f}"),
        ("mean MPa", "mean_MPa", "{:.2f}"), ("p95 MPa", "p95_MPa", "{:.2f}"),
        ("area mm^2", "area_mm2", "{:.0f}"), ("share of glenoid", "area_share", "{:.0%}"),
        ("reaction error", "reaction_error", "{:.1e}")]))
    print("\npublished (cadaver shoulders; neither loaded by a pure compression):")
    for ref in references_for("compression-444"):
        print(f"  {ref.study}: {ref.text} ({ref.source})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
