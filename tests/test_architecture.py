"""The package's layers: no module imports a layer above its own (checked with ``ast``).

    base       errors, _version, _atomic, _process, records, topology, config, surface, part,
               stats
    geometry   geometry/, cleaning, io, phantom, render
    cartilage  cartilage/
    meshing    meshing/
    febio      febio/
    results    results/
    stages     stages, pipeline, provenance, batch/
    cli        cli/, __main__, the package's __init__ (the public API)

A module may import its own layer and any layer below, at module level or inside a
function: both count.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "cargen_fe"

LAYERS = [
    ("base", {"errors", "_version", "_atomic", "_process", "records", "topology", "config",
              "surface", "part", "stats"}),
    ("geometry", {"geometry", "cleaning", "io", "phantom", "render"}),
    ("cartilage", {"cartilage"}),
    ("meshing", {"meshing"}),
    ("febio", {"febio"}),
    ("results", {"results"}),
    ("stages", {"stages", "pipeline", "provenance", "batch"}),
    ("cli", {"cli", "__main__", "__init__"}),
]
RANK = {name: i for i, (_, names) in enumerate(LAYERS) for name in names}


def _unit(module: str) -> str:
    """``cargen_fe.meshing.bone`` -> ``meshing``; ``cargen_fe`` -> ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path, source: str | None = None) -> list[tuple[int, str]]:
    """(line, module) of every cargen_fe import in ``path`` (or in ``source`` placed there)."""
    rel = path.relative_to(PKG.parent).with_suffix("")
    pkg = list(rel.parts[:-1])
    out = []
    text = source if source is not None else path.read_text(encoding="utf-8")
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[:len(pkg) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
                if node.module is None:  # from . import x  /  from .. import x
                    out += [(node.lineno, f"{name}.{a.name}") for a in node.names]
                    continue
            else:
                name = node.module or ""
            out.append((node.lineno, name))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
    return [(line, m) for line, m in out if m == "cargen_fe" or m.startswith("cargen_fe.")]


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_module_has_a_layer():
    units = {_unit(".".join(p.relative_to(PKG.parent).with_suffix("").parts))
             for p in _modules()}
    assert units - set(RANK) == set()


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_no_module_imports_a_layer_above_it(path):
    me = _unit(".".join(path.relative_to(PKG.parent).with_suffix("").parts))
    bad = [f"line {line}: {mod} ({LAYERS[RANK[_unit(mod)]][0]} layer)"
           for line, mod in _imports(path) if RANK[_unit(mod)] > RANK[me]]
    assert not bad, (f"{path.relative_to(PKG)} ({LAYERS[RANK[me]][0]} layer) imports a layer "
                     "above it: " + "; ".join(bad))


def test_the_checker_sees_an_upward_import(tmp_path):
    """The check itself can fail: a relative import from geometry into febio is caught."""
    src = "import numpy\n\n\ndef f():\n    from ..febio import writer\n"
    mods = [m for _, m in _imports(PKG / "geometry" / "probe.py", src)]
    assert mods[0] == "cargen_fe.febio"
    assert RANK[_unit(mods[0])] > RANK["geometry"]
