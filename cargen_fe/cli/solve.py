"""``cargen-fe solve model.feb``: run FEBio, then summarise the results.

FEBio runs in the model's folder (or, with ``-o OUTDIR``, on a copy of the model there);
outputs of an earlier run are removed first. Progress goes to stderr as FEBio reports it: a
bar on a terminal (time reached, step, iterations, reformations, elapsed and remaining time),
one line per time step otherwise, JSON lines with ``--json``. Then the same summary as
``cargen-fe report`` is written and printed.
Exit code: 0 normal termination, 1 error termination / time limit / crash, 2 bad input
(including a model FEBio cannot read), 3 FEBio not found.
"""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import FebioNotFoundError, InputError
from ..febio.runner import EXIT_CODES, NOT_FOUND
from ._progress import solve_display
from .report import add_output_arguments, emit

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "solve", help="run FEBio on a model, then summarise the results",
        description="Run FEBio on a .feb (finding it from --febio, FEBIO_PATH or febio4 on "
                    "PATH), show progress, classify how it ended, then summarise the "
                    "results like 'cargen-fe report'.")
    p.add_argument("model", help="the FEBio model (.feb)")
    p.add_argument("--febio", metavar="PATH", default=None,
                   help="FEBio executable (default: $FEBIO_PATH, else febio4 on PATH)")
    p.add_argument("--timeout", metavar="S", type=float, default=None,
                   help="stop FEBio after S seconds (exit code 1)")
    p.add_argument("-o", "--outdir", default=None,
                   help="run in this folder on a copy of the model; all outputs go there "
                        "(default: the model's folder)")
    add_output_arguments(p)
    return p


def run(args: argparse.Namespace) -> int:
    from ..stages import SolveOptions, solve_stage

    if args.timeout is not None and args.timeout <= 0:
        raise InputError(f"--timeout must be positive, got {args.timeout:g}")
    progress = solve_display(args)
    opt = SolveOptions(febio=args.febio, timeout=args.timeout, pictures=args.pictures,
                       vtu=args.vtu, renderer=None if args.renderer == "auto" else args.renderer)
    try:
        out = solve_stage(args.model, args.outdir, opt, progress=progress)
    except FebioNotFoundError as exc:
        if not args.json:
            raise
        sys.stdout.write(json.dumps({"status": NOT_FOUND, "message": str(exc),
                                     "exit_code": EXIT_CODES[NOT_FOUND]}, indent=2) + "\n")
        return EXIT_CODES[NOT_FOUND]
    finally:
        if progress is not None:
            progress.close()
    emit(out.value, out.summary["outputs"], args)
    return int(out.summary["exit_code"])
