"""Stage provenance: what went into a stage's outputs, so unchanged stages can be skipped.

A stage is skipped when its inputs' bytes, its configuration and the versions it ran with are
the same. The versions include a digest of cargen_fe's own code and templates
(:func:`code_digest`): a development install keeps its version number while its code
changes, and a stage made by other code must be made again.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._atomic import write_text_atomic
from .records import read_json

__all__ = ["file_hash", "tree_digest", "code_digest", "tool_versions", "Provenance",
           "PROVENANCE_FILE"]

PROVENANCE_FILE = "provenance.json"


def file_hash(path: str | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while True:
            b = fh.read(chunk)
            if not b:
                break
            h.update(b)
    return h.hexdigest()


CODE_SUFFIXES = (".py", ".xml", ".toml", ".xsd", ".json")


def tree_digest(roots: Iterable[str | os.PathLike[str]],
                suffixes: tuple[str, ...] = CODE_SUFFIXES) -> str:
    """SHA-256 over the files below ``roots`` whose names end in ``suffixes``: each file's
    path relative to its root and its bytes, in sorted order (``__pycache__`` left out)."""
    h = hashlib.sha256()
    for k, root in enumerate(roots):
        base = Path(root)
        files = sorted(f for f in base.rglob("*") if f.is_file() and f.suffix in suffixes
                       and "__pycache__" not in f.parts)
        for f in files:
            h.update(f"{k}:{f.relative_to(base).as_posix()}\0{file_hash(f)}\0".encode())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """:func:`tree_digest` of the installed cargen_fe package and its templates (once per
    process; 16 hex digits)."""
    from importlib.resources import files

    package = Path(__file__).resolve().parent
    roots: list[Path] = [package]
    try:
        templates = Path(str(files("cargen_fe.templates")))
        if templates.is_dir() and package not in templates.parents:
            roots.append(templates)
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - templates not installed
        pass
    return tree_digest(roots)[:16]


def tool_versions() -> dict[str, str]:
    """Versions of cargen_fe and the libraries whose output it depends on."""
    from importlib.metadata import PackageNotFoundError, version

    from ._version import __version__

    out = {"cargen_fe": __version__, "cargen_fe_code": code_digest(),
           "python": platform.python_version()}
    for name in ("numpy", "scipy", "libigl", "tetgen", "pytetwild", "meshio", "lxml"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "missing"
    return out


@dataclass(frozen=True)
class Provenance:
    """The record written as ``provenance.json`` in a stage folder."""

    stage: str
    fingerprint: str
    inputs: dict[str, str]
    config: dict[str, Any]
    versions: dict[str, str]
    outputs: list[str]
    summary: dict[str, Any]
    seconds: float
    finished: str

    @staticmethod
    def fingerprint_of(stage: str, inputs: dict[str, str], config: dict[str, Any],
                       versions: dict[str, str]) -> str:
        blob = json.dumps({"stage": stage, "inputs": inputs, "config": config,
                           "versions": versions}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()

    def write(self, folder: Path) -> Path:
        return write_text_atomic(folder / PROVENANCE_FILE,
                                 json.dumps(self.__dict__, indent=2, default=str))

    @classmethod
    def read(cls, folder: Path) -> Provenance | None:
        data = read_json(folder / PROVENANCE_FILE, "stage record", default=None)
        try:
            return cls(**data) if isinstance(data, dict) else None
        except TypeError:
            return None

    @staticmethod
    def now() -> str:
        return time.strftime("%Y-%m-%dT%H:%M:%S%z")
