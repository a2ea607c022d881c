"""The generated pages of the documentation site: CLI, parameter and scenario references.

The docs build (``docs/_hooks.py``, an MkDocs hook) writes these pages from the code, so
they cannot drift from it; ``tests/test_docgen.py`` compares them with ``--help`` and with
the config dataclasses. This module needs neither MkDocs nor a docs install: every function
returns Markdown text.

- :func:`cli_reference`: every subcommand's arguments (from the argparse parsers of
  :mod:`cargen_fe.cli`) and its ``--help`` text verbatim;
- :func:`parameters_reference`: every cartilage, bone-meshing and gap-layer parameter with
  its default, the shoulder's and the paper's presets, unit, origin and meaning (from the
  dataclasses' fields and their numpydoc ``Attributes``);
- :func:`scenario_reference`: every scenario key with the value of each shipped template
  (``templates/*.toml``) and the template's comment.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import math
import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from importlib import resources
from typing import Any

from .joints import JOINTS

__all__ = ["HELP_COLUMNS", "help_text", "cli_parsers", "cli_reference", "docstring_attributes",
           "parameter_rows", "parameters_reference", "scenario_rows", "scenario_reference",
           "template_notes", "value_text", "PAGES", "generate"]

#: The terminal width the ``--help`` texts of the CLI reference are formatted at (the test
#: runs ``cargen-fe CMD --help`` with ``COLUMNS`` set to it).
HELP_COLUMNS = 100


@contextmanager
def _columns(n: int) -> Iterator[None]:
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(n)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def cli_parsers() -> dict[str, argparse.ArgumentParser]:
    """``{"": the main parser, "run": its subparser, ...}`` in the order of ``--help``."""
    from .cli import SUBCOMMANDS, build_parser

    with _columns(HELP_COLUMNS):
        main = build_parser()
    out: dict[str, argparse.ArgumentParser] = {"": main}
    for action in main._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name in SUBCOMMANDS:
                if name in action.choices:
                    out[name] = action.choices[name]
    return out


def help_text(command: str = "") -> str:
    """What ``cargen-fe [COMMAND] --help`` prints at :data:`HELP_COLUMNS` columns."""
    parser = cli_parsers()[command]
    with _columns(HELP_COLUMNS):
        return parser.format_help()


def _rst_to_md(text: str) -> str:
    """Docstring markup (``x``, :class:`~a.B`) as Markdown code spans."""
    text = re.sub(r":(?:class|func|meth|mod|data|attr|exc):`~?([^`]+)`",
                  lambda m: f"`{m.group(1).rsplit('.', 1)[-1]}`", text)
    return text.replace("``", "`")


def _cell(text: Any) -> str:
    """Text for a Markdown table cell."""
    s = _rst_to_md(str(text)).replace("|", "\\|").replace("\n", " ")
    return re.sub(r"\s+", " ", s).strip()


def _action_row(a: argparse.Action) -> tuple[str, str, str] | None:
    if a.help == argparse.SUPPRESS or isinstance(a, argparse._SubParsersAction):
        return None
    if a.option_strings:
        name = ", ".join(f"`{o}`" for o in a.option_strings)
        if a.nargs != 0:
            metavar = a.metavar or (a.dest.upper() if not a.choices else
                                    "{" + ",".join(map(str, a.choices)) + "}")
            if isinstance(metavar, tuple):
                metavar = " ".join(metavar)
            if a.nargs not in (None, 1):
                metavar = {"?": f"[{metavar}]", "*": f"[{metavar} ...]",
                           "+": f"{metavar} [...]"}.get(str(a.nargs), f"{metavar} x {a.nargs}")
            name += f" `{metavar}`"
    else:
        name = f"`{a.metavar or a.dest}`" + (" (optional)" if a.nargs in ("?", "*") else "")
    default = ""
    if a.default not in (None, False, argparse.SUPPRESS, []) and a.nargs != 0:
        default = f"`{a.default}`"
    choices = ", ".join(f"`{c}`" for c in a.choices) if a.choices else ""
    helptext = (a.help or "") % {"default": a.default, "prog": "", "choices": choices} \
        if a.help and "%(" in a.help else (a.help or "")
    if choices and a.option_strings:
        helptext += f" (one of {choices})"
    return name, default, helptext


def cli_reference() -> str:
    """The CLI reference page: per command its description, a table of its arguments, and its
    ``--help`` text."""
    from ._version import DOCS_URL
    from .cli import EXIT_ERROR, EXIT_FAILED, EXIT_OK, GUIDES

    lines = ["# Command line", "",
             "Generated from the argparse parsers of `cargen_fe.cli` when the site is built "
             "(`cargen_fe._docgen.cli_reference`); `tests/test_docgen.py` checks it against "
             "`cargen-fe COMMAND --help`. Common flags: `--json` (a machine-readable summary "
             "on stdout, nothing else), `-q/--quiet`, `-v/--verbose` (before the command); "
             "`cargen-fe --version` lists the versions of the tools it drives.", "",
             f"Exit codes: {EXIT_OK} ok, {EXIT_FAILED} a check failed (quality gate, "
             f"validation, FEBio ended abnormally), {EXIT_ERROR} bad input or usage, 3 FEBio "
             "not found (`solve`, `run --solve`); `batch` also 130 when interrupted.", ""]
    for name, parser in cli_parsers().items():
        title = "cargen-fe" + (f" {name}" if name else "")
        lines += [f"## {title}", ""]
        if parser.description:
            lines += [_cell(parser.description), ""]
        guide = GUIDES.get(name)
        if guide is not None:
            rel = "../" + guide.rstrip("/") + ".md"
            lines += [f"Explained in [{guide.rstrip('/')}]({rel}) "
                      f"(`--help` links it: {DOCS_URL}{guide}).", ""]
        rows = [r for a in parser._actions if (r := _action_row(a)) is not None]
        if rows:
            lines += ["| argument | default | meaning |", "|---|---|---|"]
            lines += [f"| {n} | {d} | {_cell(h)} |" for n, d, h in rows]
            lines.append("")
        lines += [f'??? note "`{title} --help`"', "", "    ```text"]
        lines += [("    " + x).rstrip() for x in help_text(name).rstrip("\n").split("\n")]
        lines += ["    ```", ""]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ parameters
_ATTR_HEAD = re.compile(r"^(?P<names>[A-Za-z_][\w, ]*?)(\s*:\s*(?P<type>.*))?$")


def docstring_attributes(cls: type) -> dict[str, str]:
    """``{field: description}`` from the numpydoc ``Attributes`` section of ``cls`` and of
    its bases (a name listed with others, ``kappa_min, kappa_max : float``, gets the shared
    text)."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        doc = inspect.cleandoc(klass.__dict__.get("__doc__") or "")
        lines = doc.split("\n")
        try:
            start = next(i for i, x in enumerate(lines) if x.strip() == "Attributes") + 2
        except StopIteration:
            continue
        entries: list[tuple[list[str], list[str]]] = []
        for line in lines[start:]:
            if line and not line.startswith(" "):
                m = _ATTR_HEAD.match(line.strip())
                if m is None or line.strip().endswith("---"):
                    break
                names = [x.strip() for x in m.group("names").split(",") if x.strip()]
                entries.append((names, []))
            elif line.strip() and entries:
                entries[-1][1].append(line.strip())
        for names, text in entries:
            desc = " ".join(text).strip()
            for n in names:
                if desc or n not in out:
                    out[n] = desc
    return out


def value_text(v: Any) -> str:
    """A value as it is written in a TOML file (``inf``, ``true``, ``"mean"``)."""
    if v is None:
        return "not set"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(value_text(x) for x in v) + "]"
    return str(v)


_UNITS = [(r"than this fraction", ""), (r"\(1/mm", "1/mm"), (r"mm\^2", "mm^2"),
          (r"\(mm\b|\bmm\)|\(mm,|in mm\b", "mm"),
          (r"degrees", "deg"), (r"\bMPa\b", "MPa"), (r"\(N\)|\bN\b", "N")]


def _unit(desc: str) -> str:
    for pattern, unit in _UNITS:
        if re.search(pattern, desc):
            return unit
    return ""


def parameter_rows() -> list[dict[str, Any]]:
    """One row per parameter: ``key`` (as ``--set`` takes it), ``default``, ``shoulder``,
    ``paper`` (the presets' values), ``unit``, ``origin`` and ``meaning``."""
    from .bones.params import BoneMeshParams
    from .cartilage.params import DERIVED, CartilageParams, GapParams

    hip, shoulder, paper = (CartilageParams(), CartilageParams.for_joint("shoulder"),
                            CartilageParams.paper())
    rows: list[dict[str, Any]] = []
    for f in dataclasses.fields(hip):
        if f.name == "joint":
            continue
        sec = getattr(hip, f.name)
        notes = docstring_attributes(type(sec))
        for g in dataclasses.fields(sec):
            key = f"{f.name}.{g.name}"
            desc = notes.get(g.name, "")
            rows.append({
                "section": hip.section_name(f.name),
                "key": f"{hip.section_name(f.name)}.{g.name}",
                "shoulder_key": f"{shoulder.section_name(f.name)}.{g.name}",
                "field": g.name, "class": type(sec).__name__,
                "default": getattr(sec, g.name),
                "shoulder": getattr(getattr(shoulder, f.name), g.name),
                "paper": getattr(getattr(paper, f.name), g.name),
                "unit": _unit(desc),
                "origin": (f"derived from the joint when not set: {DERIVED[key]}"
                           if key in DERIVED else "default"),
                "meaning": desc})
    extra: list[tuple[str, Any]] = [("bone_mesh", BoneMeshParams())]
    gap = GapParams()
    extra += [(f.name, getattr(gap, f.name)) for f in dataclasses.fields(gap)]
    for section, sec in extra:
        notes = docstring_attributes(type(sec))
        for g in dataclasses.fields(sec):
            desc = notes.get(g.name, "")
            derived = section in ("sacroiliac", "pubic") and g.name == "delta"
            rows.append({
                "section": section, "key": f"{section}.{g.name}",
                "shoulder_key": f"{section}.{g.name}", "field": g.name,
                "class": type(sec).__name__, "default": getattr(sec, g.name),
                "shoulder": getattr(sec, g.name), "paper": getattr(sec, g.name),
                "unit": _unit(desc),
                "origin": ("derived from the joint when 0: core gap + delta_margin"
                           if derived else "default"),
                "meaning": desc})
    return rows


def parameters_reference() -> str:
    """The parameter reference page (one table per section)."""
    lines = ["# Parameters", "",
             "Generated from the parameter dataclasses (`CartilageParams` and its sections, "
             "`BoneMeshParams`, `GapParams`) and their docstrings when the site is built "
             "(`cargen_fe._docgen.parameters_reference`; `tests/test_docgen.py` checks it "
             "against `dataclasses.fields`). Set a value with `--set SECTION.KEY=VALUE` or a "
             "`--params FILE` TOML holding only the values it changes "
             "([how-to](../how-to/change-parameter.md)). The joints' cartilage sections: "
             + ", ".join(f"the {j.name}'s `[{j.head.cartilage}]` and `[{j.socket.cartilage}]`"
                         for j in JOINTS.values())
             + " (`head` and `socket` are accepted for any). *shoulder* and *paper* show the "
             "`--joint shoulder` and `--params paper` presets where they differ from the "
             "default.", ""]
    rows = parameter_rows()
    section = None
    for r in rows:
        if r["section"] != section:
            section = r["section"]
            cls = r["class"]
            alias = ""
            if r["shoulder_key"].split(".")[0] != section:
                alias = f" (shoulder: `[{r['shoulder_key'].split('.')[0]}]`)"
            lines += ["", f"## `[{section}]`{alias}", "",
                      f"Class `{cls}`.", "",
                      "| key | default | shoulder | paper | unit | origin | meaning |",
                      "|---|---|---|---|---|---|---|"]
        sh = value_text(r["shoulder"]) if r["shoulder"] != r["default"] else ""
        pa = value_text(r["paper"]) if r["paper"] != r["default"] else ""
        lines.append(f"| `{r['key']}` | `{value_text(r['default'])}` | "
                     f"{f'`{sh}`' if sh else ''} | {f'`{pa}`' if pa else ''} | {r['unit']} | "
                     f"{_cell(r['origin'])} | {_cell(r['meaning'])} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- scenario
def template_notes(text: str) -> dict[str, str]:
    """``{"SECTION.KEY": comment}`` of a scenario template: the comment after a key and the
    comment lines just above it."""
    notes: dict[str, str] = {}
    section = ""
    pending: list[str] = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            pending = []
            continue
        if line.startswith("#"):
            pending.append(line.lstrip("#").strip())
            continue
        m = re.match(r"^\[([\w.]+)\]", line)
        if m:
            section, pending = m.group(1), []
            continue
        m = re.match(r"^([\w]+)\s*=\s*(.*)$", line)
        if m:
            key = f"{section}.{m.group(1)}" if section else m.group(1)
            trailing = ""
            if "#" in m.group(2):
                value, _, trailing = m.group(2).partition("#")
                if value.count('"') % 2:  # the # is inside a string
                    trailing = ""
            above = pending if section else []  # above a top-level key: the file's header
            notes[key] = " ".join([*above, trailing.strip()]).strip()
            pending = []
    return notes


def _templates() -> dict[str, str]:
    files = resources.files("cargen_fe.templates")
    return {p.name: p.read_text(encoding="utf-8") for p in sorted(files.iterdir(),
            key=lambda p: p.name) if p.name.endswith(".toml")}


def scenario_rows() -> list[dict[str, Any]]:
    """One row per scenario key: ``key``, ``default`` (the :class:`Scenario` class default),
    ``templates`` (``{template file: value}``) and ``meaning`` (the templates' comment)."""
    from .config import load_toml_overrides
    from .febio.scenario import Scenario

    base = Scenario()
    texts = _templates()
    values = {name: load_toml_overrides(text=t, where=name) for name, t in texts.items()}
    notes = {name: template_notes(t) for name, t in texts.items()}
    rows = []
    for f in dataclasses.fields(base):
        sec = getattr(base, f.name)
        if dataclasses.is_dataclass(sec):
            keys = [(f"{f.name}.{g.name}", getattr(sec, g.name))
                    for g in dataclasses.fields(sec)]
        else:
            keys = [(f.name, sec)]
        for key, default in keys:
            meaning = next((n[key] for n in notes.values() if n.get(key)), "")
            rows.append({"key": key, "default": default,
                         "templates": {name: values[name].get(key) for name in texts},
                         "meaning": meaning})
    return rows


def scenario_reference() -> str:
    """The scenario reference page."""
    names = list(_templates())
    lines = ["# Scenario keys", "",
             "The FEBio load case (`Scenario`): generated from the dataclasses of "
             "`cargen_fe.febio.scenario` and the shipped templates "
             f"({', '.join(f'`templates/{n}`' for n in names)}) when the site is built "
             "(`cargen_fe._docgen.scenario_reference`). A joint's model starts from its "
             "template; `--scenario FILE` takes a TOML file with just the values it changes "
             "and `--set SECTION.KEY=VALUE` one value; the scenario used is written beside "
             "the model as `model.scenario.toml`. A blank template cell: the template leaves "
             "the key at the class default. Units: mm, N, MPa, s.", ""]
    section = None
    for r in scenario_rows():
        sec = r["key"].split(".")[0] if "." in r["key"] else ""
        if sec != section:
            section = sec
            lines += ["", f"## `[{sec}]`" if sec else "## top level", "",
                      "| key | default | " + " | ".join(f"`{n}`" for n in names)
                      + " | meaning (template comment) |",
                      "|---|---|" + "---|" * len(names) + "---|"]
        cells = [f"`{value_text(v)}`" if v is not None else "" for v in r["templates"].values()]
        lines.append(f"| `{r['key']}` | `{value_text(r['default'])}` | " + " | ".join(cells)
                     + f" | {_cell(r['meaning'])} |")
    return "\n".join(lines) + "\n"


#: The generated pages: path in the site -> the function that writes it.
PAGES = {"reference/cli.md": cli_reference,
         "reference/parameters.md": parameters_reference,
         "reference/scenario.md": scenario_reference}


def generate() -> dict[str, str]:
    """``{site path: Markdown}`` of every generated page."""
    return {path: fn() for path, fn in PAGES.items()}
