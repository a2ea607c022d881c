"""Helpers shared by the subcommand modules (output, parameters)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..cartilage.params import HipParams, load_params
from ..errors import InputError

__all__ = ["add_output_flags", "add_param_flags", "params_from_args", "emit", "say"]


def add_output_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true",
                   help="print a machine-readable JSON summary on stdout (nothing else)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print only warnings and errors")


def add_param_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", metavar="FILE", type=Path,
                   help="TOML file with [femoral], [acetabular], [interface] tables; missing "
                        "values keep the defaults (see README, 'Parameters')")
    p.add_argument("--set", metavar="SECTION.NAME=VALUE", action="append", default=[],
                   help="override one parameter, e.g. --set femoral.delta=4.5 "
                        "(repeatable; applied after --params)")
    p.add_argument("--units", choices=["auto", "mm", "cm", "m"], default="auto",
                   help="units of the bone files (default: auto = mm, or metres with a "
                        "warning when a bone is smaller than 1 unit across)")


def params_from_args(args: argparse.Namespace) -> HipParams:
    params = load_params(getattr(args, "params", None))
    for item in getattr(args, "set", []) or []:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise InputError(f"--set {item!r}: use SECTION.NAME=VALUE, e.g. femoral.delta=4.5")
        key, value = item.split("=", 1)
        section, name = key.split(".", 1)
        if section not in ("femoral", "acetabular", "interface"):
            raise InputError(f"--set {item!r}: section must be femoral, acetabular or interface")
        v: Any = value
        if value.lower() in ("inf", "+inf", "-inf"):
            v = float(value)
        params = params.override(section, **{name: v})
    return params


def emit(args: argparse.Namespace, summary: dict, text: str) -> None:
    """Print the JSON summary (``--json``) or the readable text (unless ``--quiet``)."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(summary, indent=2, default=str) + "\n")
    elif not getattr(args, "quiet", False):
        sys.stdout.write(text.rstrip() + "\n")


def say(args: argparse.Namespace, text: str) -> None:
    """A progress line on stderr (silent with --quiet or --json)."""
    if not getattr(args, "quiet", False) and not getattr(args, "json", False):
        sys.stderr.write(text.rstrip() + "\n")
        sys.stderr.flush()
