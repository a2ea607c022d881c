"""The load cases of every joint preset, and cases read from a TOML file.

A :class:`~.case.LoadCase` is the force on a joint's head at one instant, in % body weight
(in-vivo data) or N (a cadaver study's load), in the frame of one of the joint's bones. The
built-in cases are the joints' own, each with its sources: the hip's in :mod:`.hip_cases`
(instrumented implants), the shoulder's in :mod:`.shoulder_cases`. A user who has other data
adds cases with a load file (:func:`read_load_cases`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import tomllib

from ..errors import InputError
from .case import LoadCase
from .hip_cases import HIP_CASES, HIP_REFERENCES, WALKING_DIRECTION
from .reference import Reference
from .shoulder_cases import SHOULDER_CASES, SHOULDER_REFERENCES

__all__ = ["LoadCase", "HIP_CASES", "SHOULDER_CASES", "load_cases", "get_load_case",
           "read_load_cases", "WALKING_DIRECTION", "references_for", "REFERENCES"]

#: Every joint's published contact results.
REFERENCES: tuple[Reference, ...] = (*HIP_REFERENCES, *SHOULDER_REFERENCES)


def references_for(case: str) -> tuple[Reference, ...]:
    """The published results a case is compared with (:meth:`.Reference.matches`): those
    naming the case first, then those of its kind (a prefix)."""
    exact = [r for r in REFERENCES if case in r.cases]
    return (*exact, *(r for r in REFERENCES if r.matches(case) and r not in exact))


def load_cases(joint: str | None = None, extra: tuple[LoadCase, ...] = ()
               ) -> tuple[LoadCase, ...]:
    """The built-in cases (of one joint, or all), then ``extra``."""
    cases = (*HIP_CASES, *SHOULDER_CASES, *extra)
    return tuple(c for c in cases if joint is None or c.joint == joint)


def get_load_case(name: str, joint: str = "hip", extra: tuple[LoadCase, ...] = ()
                  ) -> LoadCase:
    """The case called ``name`` for ``joint``.

    Raises
    ------
    InputError
        No such case (the message lists the joint's cases).
    """
    cases = load_cases(joint, extra)
    for c in cases:
        if c.name == name:
            return c
    have = ", ".join(c.name for c in cases) or "none"
    raise InputError(f"unknown load case {name!r} for the {joint} (cases: {have}; "
                     "'cargen-fe loads' lists them with their sources)")


def read_load_cases(path: str | os.PathLike[str], joint: str = "hip") -> tuple[LoadCase, ...]:
    """Load cases from a TOML file: one ``[[case]]`` table per case.

    Each needs ``name``, the force - ``force_bw`` (three numbers, % BW) or ``force_n``
    (three numbers, N) - and ``source``; optional ``frame`` (``head``, the default: the head
    bone's frame; or ``socket``), ``joint``, ``activity``, ``direction_source``,
    ``hip_angles``, ``note``.

    Raises
    ------
    InputError
        The file is missing or malformed, or a case lacks a key or its source.
    """
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p}: load case file not found") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise InputError(f"{p}: not a readable TOML file ({e})") from None
    tables = doc.get("case")
    if not isinstance(tables, list) or not tables:
        raise InputError(f"{p}: no [[case]] tables")
    out = []
    for i, t in enumerate(tables):
        where = f"{p}: case {i + 1}"
        for key in ("name", "source"):
            if key not in t:
                raise InputError(f"{where} has no {key!r} (every case needs name, force_bw "
                                 "or force_n, and source)")
        keys = [k for k in ("force_bw", "force_n") if k in t]
        if len(keys) != 1:
            raise InputError(f"{where} ({t['name']}): give the force as force_bw (% BW) or "
                             "force_n (N), one of them")
        key = keys[0]
        units, top = ("bw", 1000.0) if key == "force_bw" else ("N", 20000.0)
        f = t[key]
        if (not isinstance(f, list) or len(f) != 3
                or not all(isinstance(v, (int, float)) for v in f)):
            raise InputError(f"{where} ({t['name']}): {key} must be three numbers "
                             f"({'% BW' if units == 'bw' else 'N'})")
        if not 0 < math.sqrt(sum(v * v for v in f)) <= top:
            raise InputError(f"{where} ({t['name']}): the force must be between 0 and "
                             f"{top:g} {'% BW' if units == 'bw' else 'N'}")
        angles = t.get("hip_angles")
        out.append(LoadCase(str(t["name"]), str(t.get("joint", joint)),
                            str(t.get("activity", t["name"])),
                            (float(f[0]), float(f[1]), float(f[2])), str(t["source"]),
                            str(t.get("direction_source", t["source"])),
                            tuple(float(a) for a in angles) if angles else None,  # type: ignore[arg-type]
                            str(t.get("note", "")), units=units,
                            frame=str(t.get("frame", "head"))))
    return tuple(out)
