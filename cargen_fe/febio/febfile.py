"""Reading ``.feb`` files: the one parser the model reader, the validator and the runner share.

:func:`parse_feb` parses a model with lxml (line numbers kept, comments dropped, huge text
allowed) and turns unreadable or malformed files into :class:`FebSyntaxError` naming the file
and line. With ``bulk=False`` it streams the file and drops the bulk rows (nodes, elements,
facets) as it goes, so the sections of a million-element model cost little memory.
:func:`number_list`, :func:`int_lists` and :func:`int_rows` parse the comma lists of bulk
text in one numpy call each. :func:`read_feb_info` reads what a model declares about its
outputs (files, final time, contacts, boundary conditions), for the runner and the summary.

Examples
--------
>>> from cargen_fe.febio.febfile import read_feb_info
>>> info = read_feb_info("model.feb")                       # doctest: +SKIP
>>> info.final_time, info.plot_file.name                    # doctest: +SKIP
(1.0, 'model.xplt')
>>> [c.primary for c in info.contacts if c.articulating]    # doctest: +SKIP
['scapula_cart_top']
"""

from __future__ import annotations

import functools
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["FebSyntaxError", "parse_feb", "xpath", "number_list", "int_lists", "int_rows",
           "LogfileSpec", "ContactSpec", "BoundarySpec", "FebInfo", "read_feb_info"]

_LOG_KINDS = {"node_data": "node", "element_data": "element", "face_data": "face",
              "surface_data": "surface", "domain_data": "domain",
              "rigid_body_data": "rigid_body", "rigid_connector_data": "rigid_connector"}
_SET_ATTRS = ("node_set", "elem_set", "surface", "domain", "item")
#: Tags of bulk rows (one per node, element or facet).
BULK_TAGS = frozenset({"node", "elem", "tri3", "quad4", "tri6", "quad8", "quad9", "tri7",
                       "line2", "e", "n", "face"})


class FebSyntaxError(InputError):
    """A ``.feb`` that cannot be read or is not well-formed XML; ``line`` where known."""

    def __init__(self, message: str, line: int | None = None) -> None:
        super().__init__(message)
        self.line = line


# ----------------------------------------------------------------------------- parsing
def parse_feb(path: str | os.PathLike[str], *, bulk: bool = True) -> Any:
    """Parse a ``.feb`` file; return the root element (``lxml.etree._Element``).

    Parameters
    ----------
    path : path-like
    bulk : bool
        Keep the bulk rows (default). ``False`` streams the file and drops them (the
        ``Nodes``/``Elements``/``Surface`` elements stay, with their attributes).

    Raises
    ------
    FebSyntaxError
        The file is missing, unreadable or not well-formed XML (with the line).
    """
    from lxml import etree

    p = Path(path)
    if not p.is_file():
        raise FebSyntaxError(f"{p}: FEBio model not found")
    try:
        if bulk:
            parser = etree.XMLParser(huge_tree=True, remove_comments=True, remove_pis=True)
            return etree.parse(str(p), parser).getroot()
        root = None
        for _, el in etree.iterparse(str(p), events=("end",), remove_comments=True,
                                     remove_pis=True, huge_tree=True):
            root = el
            if el.tag in BULK_TAGS:
                el.clear()
                parent = el.getparent()
                if parent is not None:
                    while el.getprevious() is not None:
                        del parent[0]
        return root
    except etree.XMLSyntaxError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else exc.lineno
        raise FebSyntaxError(f"{p.name}: not well-formed XML: {exc.msg}", line) from None
    except OSError as exc:
        raise FebSyntaxError(f"{p}: cannot read: {exc}") from None


@functools.cache
def xpath(expr: str) -> Any:
    """A compiled XPath returning plain strings (no per-result smart-string objects)."""
    from lxml import etree

    return etree.XPath(expr, smart_strings=False)


def number_list(text: str, dtype: Any) -> np.ndarray:
    """Parse a comma list with numpy in one call; ValueError on any bad token."""
    if not text.strip():
        return np.zeros(0, dtype=dtype)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            arr = np.fromstring(text, dtype=dtype, sep=",")
        except DeprecationWarning as exc:
            raise ValueError(str(exc)) from None
    if arr.size != text.count(",") + 1:
        raise ValueError("comma list could not be read to its end")
    return arr


def int_lists(texts: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenated integers of comma lists and the count per list; ValueError if bad."""
    if not texts:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    counts = np.char.count(np.array(texts), ",") + 1
    return number_list(",".join(texts), np.int64), counts


def int_rows(texts: list[str], width: int) -> np.ndarray:
    """(m, width) int64 of ``m`` comma lists of ``width`` integers; ValueError otherwise."""
    if not texts:
        return np.zeros((0, width), dtype=np.int64)
    flat = number_list(",".join(texts), np.int64)
    if flat.size != width * len(texts):
        raise ValueError(f"rows do not all have {width} entries")
    return flat.reshape(-1, width)


# ------------------------------------------------------------------- what a model declares
@dataclass(frozen=True)
class LogfileSpec:
    """One ``<Output><logfile>`` entry.

    Parameters
    ----------
    kind : str
        ``"node"``, ``"element"``, ``"face"``, ``"surface"``, ...
    columns : tuple of str
        The ``data`` names (``("ux", "uy", "uz")``).
    file : str
        File name as declared (relative to the model's folder), ``""`` when the data goes
        into the main log.
    set_name : str
        The ``node_set``/``elem_set``/``surface`` it covers, ``""`` for all.
    delim : str or None
        The declared ``delim``, None for FEBio's default (a space).
    """

    kind: str
    columns: tuple[str, ...]
    file: str
    set_name: str = ""
    delim: str | None = None


@dataclass(frozen=True)
class ContactSpec:
    """One ``<contact>`` with its surfaces resolved from the ``SurfacePair``."""

    name: str
    type: str
    primary: str
    secondary: str

    @property
    def articulating(self) -> bool:
        """True for sliding (load-transferring, separable) contacts; False for tied ones."""
        t = self.type.lower()
        return not t.startswith("tied") and "rigid" not in t


@dataclass(frozen=True)
class BoundarySpec:
    """One ``<bc>``: name, type and node set (``@surface:NAME`` kept as written)."""

    name: str
    type: str
    node_set: str


@dataclass(frozen=True)
class FebInfo:
    """Output-related facts of a ``.feb``.

    Parameters
    ----------
    path : Path
    final_time : float or None
        Sum over steps of ``time_steps * step_size``; None when no Control says.
    plot_file : Path
        Where the plot file goes (``<stem>.xplt`` unless ``<plotfile file=>``).
    log_file : Path
        The main log (``<stem>.log`` unless ``<logfile file=>``).
    logfiles : tuple of LogfileSpec
    contacts : tuple of ContactSpec
    boundaries : tuple of BoundarySpec
    domains : tuple of str
        ``Elements`` names in file order.
    plot_variables : tuple of str
        ``<plotfile><var type=>`` names.
    materials : tuple of (str, str)
        ``(name, type)`` of each material, in id order (a rigid body's reaction in a
        ``rigid_body_data`` logfile is listed by its material id).
    """

    path: Path
    final_time: float | None
    plot_file: Path
    log_file: Path
    logfiles: tuple[LogfileSpec, ...]
    contacts: tuple[ContactSpec, ...]
    boundaries: tuple[BoundarySpec, ...]
    domains: tuple[str, ...]
    plot_variables: tuple[str, ...] = ()
    materials: tuple[tuple[str, str], ...] = ()

    @property
    def folder(self) -> Path:
        return self.path.parent

    @property
    def articulating_surfaces(self) -> tuple[str, ...]:
        """Surfaces of sliding contacts, primary first, without repeats."""
        out: dict[str, None] = {}
        for c in self.contacts:
            if c.articulating:
                for s in (c.primary, c.secondary):
                    if s:
                        out.setdefault(s, None)
        return tuple(out)

    def output_files(self) -> tuple[Path, ...]:
        """Every file a run of this model writes (for clearing stale results)."""
        files = [self.log_file, self.plot_file, self.path.with_suffix(".dmp")]
        files += [self.folder / s.file for s in self.logfiles if s.file]
        return tuple(dict.fromkeys(files))


def _text(el: Any, tag: str) -> str | None:
    child = el.find(tag)
    return child.text.strip() if child is not None and child.text else None


def _control_time(ctrl: Any) -> float | None:
    steps, size = _text(ctrl, "time_steps"), _text(ctrl, "step_size")
    if steps is None or size is None:
        return None
    try:
        return float(steps) * float(size)
    except ValueError:
        return None


def read_feb_info(path: str | os.PathLike[str]) -> FebInfo:
    """Read the output-related parts of a ``.feb`` (see :class:`FebInfo`).

    Raises
    ------
    FebSyntaxError
        The file is missing or not well-formed XML.
    """
    path = Path(path)
    root = parse_feb(path, bulk=False)
    plot_name = path.with_suffix(".xplt").name
    log_name = path.with_suffix(".log").name
    pairs = {el.get("name", ""): (_text(el, "primary") or "", _text(el, "secondary") or "")
             for el in root.iter("SurfacePair")}
    contacts = []
    for el in root.iter("contact"):
        prim, sec = _text(el, "primary") or "", _text(el, "secondary") or ""
        pair = el.get("surface_pair", "")
        if pair and pair in pairs:
            prim, sec = pairs[pair]
        contacts.append(ContactSpec(name=el.get("name", ""), type=el.get("type", ""),
                                    primary=prim, secondary=sec))
    bcs = [BoundarySpec(el.get("name", ""), el.get("type", ""), el.get("node_set", ""))
           for el in root.iter("bc")]
    domains = [el.get("name", f"part{i + 1}") for i, el in enumerate(root.iter("Elements"))]
    materials = tuple((el.get("name", ""), el.get("type", ""))
                      for el in root.findall("Material/material"))
    plot_vars: list[str] = []
    for el in root.iter("plotfile"):
        plot_name = el.get("file") or plot_name
        plot_vars += [v.get("type", "") for v in el.findall("var")]
    logfiles: list[LogfileSpec] = []
    for el in root.findall("Output/logfile"):
        log_name = el.get("file") or log_name
        for child in el:
            if not isinstance(child.tag, str) or child.tag not in _LOG_KINDS:
                continue
            data = child.get("data", "")
            set_name = next((child.get(a) for a in _SET_ATTRS if child.get(a)), "")
            logfiles.append(LogfileSpec(
                kind=_LOG_KINDS[child.tag],
                columns=tuple(c.strip() for c in data.split(";") if c.strip()),
                file=child.get("file", ""), set_name=set_name or "",
                delim=child.get("delim")))
    step_times = [t for t in (_control_time(c) for c in root.iter("Control")
                              if c.getparent() is not root) if t is not None]
    top = root.find("Control")
    final = float(sum(step_times)) if step_times else (
        _control_time(top) if top is not None else None)
    return FebInfo(path=path, final_time=final, plot_file=path.parent / plot_name,
                   log_file=path.parent / log_name, logfiles=tuple(logfiles),
                   contacts=tuple(contacts), boundaries=tuple(bcs), domains=tuple(domains),
                   plot_variables=tuple(plot_vars), materials=materials)
