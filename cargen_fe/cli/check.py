"""``cargen-fe check FILE``: element quality of a mesh file, a .feb model or a mesh folder."""

from __future__ import annotations

import argparse
import contextlib
import io
from pathlib import Path

from ..errors import CargenError, InputError
from ._common import add_output_flags, emit, say
from .mesh import add_threshold_flags, thresholds_from_args

HELP = "report the element quality of a mesh (any meshio format, a .feb, or a mesh folder)"
DESCRIPTION = """For a .feb file the FEBio 4.0 validator runs too (schema and FEBio's parser
rules). Tet, wedge and hex cells are measured (volume, dihedral angles, scaled Jacobian, radius,
aspect and edge ratios) against the gate. Exits 1 when an element fails the gate or the .feb has
errors."""
EXIT_FAILED = 1

#: meshio cell blocks that are checked, with their FEBio names.
_MESHIO_CELLS = {"tetra": "tet4", "wedge": "penta6", "hexahedron": "hex8"}


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("check", help=HELP, description=f"{HELP}. {DESCRIPTION}")
    p.add_argument("file", type=Path, metavar="FILE",
                   help="a volume mesh (VTU, VTK, MSH, INP, MESH, ...), a .feb, or a folder "
                        "written by 'cargen-fe mesh'")
    p.add_argument("--worst", type=int, default=5, metavar="N",
                   help="how many worst elements to list per failed check (default 5)")
    add_threshold_flags(p)
    add_output_flags(p)
    return p


def _parts_of_meshio(path: Path):
    import meshio
    import numpy as np

    from ..part import Part

    buf = io.StringIO()
    try:
        # meshio prints its errors and may call sys.exit; keep both inside this command
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
            mesh = meshio.read(path)
    except (Exception, SystemExit) as exc:
        said = " ".join(buf.getvalue().split())
        raise InputError(f"{path}: cannot read as a mesh: {said or exc}") from None
    parts, skipped = [], []
    counts: dict[str, int] = {}
    for block in mesh.cells:
        ct = _MESHIO_CELLS.get(block.type)
        if ct is None:
            if block.type not in ("vertex", "line", "triangle", "quad"):
                skipped.append(block.type)
            continue
        counts[ct] = counts.get(ct, 0) + 1
        name = f"{path.stem}:{ct}" + (f"#{counts[ct]}" if counts[ct] > 1 else "")
        parts.append(Part(name, "mesh", np.asarray(mesh.points[:, :3], dtype=np.float64),
                          np.asarray(block.data, dtype=np.int64), ct))
    if not parts:
        raise InputError(f"{path}: no tetra, wedge or hexahedron cells to check"
                         + (f" (found {sorted(set(skipped))})" if skipped else ""))
    return parts, skipped


def run(args: argparse.Namespace) -> int:
    from ..meshing.quality import quality_report
    from ..meshing.store import format_report_table

    path: Path = args.file
    if not path.exists():
        raise InputError(f"{path}: not found")
    th = thresholds_from_args(args)
    problems = []
    notes: list[str] = []
    if path.is_dir():
        from ..meshing.store import read_parts

        parts = read_parts(path)
    elif path.suffix.lower() == ".feb":
        from ..febio.reader import read_feb_parts
        from ..febio.validate import validate_feb

        say(args, f"validating {path} ...")
        problems = validate_feb(path)
        try:
            parts = read_feb_parts(path)
        except CargenError as exc:
            parts = []
            notes.append(f"mesh not readable: {exc}")
    else:
        parts, skipped = _parts_of_meshio(path)
        if skipped:
            notes.append(f"not checked (unsupported cell types): {sorted(set(skipped))}")
    reports = [quality_report(p, thresholds=th, n_worst=args.worst) for p in parts]
    errors = [q for q in problems if q.severity == "error"]
    passed = all(r.passed for r in reports) and not errors and bool(reports)
    lines = []
    if problems:
        from ..febio.validate import format_problems

        lines.append(f"{path.name}: {len(errors)} error(s), {len(problems) - len(errors)} "
                     "warning(s) from the FEBio 4.0 validator:")
        lines.append(format_problems(problems, limit=20))
        lines.append("")
    elif path.suffix.lower() == ".feb":
        lines.append(f"{path.name}: valid FEBio 4.0 (schema and parser rules)\n")
    if reports:
        lines.append(format_report_table(reports).rstrip())
    lines += notes
    verdict = "PASSED" if passed else "FAILED"
    fails = [r.message() for r in reports if not r.passed]
    lines.append(f"{path}: {verdict}" + (":\n" + "\n".join(fails) if fails else ""))
    summary = {"file": str(path), "passed": passed,
               "problems": [{"line": q.line, "severity": q.severity, "message": q.message,
                             "rule": getattr(q, "rule", "")} for q in problems],
               "parts": [r.to_dict() for r in reports], "notes": notes}
    emit(args, summary, "\n".join(lines))
    return 0 if passed else EXIT_FAILED
