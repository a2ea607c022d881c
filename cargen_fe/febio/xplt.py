"""Reader for FEBio's binary plot file (``.xplt``), versions 0x30-0x35 (FEBio 3 and 4).

The layout follows FEBio's own writer (``FEBioPlot/FEBioPlotFile.cpp``, ``PltArchive``):
a little-endian ``uint32`` magic ``0x00464542``, then nested chunks ``uint32 id``,
``uint32 size``, payload. The file holds one ROOT chunk (header and dictionary), one MESH
chunk (nodes, domains, surfaces, sets), then one STATE chunk per output time. When the
header's compression flag is set, every chunk after the first MESH is its own zlib stream.

Big arrays are read in bulk with :func:`numpy.frombuffer`: FEBio writes every element of a
domain (and every face of a surface) as a chunk of the same size, so a domain's element
list is a single ``(n, k + 3)`` view. Unknown chunks are skipped with a warning; a truncated
or foreign file raises :class:`~cargen_fe.errors.ResultsError` naming the file.

Examples
--------
>>> from cargen_fe.febio.xplt import read_xplt
>>> plot = read_xplt("model.xplt")                          # doctest: +SKIP
>>> plot.times                                              # doctest: +SKIP
array([0. , 0.1, ..., 1. ])
>>> stress = plot.element_data("stress", "humerus_cart")    # doctest: +SKIP
>>> stress.shape                                            # (elements, 6)  # doctest: +SKIP
"""

from __future__ import annotations

import logging
import os
import struct
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np

from ..errors import ResultsError

__all__ = [
    "MAGIC",
    "SUPPORTED_VERSIONS",
    "ELEMENT_TYPES",
    "VAR_TYPES",
    "STORAGE_FORMATS",
    "DictItem",
    "PlotDomain",
    "PlotSurface",
    "PlotMesh",
    "PlotState",
    "PlotFile",
    "read_xplt",
]

logger = logging.getLogger(__name__)

#: First four bytes of every plot file ('FEB\0' little-endian).
MAGIC = 0x00464542
#: Plot file versions this reader understands (FEBio 3.x and 4.x).
SUPPORTED_VERSIONS = range(0x30, 0x36)

# --- chunk ids (FEBioPlotFile.h) ---------------------------------------------------------
ROOT = 0x01000000
HEADER = 0x01010000
HDR_VERSION = 0x01010001
HDR_COMPRESSION = 0x01010004
HDR_AUTHOR = 0x01010005
HDR_SOFTWARE = 0x01010006
HDR_UNITS = 0x01010007
DICTIONARY = 0x01020000
DIC_ITEM = 0x01020001
DIC_ITEM_TYPE = 0x01020002
DIC_ITEM_FMT = 0x01020003
DIC_ITEM_NAME = 0x01020004
DIC_ITEM_ARRAYSIZE = 0x01020005
DIC_ITEM_ARRAYNAME = 0x01020006
DIC_ITEM_UNITS = 0x01020007
DIC_GLOBAL = 0x01021000
DIC_NODAL = 0x01023000
DIC_DOMAIN = 0x01024000
DIC_SURFACE = 0x01025000
DIC_EDGE = 0x01026000
MESH = 0x01040000
NODE_SECTION = 0x01041000
NODE_HEADER = 0x01041100
NODE_SIZE = 0x01041101
NODE_DIM = 0x01041102
NODE_NAME = 0x01041103
NODE_COORDS = 0x01041200
DOMAIN_SECTION = 0x01042000
DOMAIN = 0x01042100
DOMAIN_HDR = 0x01042101
DOM_ELEM_TYPE = 0x01042102
DOM_PART_ID = 0x01042103
DOM_ELEMS = 0x01032104  # sic: FEBio uses 0x0103.... for these two
DOM_NAME = 0x01032105
DOM_ELEM_LIST = 0x01042200
ELEMENT = 0x01042201
SURFACE_SECTION = 0x01043000
SURFACE = 0x01043100
SURFACE_HDR = 0x01043101
SURFACE_ID = 0x01043102
SURFACE_FACES = 0x01043103
SURFACE_NAME = 0x01043104
SURFACE_MAX_FACET_NODES = 0x01043105
FACE_LIST = 0x01043200
FACE = 0x01043201
NODESET_SECTION = 0x01044000
NODESET = 0x01044100
NODESET_HDR = 0x01044101
NODESET_ID = 0x01044102
NODESET_NAME = 0x01044103
NODESET_SIZE = 0x01044104
NODESET_LIST = 0x01044200
PARTS_SECTION = 0x01045000
PART = 0x01045100
PART_ID = 0x01045101
PART_NAME = 0x01045102
ELEMENTSET_SECTION = 0x01046000
ELEMENTSET = 0x01046100
ELEMENTSET_HDR = 0x01046101
ELEMENTSET_ID = 0x01046102
ELEMENTSET_NAME = 0x01046103
ELEMENTSET_SIZE = 0x01046104
ELEMENTSET_LIST = 0x01046200
FACETSET_SECTION = 0x01047000
FACETSET = 0x01047100
FACETSET_HDR = 0x01047101
FACETSET_ID = 0x01047102
FACETSET_NAME = 0x01047103
FACETSET_SIZE = 0x01047104
FACETSET_MAXNODES = 0x01047105
FACETSET_LIST = 0x01047200
FACET = 0x01047201
EDGE_SECTION = 0x01048000
OBJECTS_SECTION = 0x01050000
STATE = 0x02000000
STATE_HEADER = 0x02010000
STATE_HDR_ID = 0x02010001
STATE_HDR_TIME = 0x02010002
STATE_STATUS = 0x02010003
STATE_DATA = 0x02020000
STATE_VARIABLE = 0x02020001
STATE_VAR_ID = 0x02020002
STATE_VAR_DATA = 0x02020003
GLOBAL_DATA = 0x02020100
NODE_DATA = 0x02020300
ELEMENT_DATA = 0x02020400
FACE_DATA = 0x02020500
EDGE_DATA = 0x02020600
MESH_STATE = 0x02030000
ELEMENT_STATE = 0x02030001
OBJECTS_STATE = 0x02040000

#: Plot element type code -> (name, nodes per element), FEBioPlotFile::Elem_Type order.
ELEMENT_TYPES: Mapping[int, tuple[str, int]] = MappingProxyType({
    0: ("hex8", 8), 1: ("penta6", 6), 2: ("tet4", 4), 3: ("quad4", 4), 4: ("tri3", 3),
    5: ("line2", 2), 6: ("hex20", 20), 7: ("tet10", 10), 8: ("tet15", 15), 9: ("hex27", 27),
    10: ("tri6", 6), 11: ("quad8", 8), 12: ("quad9", 9), 13: ("penta15", 15),
    14: ("tet20", 20), 15: ("tri10", 10), 16: ("pyra5", 5), 17: ("tet5", 5),
    18: ("pyra13", 13), 19: ("line3", 3),
})
#: Variable type code -> (name, floats per value; 0 = from the array size).
VAR_TYPES: Mapping[int, tuple[str, int]] = MappingProxyType({
    0: ("float", 1), 1: ("vec3f", 3), 2: ("mat3fs", 6), 3: ("mat3fd", 3), 4: ("tens4fs", 21),
    5: ("mat3f", 9), 6: ("array", 0), 7: ("array_vec3f", 0),
})
#: Storage format code -> name.
STORAGE_FORMATS: Mapping[int, str] = MappingProxyType({
    0: "node", 1: "item", 2: "mult", 3: "region", 4: "matpoints"})

_DICT_REGIONS = {DIC_GLOBAL: "global", DIC_NODAL: "node", DIC_DOMAIN: "domain",
                 DIC_SURFACE: "surface", DIC_EDGE: "edge"}
_DATA_REGIONS = {GLOBAL_DATA: "global", NODE_DATA: "node", ELEMENT_DATA: "domain",
                 FACE_DATA: "surface", EDGE_DATA: "edge"}
_HDR = struct.Struct("<II")
_STR_SIZE = 64
_ZSTEP = 1 << 22  # bytes of compressed input handed to zlib at a time


# --- data types --------------------------------------------------------------------------


T = TypeVar("T")


def named(items: Sequence[T], name: str, what: str, key: str = "name") -> T:
    """The item whose ``key`` attribute is ``name``; KeyError listing the names otherwise."""
    for item in items:
        if getattr(item, key) == name:
            return item
    names = ", ".join(str(getattr(i, key)) for i in items) or "none"
    raise KeyError(f"no {what} {name!r}; {what}s: {names}")


def _frozen(a: np.ndarray) -> np.ndarray:
    if a.flags.writeable:
        a.flags.writeable = False
    return a


def _first_appearance(flat: np.ndarray) -> np.ndarray:
    """Unique values in the order they first appear (FEBio's node order for region data)."""
    uniq, first = np.unique(flat, return_index=True)
    return _frozen(uniq[np.argsort(first, kind="stable")])


@dataclass(frozen=True, eq=False)
class DictItem:
    """One plot variable declared in the dictionary.

    Parameters
    ----------
    name : str
        Variable name as FEBio writes it (``"stress"``, ``"contact pressure"``).
    region : {"global", "node", "domain", "surface", "edge"}
        Where its values live.
    var_type : int
        FEBio ``Var_Type`` code (see :data:`VAR_TYPES`).
    fmt : int
        FEBio ``Storage_Fmt`` code (see :data:`STORAGE_FORMATS`).
    array_size : int
        Entries of an array variable (0 otherwise).
    array_names : tuple of str
        Names of the array entries, when FEBio wrote them.
    units : str
        Unit string (version 4 files with units), else ``""``.
    """

    name: str
    region: str
    var_type: int
    fmt: int
    array_size: int = 0
    array_names: tuple[str, ...] = ()
    units: str = ""

    @property
    def type_name(self) -> str:
        return VAR_TYPES.get(self.var_type, (f"type{self.var_type}", 0))[0]

    @property
    def format_name(self) -> str:
        return STORAGE_FORMATS.get(self.fmt, f"fmt{self.fmt}")

    @property
    def n_components(self) -> int:
        """Floats per value (6 for a symmetric tensor xx, yy, zz, xy, yz, xz)."""
        if self.var_type == 6:
            return max(self.array_size, 1)
        if self.var_type == 7:
            return 3 * max(self.array_size, 1)
        return VAR_TYPES.get(self.var_type, ("", 1))[1]


@dataclass(frozen=True, eq=False)
class PlotDomain:
    """One element domain of the plot mesh.

    Parameters
    ----------
    name : str
        Domain name (the ``Elements name=`` of the .feb).
    cell_type : str
        Element type name (``"tet4"``, ``"hex8"``, ...).
    part_id : int
        Material id (1-based) of the domain.
    element_ids : (k,) int64
        FEBio element ids.
    cells : (k, c) int64
        0-based node indices into :attr:`PlotMesh.nodes`.
    """

    name: str
    cell_type: str
    part_id: int
    element_ids: np.ndarray
    cells: np.ndarray

    @property
    def n_elements(self) -> int:
        return int(self.cells.shape[0])

    @cached_property
    def domain_nodes(self) -> np.ndarray:
        """(q,) int64: the domain's nodes in the order FEBio stores node-format domain data
        (first appearance in the cells)."""
        return _first_appearance(self.cells.ravel())


@dataclass(frozen=True, eq=False)
class PlotSurface:
    """One surface (facet set) of the plot mesh.

    Parameters
    ----------
    name : str
        Surface name from the .feb.
    surface_id : int
        1-based id; face data of this surface is stored under this id.
    face_ids : (m,) int64
        Face ids as written (1-based within the surface).
    faces : (m, p) int64
        0-based node indices; ``p`` is the largest facet size, shorter facets are padded
        with -1.
    nodes_per_face : (m,) int64
        Nodes of each facet (3 for tri3, 4 for quad4).
    """

    name: str
    surface_id: int
    face_ids: np.ndarray
    faces: np.ndarray
    nodes_per_face: np.ndarray

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @cached_property
    def surface_nodes(self) -> np.ndarray:
        """(q,) int64: the surface's nodes, first-appearance order (node-format face data)."""
        flat = self.faces.ravel()
        return _first_appearance(flat[flat >= 0])

    @cached_property
    def triangles(self) -> np.ndarray:
        """(t, 3) int64: the faces split into triangles (quads into two)."""
        tri = self.faces[self.nodes_per_face == 3][:, :3]
        quad = self.faces[self.nodes_per_face == 4][:, :4]
        parts = [tri, quad[:, [0, 1, 2]], quad[:, [0, 2, 3]]]
        return _frozen(np.ascontiguousarray(np.concatenate(parts, axis=0), dtype=np.int64))


@dataclass(frozen=True, eq=False)
class PlotMesh:
    """The mesh section of a plot file.

    Parameters
    ----------
    node_ids : (n,) int64
        FEBio node ids.
    nodes : (n, 3) float64
        Reference coordinates (mm).
    domains : tuple of PlotDomain
        In file order; element data of domain ``i`` is stored under id ``i + 1``.
    surfaces : tuple of PlotSurface
    node_sets : mapping of str to (q,) int64
        0-based node indices.
    element_sets : mapping of str to (q,) int64
        FEBio element ids.
    parts : mapping of int to str
        Material id -> material name.
    """

    node_ids: np.ndarray
    nodes: np.ndarray
    domains: tuple[PlotDomain, ...]
    surfaces: tuple[PlotSurface, ...]
    node_sets: Mapping[str, np.ndarray]
    element_sets: Mapping[str, np.ndarray]
    parts: Mapping[int, str]

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        return sum(d.n_elements for d in self.domains)

    def domain(self, name: str) -> PlotDomain:
        return named(self.domains, name, "domain")

    def surface(self, name: str) -> PlotSurface:
        return named(self.surfaces, name, "surface")

    @property
    def domain_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.domains)

    @property
    def surface_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.surfaces)


@dataclass(frozen=True, eq=False)
class PlotState:
    """One output time.

    Parameters
    ----------
    time : float
    status : int
        FEBio's state flag (0 for a converged state).
    global_data : mapping of str to (c,) float32
    node_data : mapping of str to (n, c) float32
        One row per mesh node.
    element_data : mapping of str to mapping of domain name to array
        ``(k, c)`` for item format (one value per element), ``(q, c)`` for node format (see
        :attr:`PlotDomain.domain_nodes`), ``(k, nodes, c)`` for mult format, ``(c,)`` for
        region format.
    face_data : mapping of str to mapping of surface name to array
        Same shapes per face.
    edge_data : mapping of str to mapping of str to array
        Keyed by edge id as a string.
    element_status : (K,) uint32 or None
        Per-element flags over all domains in order, when written.
    """

    time: float
    status: int
    global_data: Mapping[str, np.ndarray]
    node_data: Mapping[str, np.ndarray]
    element_data: Mapping[str, Mapping[str, np.ndarray]]
    face_data: Mapping[str, Mapping[str, np.ndarray]]
    edge_data: Mapping[str, Mapping[str, np.ndarray]]
    element_status: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class PlotFile:
    """A whole plot file: header, dictionary, mesh and states.

    Parameters
    ----------
    path : Path
    version : int
        Plot format version (0x35 for FEBio 4.11).
    compression : int
        0 for plain states, non-zero when each state is a zlib stream.
    software : str
        Writer string (``"FEBio 4.11.0"``), ``""`` when absent.
    units : str
        Unit system (``"mm-N-s"``), ``""`` when absent.
    dictionary : tuple of DictItem
    mesh : PlotMesh
    states : tuple of PlotState
    """

    path: Path
    version: int
    compression: int
    software: str
    units: str
    dictionary: tuple[DictItem, ...]
    mesh: PlotMesh
    states: tuple[PlotState, ...]

    @cached_property
    def times(self) -> np.ndarray:
        """(s,) float64: the time of each state."""
        return _frozen(np.array([s.time for s in self.states], dtype=np.float64))

    @property
    def n_states(self) -> int:
        """The number of states (time points) read."""
        return len(self.states)

    def variables(self, region: str | None = None) -> tuple[str, ...]:
        """Names of the dictionary's variables, optionally only those of one region."""
        return tuple(d.name for d in self.dictionary if region is None or d.region == region)

    def item(self, name: str, region: str | None = None) -> DictItem:
        """The dictionary item ``name`` (in ``region`` if given); ``KeyError`` when absent."""
        for d in self.dictionary:
            if d.name == name and (region is None or d.region == region):
                return d
        where = f" ({region})" if region else ""
        raise KeyError(f"{self.path.name}: no plot variable {name!r}{where}; variables: "
                       f"{', '.join(self.variables(region)) or 'none'}")

    def node_data(self, name: str, state: int = -1) -> np.ndarray:
        """(n, c) float32: nodal variable ``name`` at ``state``."""
        st = self.states[state]
        if name not in st.node_data:
            self.item(name, "node")  # raises with the list of variables when undeclared
            raise KeyError(f"{self.path.name}: state {state}: no values of {name!r}")
        return st.node_data[name]

    def _region_data(self, name: str, region: str, state: int, kind: str) -> np.ndarray:
        st = self.states[state]
        table, label = ((st.element_data, "domain") if kind == "domain"
                        else (st.face_data, "surface"))
        per = table.get(name)
        if per is None:
            self.item(name, kind)  # raises with the list of variables when undeclared
            raise KeyError(f"{self.path.name}: state {state}: no values of {name!r}")
        if region not in per:
            raise KeyError(f"{self.path.name}: state {state}: {name!r} has no values on "
                           f"{label} {region!r} (has: {', '.join(per) or 'none'})")
        return per[region]

    def element_data(self, name: str, domain: str, state: int = -1) -> np.ndarray:
        """Element variable ``name`` on ``domain`` at ``state`` (see :class:`PlotState`)."""
        return self._region_data(name, domain, state, "domain")

    def face_data(self, name: str, surface: str, state: int = -1) -> np.ndarray:
        """Surface variable ``name`` on ``surface`` at ``state`` (see :class:`PlotState`)."""
        return self._region_data(name, surface, state, "surface")

    def displacement(self, state: int = -1) -> np.ndarray | None:
        """(n, 3) float32 nodal displacement at ``state``, or None when not plotted."""
        return self.states[state].node_data.get("displacement")


# --- low-level chunk reading -------------------------------------------------------------


class _Reader:
    """Chunk walker over one bytes buffer; all errors name the file."""

    def __init__(self, path: Path, strict: bool) -> None:
        self.path = path
        self.strict = strict
        self.version = 0
        self._warned: set[int] = set()

    def fail(self, msg: str) -> ResultsError:
        return ResultsError(f"{self.path}: {msg}")

    def chunks(self, buf: bytes | memoryview, start: int, end: int,
               where: str) -> Iterator[tuple[int, int, int]]:
        """Yield ``(id, payload_start, payload_end)`` for the chunks in ``buf[start:end]``."""
        p = start
        while p < end:
            if end - p < 8:
                raise self.fail(f"truncated: {end - p} stray bytes at offset {p} in {where}")
            cid, size = _HDR.unpack_from(buf, p)
            q = p + 8 + size
            if q > end:
                raise self.fail(f"truncated: chunk 0x{cid:08x} at offset {p} in {where} "
                                f"claims {size} bytes but only {end - p - 8} remain")
            yield cid, p + 8, q
            p = q

    def unknown(self, cid: int, where: str) -> None:
        if cid not in self._warned:
            self._warned.add(cid)
            logger.warning("%s: skipping unknown chunk 0x%08x in %s", self.path.name, cid, where)

    def fields(self, buf, a: int, b: int, where: str, spec: Mapping[int, tuple[str, str, str]],
               values: dict[str, Any], skip: tuple[int, ...] = ()) -> dict[str, Any]:
        """Read the scalar leaves of a header chunk ``buf[a:b]`` into ``values``.

        ``spec`` maps a leaf's id to ``(key, kind, what)``: the key it is stored under, the
        reader's method that reads it (``"u32"``, ``"i32"``, ``"f32"``, ``"string"``) and
        its name in messages. Leaves in ``skip`` are passed over, any other is unknown.
        Returns ``values``, updated.
        """
        for cid, p, q in self.chunks(buf, a, b, where):
            if cid in spec:
                key, kind, what = spec[cid]
                values[key] = getattr(self, kind)(buf, p, q, what)
            elif cid not in skip:
                self.unknown(cid, where)
        return values

    # --- scalar leaves ---
    def u32(self, buf, a: int, b: int, what: str) -> int:
        if b - a < 4:
            raise self.fail(f"{what}: expected 4 bytes, found {b - a}")
        return struct.unpack_from("<I", buf, a)[0]

    def i32(self, buf, a: int, b: int, what: str) -> int:
        if b - a < 4:
            raise self.fail(f"{what}: expected 4 bytes, found {b - a}")
        return struct.unpack_from("<i", buf, a)[0]

    def f32(self, buf, a: int, b: int, what: str) -> float:
        if b - a < 4:
            raise self.fail(f"{what}: expected 4 bytes, found {b - a}")
        return float(struct.unpack_from("<f", buf, a)[0])

    def string(self, buf, a: int, b: int, what: str) -> str:
        """A length-prefixed string (``int n`` then ``n`` chars)."""
        if b - a < 4:
            raise self.fail(f"{what}: string chunk too short ({b - a} bytes)")
        n = struct.unpack_from("<i", buf, a)[0]
        if n < 0 or a + 4 + n > b:
            raise self.fail(f"{what}: string length {n} exceeds its chunk ({b - a - 4} bytes)")
        return _decode(bytes(buf[a + 4:a + 4 + n]))

    @staticmethod
    def fixed_string(buf, a: int, b: int) -> str:
        """A fixed-size, NUL-terminated string (dictionary names, 64 bytes)."""
        raw = bytes(buf[a:b])
        return _decode(raw.split(b"\0", 1)[0])

    def ints(self, buf, a: int, b: int, what: str) -> np.ndarray:
        if (b - a) % 4:
            raise self.fail(f"{what}: {b - a} bytes is not a whole number of int32")
        return np.frombuffer(buf, dtype="<i4", count=(b - a) // 4, offset=a)

    def floats(self, buf, a: int, b: int, what: str) -> np.ndarray:
        if (b - a) % 4:
            raise self.fail(f"{what}: {b - a} bytes is not a whole number of float32")
        return np.frombuffer(buf, dtype="<f4", count=(b - a) // 4, offset=a)


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _records(r: _Reader, buf, a: int, b: int, rec_id: int, width: int, count: int | None,
             what: str) -> np.ndarray:
    """Read a list of equal-size int chunks ``rec_id`` as one ``(m, width)`` int32 array.

    FEBio writes every element (or face) of a list as its own chunk of ``width`` ints. In the
    usual case they are all the same size and the list is one strided view; otherwise we fall
    back to walking the chunks.
    """
    rec = 8 + 4 * width
    n_bytes = b - a
    if n_bytes % rec == 0 and (count is None or n_bytes // rec == count):
        m = n_bytes // rec
        view = np.frombuffer(buf, dtype="<i4", count=m * (width + 2), offset=a).reshape(
            m, width + 2)
        if m == 0 or (np.all(view[:, 0] == np.int32(rec_id))
                      and np.all(view[:, 1] == 4 * width)):
            return view[:, 2:]
    # irregular: walk them
    rows = []
    for cid, p, q in r.chunks(buf, a, b, what):
        if cid != rec_id:
            r.unknown(cid, what)
            continue
        vals = r.ints(buf, p, q, what)
        if vals.size < width:
            vals = np.concatenate([vals, np.full(width - vals.size, -1, dtype=np.int32)])
        rows.append(vals[:width])
    out = np.array(rows, dtype=np.int32).reshape(-1, width)
    if count is not None and len(out) != count:
        raise r.fail(f"{what}: header says {count} records, found {len(out)}")
    return out


# --- sections ----------------------------------------------------------------------------


# The scalar leaves of each header: id -> (key, reader, name in messages) (_Reader.fields).
_HEADER_FIELDS = {HDR_VERSION: ("version", "u32", "header version"),
                  HDR_COMPRESSION: ("compression", "u32", "header compression"),
                  HDR_SOFTWARE: ("software", "string", "header software"),
                  HDR_UNITS: ("units", "string", "header units"),
                  HDR_AUTHOR: ("author", "string", "header author")}
_NODE_FIELDS = {NODE_SIZE: ("n", "i32", "node count"), NODE_DIM: ("dim", "i32", "node dimension")}
_DOMAIN_FIELDS = {DOM_ELEM_TYPE: ("etype", "i32", "domain element type"),
                  DOM_PART_ID: ("part_id", "i32", "domain part id"),
                  DOM_ELEMS: ("count", "i32", "domain element count"),
                  DOM_NAME: ("name", "string", "domain name")}


def _read_root(r: _Reader, buf, a: int, b: int) -> tuple[dict, list[DictItem]]:
    header: dict = {"version": None, "compression": 0, "software": "", "units": "",
                    "author": ""}
    items: list[DictItem] = []
    for cid, p, q in r.chunks(buf, a, b, "root section"):
        if cid == HEADER:
            r.fields(buf, p, q, "header", _HEADER_FIELDS, header)
            ver = header["version"]
            if ver is None:
                raise r.fail("plot file header has no version")
            if ver not in SUPPORTED_VERSIONS:
                raise r.fail(f"plot file version 0x{ver:04x} is not supported (this reader "
                             f"reads FEBio 3/4 plot files, versions 0x30-0x35)")
            r.version = ver
        elif cid == DICTIONARY:
            for did, dp, dq in r.chunks(buf, p, q, "dictionary"):
                region = _DICT_REGIONS.get(did)
                if region is None:
                    r.unknown(did, "dictionary")
                    continue
                for iid, ip, iq in r.chunks(buf, dp, dq, f"{region} dictionary"):
                    if iid != DIC_ITEM:
                        r.unknown(iid, f"{region} dictionary")
                        continue
                    items.append(_read_dict_item(r, buf, ip, iq, region))
        else:
            r.unknown(cid, "root section")
    if header["version"] is None:
        raise r.fail("plot file has no header (root section without version)")
    return header, items


def _read_dict_item(r: _Reader, buf, a: int, b: int, region: str) -> DictItem:
    vtype = fmt = asize = 0
    name = units = ""
    anames: list[str] = []
    for cid, p, q in r.chunks(buf, a, b, "dictionary item"):
        if cid == DIC_ITEM_TYPE:
            vtype = r.u32(buf, p, q, "dictionary item type")
        elif cid == DIC_ITEM_FMT:
            fmt = r.u32(buf, p, q, "dictionary item format")
        elif cid == DIC_ITEM_ARRAYSIZE:
            asize = r.u32(buf, p, q, "dictionary item array size")
        elif cid == DIC_ITEM_ARRAYNAME:
            anames.append(r.fixed_string(buf, p, q))
        elif cid == DIC_ITEM_NAME:
            raw = r.fixed_string(buf, p, q)
            name = raw.split("=", 1)[1] if "=" in raw else raw  # "alias=name" as FEBio Studio
        elif cid == DIC_ITEM_UNITS:
            units = r.fixed_string(buf, p, q)
        else:
            r.unknown(cid, "dictionary item")
    return DictItem(name=name, region=region, var_type=vtype, fmt=fmt, array_size=asize,
                    array_names=tuple(anames), units=units)


def _read_mesh(r: _Reader, buf, a: int, b: int) -> PlotMesh:
    node_ids = np.zeros(0, dtype=np.int64)
    nodes = np.zeros((0, 3), dtype=np.float64)
    domains: list[PlotDomain] = []
    surfaces: list[PlotSurface] = []
    facet_sets: list[PlotSurface] = []
    node_sets: dict[str, np.ndarray] = {}
    element_sets: dict[str, np.ndarray] = {}
    parts: dict[int, str] = {}
    for cid, p, q in r.chunks(buf, a, b, "mesh section"):
        if cid == NODE_SECTION:
            node_ids, nodes = _read_nodes(r, buf, p, q)
        elif cid == DOMAIN_SECTION:
            for did, dp, dq in r.chunks(buf, p, q, "domain section"):
                if did != DOMAIN:
                    r.unknown(did, "domain section")
                    continue
                domains.append(_read_domain(r, buf, dp, dq, len(domains), len(nodes)))
        elif cid == SURFACE_SECTION:
            for sid, sp, sq in r.chunks(buf, p, q, "surface section"):
                if sid != SURFACE:
                    r.unknown(sid, "surface section")
                    continue
                surfaces.append(_read_surface(r, buf, sp, sq, _SURFACE_IDS, len(surfaces)))
        elif cid == FACETSET_SECTION:
            for sid, sp, sq in r.chunks(buf, p, q, "facet set section"):
                if sid != FACETSET:
                    r.unknown(sid, "facet set section")
                    continue
                facet_sets.append(_read_surface(r, buf, sp, sq, _FACETSET_IDS,
                                                len(facet_sets)))
        elif cid == NODESET_SECTION:
            node_sets.update(_read_sets(r, buf, p, q, NODESET, NODESET_HDR, NODESET_NAME,
                                        NODESET_LIST, "node set", len(node_sets)))
        elif cid == ELEMENTSET_SECTION:
            element_sets.update(_read_sets(r, buf, p, q, ELEMENTSET, ELEMENTSET_HDR,
                                           ELEMENTSET_NAME, ELEMENTSET_LIST, "element set",
                                           len(element_sets)))
        elif cid == PARTS_SECTION:
            for pid, pp, pq in r.chunks(buf, p, q, "parts section"):
                if pid != PART:
                    r.unknown(pid, "parts section")
                    continue
                part_id, part_name = 0, ""
                for kid, kp, kq in r.chunks(buf, pp, pq, "part"):
                    if kid == PART_ID:
                        part_id = r.u32(buf, kp, kq, "part id")
                    elif kid == PART_NAME:
                        part_name = r.fixed_string(buf, kp, kq)
                    else:
                        r.unknown(kid, "part")
                parts[int(part_id)] = part_name
        elif cid in (EDGE_SECTION, OBJECTS_SECTION):
            pass  # known, not needed here
        else:
            r.unknown(cid, "mesh section")
    if not surfaces and facet_sets:
        surfaces = facet_sets
    if len(nodes) == 0:
        raise r.fail("mesh section has no nodes")
    for d in domains:
        if d.cells.size and (d.cells.min() < 0
                                    or d.cells.max() >= len(nodes)):
            raise r.fail(f"domain {d.name!r} references node index "
                         f"{int(d.cells.max())} but the mesh has {len(nodes)} nodes")
    return PlotMesh(node_ids=node_ids, nodes=nodes, domains=tuple(domains),
                    surfaces=tuple(surfaces), node_sets=MappingProxyType(node_sets),
                    element_sets=MappingProxyType(element_sets), parts=MappingProxyType(parts))


def _read_nodes(r: _Reader, buf, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    hdr: dict[str, Any] = {"n": 0, "dim": 3}
    ids = np.zeros(0, dtype=np.int64)
    xyz = np.zeros((0, 3), dtype=np.float64)
    for cid, p, q in r.chunks(buf, a, b, "node section"):
        if cid == NODE_HEADER:
            r.fields(buf, p, q, "node header", _NODE_FIELDS, hdr, skip=(NODE_NAME,))
        elif cid == NODE_COORDS:
            n, dim = hdr["n"], hdr["dim"]
            if n <= 0 or dim <= 0:
                raise r.fail("node coordinates before a valid node header")
            if q - p != 4 * n * (dim + 1):
                raise r.fail(f"node coordinates: {q - p} bytes, expected {4 * n * (dim + 1)} "
                             f"for {n} nodes of dimension {dim}")
            raw_i = np.frombuffer(buf, dtype="<i4", count=n * (dim + 1), offset=p)
            raw_f = np.frombuffer(buf, dtype="<f4", count=n * (dim + 1), offset=p)
            if r.version >= 0x33:
                ids = raw_i.reshape(n, dim + 1)[:, 0].astype(np.int64)
            else:  # the first column held the node index before 3.3
                ids = np.arange(1, n + 1, dtype=np.int64)
            xyz = np.zeros((n, 3), dtype=np.float64)
            k = min(dim, 3)
            xyz[:, :k] = raw_f.reshape(n, dim + 1)[:, 1:1 + k]
        else:
            r.unknown(cid, "node section")
    return _frozen(ids), _frozen(xyz)


def _read_domain(r: _Reader, buf, a: int, b: int, index: int, n_nodes: int) -> PlotDomain:
    hdr: dict[str, Any] = {"etype": -1, "part_id": 0, "count": None, "name": ""}
    conn = np.zeros((0, 0), dtype=np.int64)
    ids = np.zeros(0, dtype=np.int64)
    for cid, p, q in r.chunks(buf, a, b, f"domain {index + 1}"):
        if cid == DOMAIN_HDR:
            r.fields(buf, p, q, f"domain {index + 1} header", _DOMAIN_FIELDS, hdr)
        elif cid == DOM_ELEM_LIST:
            etype, count, name = hdr["etype"], hdr["count"], hdr["name"]
            if etype not in ELEMENT_TYPES:
                raise r.fail(f"domain {name or index + 1}: unknown element type code {etype}")
            k = ELEMENT_TYPES[etype][1]
            recs = _records(r, buf, p, q, ELEMENT, k + 1, count, f"domain {name!r} elements")
            ids = recs[:, 0].astype(np.int64)
            conn = recs[:, 1:].astype(np.int64)
        else:
            r.unknown(cid, f"domain {index + 1}")
    etype, part_id, name = hdr["etype"], hdr["part_id"], hdr["name"]
    if etype not in ELEMENT_TYPES:
        raise r.fail(f"domain {index + 1} has no (known) element type")
    if conn.size == 0:
        conn = np.zeros((0, ELEMENT_TYPES[etype][1]), dtype=np.int64)
    return PlotDomain(name=name or f"domain{index + 1}", cell_type=ELEMENT_TYPES[etype][0],
                      part_id=int(part_id), element_ids=_frozen(ids),
                      cells=_frozen(conn))


_SURFACE_IDS = {"hdr": SURFACE_HDR, "list": FACE_LIST, "rec": FACE, "id": SURFACE_ID,
                "count": SURFACE_FACES, "name": SURFACE_NAME,
                "max": SURFACE_MAX_FACET_NODES}
_FACETSET_IDS = {"hdr": FACETSET_HDR, "list": FACETSET_LIST, "rec": FACET, "id": FACETSET_ID,
                 "count": FACETSET_SIZE, "name": FACETSET_NAME, "max": FACETSET_MAXNODES}


def _read_surface(r: _Reader, buf, a: int, b: int, ids: Mapping[str, int],
                  index: int) -> PlotSurface:
    spec = {ids["id"]: ("sid", "i32", "surface id"),
            ids["count"]: ("count", "i32", "surface face count"),
            ids["name"]: ("name", "string", "surface name"),
            ids["max"]: ("max_nodes", "i32", "surface max facet nodes")}
    hdr: dict[str, Any] = {"sid": index + 1, "count": None, "name": "", "max_nodes": 0}
    faces = np.zeros((0, 0), dtype=np.int64)
    fids = np.zeros(0, dtype=np.int64)
    nper = np.zeros(0, dtype=np.int64)
    for cid, p, q in r.chunks(buf, a, b, f"surface {index + 1}"):
        if cid == ids["hdr"]:
            r.fields(buf, p, q, f"surface {index + 1} header", spec, hdr)
        elif cid == ids["list"]:
            count, name, max_nodes = hdr["count"], hdr["name"], hdr["max_nodes"]
            if max_nodes <= 0:
                raise r.fail(f"surface {name or index + 1}: face list before a header with "
                             f"the facet size")
            recs = _records(r, buf, p, q, ids["rec"], max_nodes + 2, count,
                            f"surface {name!r} faces")
            fids = recs[:, 0].astype(np.int64)
            nper = recs[:, 1].astype(np.int64)
            faces = recs[:, 2:].astype(np.int64)
            if faces.size:
                faces[np.arange(max_nodes)[None, :] >= nper[:, None]] = -1
        else:
            r.unknown(cid, f"surface {index + 1}")
    sid, name, max_nodes = hdr["sid"], hdr["name"], hdr["max_nodes"]
    if faces.size == 0:
        faces = np.zeros((0, max(max_nodes, 3)), dtype=np.int64)
    return PlotSurface(name=name or f"surface{index + 1}", surface_id=int(sid),
                       face_ids=_frozen(fids), faces=_frozen(faces),
                       nodes_per_face=_frozen(nper))


def _read_sets(r: _Reader, buf, a: int, b: int, set_id: int, hdr_id: int, name_id: int,
               list_id: int, what: str, start: int) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for cid, p, q in r.chunks(buf, a, b, f"{what} section"):
        if cid != set_id:
            r.unknown(cid, f"{what} section")
            continue
        name, values = "", np.zeros(0, dtype=np.int64)
        for kid, kp, kq in r.chunks(buf, p, q, what):
            if kid == hdr_id:
                for hid, hp, hq in r.chunks(buf, kp, kq, f"{what} header"):
                    if hid == name_id:
                        name = r.string(buf, hp, hq, f"{what} name")
            elif kid == list_id:
                values = r.ints(buf, kp, kq, f"{what} list").astype(np.int64)
            else:
                r.unknown(kid, what)
        out[name or f"{what.replace(' ', '')}{start + len(out) + 1}"] = _frozen(values)
    return out


def _read_state(r: _Reader, buf, a: int, b: int, index: int, items: Mapping[str, list],
                mesh: PlotMesh) -> PlotState:
    data: dict[str, dict] = {k: {} for k in ("global", "node", "domain", "surface", "edge")}
    flags = None
    where = f"state {index}"
    spec = {STATE_HDR_TIME: ("time", "f32", f"{where} time"),
            STATE_STATUS: ("status", "i32", f"{where} status")}
    hdr: dict[str, Any] = {"time": float("nan"), "status": 0}
    for cid, p, q in r.chunks(buf, a, b, where):
        if cid == STATE_HEADER:
            r.fields(buf, p, q, f"{where} header", spec, hdr, skip=(STATE_HDR_ID,))
        elif cid == STATE_DATA:
            for did, dp, dq in r.chunks(buf, p, q, f"{where} data"):
                region = _DATA_REGIONS.get(did)
                if region is None:
                    r.unknown(did, f"{where} data")
                    continue
                _read_state_vars(r, buf, dp, dq, region, items[region], mesh, data[region],
                                 where)
        elif cid == MESH_STATE:
            for mid, mp, mq in r.chunks(buf, p, q, f"{where} mesh state"):
                if mid == ELEMENT_STATE:
                    flags = _frozen(np.frombuffer(buf, dtype="<u4", count=(mq - mp) // 4,
                                                  offset=mp))
                elif mid != NODE_COORDS:
                    r.unknown(mid, f"{where} mesh state")
        elif cid == OBJECTS_STATE:
            pass
        else:
            r.unknown(cid, where)
    def nested(d: dict) -> Mapping[str, Mapping[str, np.ndarray]]:
        return MappingProxyType({n: MappingProxyType(v) for n, v in d.items()})

    return PlotState(time=hdr["time"], status=hdr["status"],
                     global_data=MappingProxyType(data["global"]),
                     node_data=MappingProxyType(data["node"]),
                     element_data=nested(data["domain"]), face_data=nested(data["surface"]),
                     edge_data=nested(data["edge"]), element_status=flags)


def _read_state_vars(r: _Reader, buf, a: int, b: int, region: str, items: list[DictItem],
                     mesh: PlotMesh, out: dict, where: str) -> None:
    for vid, vp, vq in r.chunks(buf, a, b, f"{where} {region} data"):
        if vid != STATE_VARIABLE:
            r.unknown(vid, f"{where} {region} data")
            continue
        var_index = None
        for kid, kp, kq in r.chunks(buf, vp, vq, f"{where} {region} variable"):
            if kid == STATE_VAR_ID:
                var_index = r.u32(buf, kp, kq, f"{where} variable id") - 1
            elif kid == STATE_VAR_DATA:
                if var_index is None or not 0 <= var_index < len(items):
                    raise r.fail(f"{where}: {region} variable id {var_index} not in the "
                                 f"dictionary ({len(items)} {region} variables)")
                item = items[var_index]
                for rid, rp, rq in r.chunks(buf, kp, kq, f"{where} {item.name!r}"):
                    arr = r.floats(buf, rp, rq, f"{where} {item.name!r}")
                    _store(r, item, rid, arr, mesh, out, where)
            else:
                r.unknown(kid, f"{where} {region} variable")


def _store(r: _Reader, item: DictItem, region_id: int, arr: np.ndarray, mesh: PlotMesh,
           out: dict, where: str) -> None:
    c = item.n_components
    what = f"{where}: variable {item.name!r}"
    if item.region == "global":
        out[item.name] = _frozen(arr)
        return
    if item.region == "node":
        n = mesh.n_nodes
        if arr.size != n * c:
            raise r.fail(f"{what}: {arr.size} values, expected {c} x {n} nodes")
        out[item.name] = _frozen(arr.reshape(n, c))
        return
    if item.region == "edge":
        out.setdefault(item.name, {})[str(region_id)] = _frozen(arr)
        return
    region: PlotDomain | PlotSurface
    if item.region == "domain":
        if not 1 <= region_id <= len(mesh.domains):
            raise r.fail(f"{what}: domain id {region_id} but the mesh has "
                         f"{len(mesh.domains)} domains")
        region = mesh.domains[region_id - 1]
        n_items, per_item = region.n_elements, region.cells.shape[1]
    else:
        found = [s for s in mesh.surfaces if s.surface_id == region_id]
        if not found:
            raise r.fail(f"{what}: surface id {region_id} not in the mesh")
        region = found[0]
        n_items, per_item = region.n_faces, region.faces.shape[1]
    fmt = item.format_name
    if fmt == "item":
        shape: tuple[int, ...] = (n_items, c)
    elif fmt == "mult":
        shape = (n_items, per_item, c)
    elif fmt == "region":
        shape = (c,)
    elif fmt == "node":
        nodes = (region.domain_nodes if isinstance(region, PlotDomain)
                 else region.surface_nodes)
        shape = (nodes.size, c)
    else:  # material-point data: keep flat
        out.setdefault(item.name, {})[region.name] = _frozen(arr)
        return
    if arr.size != int(np.prod(shape)):
        raise r.fail(f"{what} on {item.region} {region.name!r}: {arr.size} values, expected "
                     f"{' x '.join(map(str, shape))} ({fmt} format)")
    out.setdefault(item.name, {})[region.name] = _frozen(arr.reshape(shape))


# --- top level ---------------------------------------------------------------------------


def read_xplt(path: str | os.PathLike[str], *, states: Sequence[int] | None = None,
              strict: bool = True) -> PlotFile:
    """Read an FEBio plot file.

    Parameters
    ----------
    path : path-like
        The ``.xplt`` file.
    states : sequence of int, optional
        Indices of the states to decode (negative counts from the end); all by default.
        Skipped states cost only a scan (and, when compressed, a decompression).
    strict : bool
        When False, a truncated last state (FEBio killed while writing) is dropped with a
        warning instead of raising.

    Returns
    -------
    PlotFile

    Raises
    ------
    ResultsError
        The file is missing, empty, not a plot file, of an unsupported version, or truncated.

    Examples
    --------
    >>> plot = read_xplt("model.xplt")                 # doctest: +SKIP
    >>> plot.mesh.domain_names                         # doctest: +SKIP
    ('humerus_bone', 'humerus_cart', 'scapula_cart', 'scapula_bone')
    """
    path = Path(path)
    try:
        buf = path.read_bytes()
    except FileNotFoundError:
        raise ResultsError(f"{path}: plot file not found") from None
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read plot file: {exc}") from None
    r = _Reader(path, strict)
    if len(buf) == 0:
        raise r.fail("empty file (0 bytes); FEBio may have stopped before writing results")
    if len(buf) < 4:
        raise r.fail(f"not an FEBio plot file: only {len(buf)} bytes")
    (magic,) = struct.unpack_from("<I", buf, 0)
    if magic != MAGIC:
        if magic == int.from_bytes(MAGIC.to_bytes(4, "little"), "big"):
            raise r.fail("big-endian plot files are not supported")
        raise r.fail(f"not an FEBio plot file (starts with 0x{magic:08x}, expected "
                     f"0x{MAGIC:08x} 'FEB')")
    mv = memoryview(buf)
    end = len(buf)
    # ROOT
    if end < 12:
        raise r.fail("truncated: no root section after the magic number")
    cid, size = _HDR.unpack_from(buf, 4)
    if cid != ROOT:
        raise r.fail(f"not an FEBio 3/4 plot file: first chunk 0x{cid:08x}, expected root "
                     f"0x{ROOT:08x}")
    if 12 + size > end:
        raise r.fail(f"truncated: root section claims {size} bytes, file has {end - 12}")
    header, items = _read_root(r, mv, 12, 12 + size)
    by_region: dict[str, list[DictItem]] = {k: [] for k in _DICT_REGIONS.values()}
    for it in items:
        by_region[it.region].append(it)
    pos = 12 + size
    compression = int(header["compression"])

    # MESH and STATE chunks; each may be its own zlib stream when compression is on
    mesh: PlotMesh | None = None
    raw_states: list[tuple[bytes | memoryview, int, int]] = []
    while pos < end:
        block, bstart, bend, pos, ok = _next_block(r, mv, pos, end, compression)
        if not ok:
            break
        for cid2, p, q in r.chunks(block, bstart, bend, f"top-level block at offset {pos}"):
            if cid2 == MESH:
                if mesh is None:
                    mesh = _read_mesh(r, block, p, q)
                else:
                    logger.warning("%s: a later mesh section (changed mesh) is ignored; "
                                   "states keep the first mesh", path.name)
            elif cid2 == STATE:
                if mesh is None:
                    raise r.fail("state section before the mesh section")
                raw_states.append((block, p, q))
            else:
                r.unknown(cid2, "file")
    if mesh is None:
        raise r.fail("truncated: no mesh section")

    wanted: list[int] = list(range(len(raw_states)))
    if states is not None:
        n = len(raw_states)
        sel = []
        for i in states:
            j = i + n if i < 0 else i
            if not 0 <= j < n:
                raise ResultsError(f"{path}: state index {i} out of range ({n} states)")
            sel.append(j)
        wanted = sorted(set(sel))
    decoded = tuple(_read_state(r, raw_states[i][0], raw_states[i][1], raw_states[i][2], i,
                                by_region, mesh) for i in wanted)
    return PlotFile(path=path, version=int(header["version"]), compression=compression,
                    software=header["software"], units=header["units"],
                    dictionary=tuple(items), mesh=mesh, states=decoded)


def _next_block(r: _Reader, mv: memoryview, pos: int, end: int, compression: int):
    """Return the next top-level block: ``(buffer, start, stop, next_pos, ok)``.

    A plain chunk is returned in place; a zlib stream is inflated. A truncated last block
    raises, or (``strict=False``) ends the scan with a warning.
    """
    if end - pos < 8:
        return _truncated(r, f"{end - pos} stray bytes at the end of the file (offset {pos})",
                          pos, end)
    cid, size = _HDR.unpack_from(mv, pos)
    if cid in (MESH, STATE):
        stop = pos + 8 + size
        if stop > end:
            return _truncated(r, f"chunk 0x{cid:08x} at offset {pos} claims {size} bytes but "
                                 f"only {end - pos - 8} remain", pos, end)
        return mv, pos, stop, stop, True
    if compression and mv[pos] == 0x78:  # zlib header (deflate, 32K window)
        # feed the stream piecewise: handing zlib the whole rest of the file would copy it
        # into unused_data once per state
        d = zlib.decompressobj()
        parts: list[bytes] = []
        fed = pos
        try:
            while not d.eof and fed < end:
                step = min(end, fed + _ZSTEP)
                parts.append(d.decompress(mv[fed:step]))
                fed = step
        except zlib.error as exc:
            return _truncated(r, f"corrupt compressed block at offset {pos}: {exc}", pos, end)
        if not d.eof:
            return _truncated(r, f"compressed block at offset {pos} ends before its stream "
                                 f"does", pos, end)
        out = parts[0] if len(parts) == 1 else b"".join(parts)
        used = fed - len(d.unused_data)
        return out, 0, len(out), used, True
    if pos + 8 + size <= end and cid >> 24 in (0x01, 0x02, 0x03):
        return mv, pos, pos + 8 + size, pos + 8 + size, True  # unknown chunk: caller warns
    raise r.fail(f"unexpected data at offset {pos} (0x{cid:08x}); not a mesh or state "
                 f"section{' or zlib stream' if compression else ''}")


def _truncated(r: _Reader, msg: str, pos: int, end: int):
    if r.strict:
        raise r.fail(f"truncated: {msg}")
    logger.warning("%s: truncated after offset %d (%s); later data dropped", r.path.name, pos,
                   msg)
    return None, 0, 0, end, False
