"""What a solved ``.feb`` says about its outputs: files, final time, contacts, sets.

The runner needs the final time (for progress) and the names of the files FEBio will write
(to clear stale ones); the summary needs the declared logfiles, which contacts articulate
(sliding, not tied) and which node sets are held. This module reads only that, streaming
the XML so a model with a million elements costs little memory.

Examples
--------
>>> from cargen_fe.results.febinfo import read_feb_info
>>> info = read_feb_info("model.feb")                       # doctest: +SKIP
>>> info.final_time, info.plot_file.name                    # doctest: +SKIP
(1.0, 'model.xplt')
>>> [c.primary for c in info.contacts if c.articulating]    # doctest: +SKIP
['femur_cart_top']
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

__all__ = ["LogfileSpec", "ContactSpec", "BoundarySpec", "FebInfo", "read_feb_info"]

_LOG_KINDS = {"node_data": "node", "element_data": "element", "face_data": "face",
              "surface_data": "surface", "domain_data": "domain",
              "rigid_body_data": "rigid_body", "rigid_connector_data": "rigid_connector"}
_SET_ATTRS = ("node_set", "elem_set", "surface", "domain", "item")
_BULK = {"node", "elem", "tri3", "quad4", "tri6", "quad8", "quad9", "tri7", "line2", "e",
         "n", "face"}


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


def _text(el, tag: str) -> str | None:
    child = el.find(tag)
    return child.text.strip() if child is not None and child.text else None


def _control_time(ctrl) -> float | None:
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
    InputError
        The file is missing or not well-formed XML.
    """
    from lxml import etree

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: FEBio model not found")
    plot_name = path.with_suffix(".xplt").name
    log_name = path.with_suffix(".log").name
    logfiles: list[LogfileSpec] = []
    pairs: dict[str, tuple[str, str]] = {}
    raw_contacts: list[tuple[str, str, str, str, str]] = []
    bcs: list[BoundarySpec] = []
    domains: list[str] = []
    plot_vars: list[str] = []
    times: list[float] = []
    root_time: float | None = None
    try:
        for event, el in etree.iterparse(str(path), events=("start", "end"),
                                         remove_comments=True, huge_tree=True):
            tag = el.tag if isinstance(el.tag, str) else ""
            if event == "start":
                if tag == "Elements":
                    domains.append(el.get("name", f"part{len(domains) + 1}"))
                continue
            if tag in _BULK:
                el.clear()
                parent = el.getparent()
                if parent is not None:
                    while el.getprevious() is not None:
                        del parent[0]
                continue
            parent = el.getparent()
            ptag = parent.tag if parent is not None and isinstance(parent.tag, str) else ""
            if tag == "Control":
                t = _control_time(el)
                if ptag == "febio_spec":
                    root_time = t
                elif t is not None:
                    times.append(t)
            elif tag == "SurfacePair":
                pairs[el.get("name", "")] = (_text(el, "primary") or "",
                                             _text(el, "secondary") or "")
            elif tag == "contact":
                raw_contacts.append((el.get("name", ""), el.get("type", ""),
                                     el.get("surface_pair", ""), _text(el, "primary") or "",
                                     _text(el, "secondary") or ""))
            elif tag == "bc":
                bcs.append(BoundarySpec(el.get("name", ""), el.get("type", ""),
                                        el.get("node_set", "")))
            elif tag == "plotfile":
                if el.get("file"):
                    plot_name = el.get("file")
                plot_vars += [v.get("type", "") for v in el.findall("var")]
            elif tag == "logfile" and ptag == "Output":
                if el.get("file"):
                    log_name = el.get("file")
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
    except etree.XMLSyntaxError as exc:
        raise InputError(f"{path}: not well-formed XML: {exc}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc}") from None
    contacts = []
    for name, ctype, pair, prim, sec in raw_contacts:
        if pair and pair in pairs:
            prim, sec = pairs[pair]
        contacts.append(ContactSpec(name=name, type=ctype, primary=prim, secondary=sec))
    final: float | None
    if times:
        final = float(sum(times))
    else:
        final = root_time
    return FebInfo(path=path, final_time=final, plot_file=path.parent / plot_name,
                   log_file=path.parent / log_name, logfiles=tuple(logfiles),
                   contacts=tuple(contacts), boundaries=tuple(bcs), domains=tuple(domains),
                   plot_variables=tuple(plot_vars))
