"""``cargen-fe batch COHORT -o OUTDIR``: many subjects as Dask tasks; ``--report OUTDIR``."""

from __future__ import annotations

import argparse
import logging
import shutil
import sys
from pathlib import Path

from ..errors import InputError
from ._common import (
    add_joint_flag,
    add_output_flags,
    add_param_flags,
    bone_names,
    changes_from_args,
    emit,
    say,
)
from .run import add_pipeline_flags, pipeline_options

HELP = "run a cohort (one subject per row of a CSV or TOML file) as Dask tasks"
DESCRIPTION = """Each subject is 'cargen-fe run' in OUTDIR/<id>/ (provenance, skip-if-
unchanged); OUTDIR gets cohort.csv, cohort.json and cohort.png. Exit code 0: every subject ok;
1: some failed (the table says which); 2: a bad cohort or usage (nothing started)."""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("batch", help=HELP, description=f"{HELP}. {DESCRIPTION}")
    p.add_argument("cohort", type=Path, nargs="?",
                   help="CSV or TOML: id, the joint's bone columns ("
                        + bone_names(sep=",") + ") and optional joint, params, scenario, "
                        "units, backend, layers, cartilage_cell and SECTION.KEY columns; relative "
                        "paths are relative to the cohort file")
    p.add_argument("-o", "--output", type=Path, metavar="OUTDIR",
                   help="the cohort folder: OUTDIR/<id>/ per subject and the table")
    p.add_argument("--report", type=Path, metavar="OUTDIR",
                   help="only rebuild cohort.csv, cohort.json and cohort.png of OUTDIR from "
                        "what is on disk")
    g = p.add_argument_group("where the tasks run")
    g.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local Dask cluster (default: the cores "
                        "available)")
    g.add_argument("--threads-per-worker", type=int, default=1, metavar="T",
                   help="threads (concurrent stages) per worker process (default 1)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="use an existing Dask cluster: tcp://host:8786 or a scheduler file")
    g.add_argument("--retries", type=int, default=2, metavar="R",
                   help="rerun a stage up to R more times when its worker dies or it raises "
                        "an unexpected error (default 2)")
    g.add_argument("--febio-threads", type=int, metavar="K",
                   help="OpenMP/MKL threads per FEBio run (default: the cores over workers "
                        "x threads on the local cluster)")
    g.add_argument("--no-dashboard", action="store_true",
                   help="do not serve the Dask dashboard of the local cluster")
    add_joint_flag(p)
    add_param_flags(p, scenario=True)
    add_pipeline_flags(p)
    add_output_flags(p)
    return p


def _text(value: object, width: int) -> str:
    s = "" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
    return s if len(s) <= width else s[: width - 3] + "..."


def table_text(rows: list[dict], outdir: Path) -> str:
    """The cohort table in short: one line per subject."""
    from ..joints import get_joint

    cols = [("id", 12), ("joint", 8), ("status", 11), ("failed_stage", 9), ("head", 9),
            ("socket", 9), ("contact_area_mm2", 9), ("elements", 8), ("seconds_total", 7),
            ("outliers", 14)]
    head = ["id", "joint", "status", "stage", "head mm2", "sock mm2", "cont mm2", "elements",
            "s", "outliers"]
    lines = ["  ".join(h.ljust(w) for h, (_, w) in zip(head, cols, strict=True))]
    for r in rows:
        j = get_joint(r.get("joint") or "hip")
        cells = {**r, "head": r.get(f"{j.head.cartilage}_coverage_mm2"),
                 "socket": r.get(f"{j.socket.cartilage}_coverage_mm2")}
        lines.append("  ".join(_text(cells.get(c), w).ljust(w) for c, w in cols).rstrip())
        if r.get("message"):
            lines.append(f"    {r['failed_stage']}: {_text(r['message'], 150)}")
    ok = sum(1 for r in rows if r.get("status") == "ok")
    lines.append(f"{ok} of {len(rows)} subjects ok; table {outdir / 'cohort.csv'}, "
                 f"{outdir / 'cohort.json'}, picture {outdir / 'cohort.png'}")
    return "\n".join(lines)


class _Live:
    """The one progress line on a terminal, redrawn in place; event lines above it."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.live = (sys.stderr.isatty() and not getattr(args, "quiet", False)
                     and not getattr(args, "json", False))
        self.drawn = False

    def line(self, text: str) -> None:
        if self.live and self.drawn:
            sys.stderr.write("\r\x1b[K")
            self.drawn = False
        say(self.args, text)

    def state(self, state) -> None:
        if not self.live:
            return
        width = shutil.get_terminal_size((100, 20)).columns - 1
        sys.stderr.write("\r\x1b[K" + state.line(width=width))
        sys.stderr.flush()
        self.drawn = True

    def close(self) -> None:
        if self.live and self.drawn:
            sys.stderr.write("\n")
            sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    from ..batch import BatchOptions, rebuild_report, run_batch

    if args.report is None:
        import distributed  # noqa: F401 - sets its loggers' levels on import; then quieter:

        # Dask logs every connection at INFO; its warnings and errors still show
        logging.getLogger("distributed").setLevel(logging.INFO if args.verbose
                                                  else logging.WARNING)
    if args.report is not None:
        if args.cohort is not None or args.output is not None:
            raise InputError("--report OUTDIR takes no COHORT and no -o")
        outdir: Path = args.report
        rows = rebuild_report(outdir)
    else:
        if args.cohort is None or args.output is None:
            raise InputError("give a COHORT file and -o OUTDIR (or --report OUTDIR)")
        outdir = args.output
        options = BatchOptions(
            pipeline=pipeline_options(args), changes=changes_from_args(args),
            workers=args.workers,
            threads_per_worker=args.threads_per_worker, scheduler=args.scheduler,
            retries=args.retries, febio_threads=args.febio_threads,
            dashboard_address=None if args.no_dashboard else ":8787")
        live = _Live(args)
        try:
            rows = run_batch(args.cohort, outdir, options, progress=live.line,
                             on_state=live.state)
        except KeyboardInterrupt:
            live.close()
            say(args, "interrupted: finished stages are kept; the same command resumes")
            raise
        finally:
            live.close()
    emit(args, {"outdir": str(outdir), "rows": rows}, table_text(rows, outdir))
    return 0 if all(r.get("status") == "ok" for r in rows) else 1
