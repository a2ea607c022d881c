"""A small FEBio plot-file writer for tests and benchmarks (same chunk layout as FEBio 4).

Not part of the package: it writes only what the reader's tests need (header, dictionary,
nodes, solid domains, surfaces, node sets, states with node/element/face data, optional
zlib compression per state, optional extra chunks). Big arrays are packed with numpy.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cargen_fe.febio import xplt as X

ETYPE = {"hex8": 0, "penta6": 1, "tet4": 2, "quad4": 3, "tri3": 4, "tet10": 7}
VTYPE = {1: 0, 3: 1, 6: 2, 9: 5}  # components -> Var_Type
REGION_DIC = {"node": X.DIC_NODAL, "domain": X.DIC_DOMAIN, "surface": X.DIC_SURFACE,
              "global": X.DIC_GLOBAL}
REGION_DATA = {"node": X.NODE_DATA, "domain": X.ELEMENT_DATA, "surface": X.FACE_DATA,
               "global": X.GLOBAL_DATA}
FMT = {"node": 0, "item": 1, "mult": 2, "region": 3}


def chunk(cid: int, payload: bytes) -> bytes:
    return struct.pack("<II", cid, len(payload)) + payload


def u32(cid: int, v: int) -> bytes:
    return chunk(cid, struct.pack("<I", v))


def i32(cid: int, v: int) -> bytes:
    return chunk(cid, struct.pack("<i", v))


def f32(cid: int, v: float) -> bytes:
    return chunk(cid, struct.pack("<f", v))


def string(cid: int, s: str) -> bytes:
    raw = s.encode()
    return chunk(cid, struct.pack("<i", len(raw)) + raw)


def fixed(cid: int, s: str, size: int = 64) -> bytes:
    raw = s.encode()[: size - 1]
    return chunk(cid, raw + b"\0" * (size - len(raw)))


def records(list_id: int, rec_id: int, table: np.ndarray) -> bytes:
    """A list of equal int records, each its own chunk (FEBio's element/face lists)."""
    t = np.asarray(table, dtype="<i4")
    m, w = t.shape
    arr = np.empty((m, w + 2), dtype="<i4")
    arr[:, 0] = rec_id
    arr[:, 1] = 4 * w
    arr[:, 2:] = t
    return chunk(list_id, arr.tobytes())


@dataclass
class Var:
    name: str
    region: str  # node, domain, surface, global
    ncomp: int = 1
    fmt: str = "item"
    units: str = ""


@dataclass
class State:
    time: float
    # name -> (n, c) for node data; name -> {region index (0-based): array} otherwise
    data: Mapping[str, object] = field(default_factory=dict)
    status: int = 0


def write_xplt(path: str | Path, nodes: np.ndarray, domains: Sequence[tuple],
               variables: Sequence[Var], states: Sequence[State], *,
               surfaces: Sequence[tuple[str, np.ndarray]] = (),
               node_sets: Mapping[str, np.ndarray] | None = None,
               node_ids: np.ndarray | None = None, version: int = 0x35,
               compression: int = 0, software: str = "cargen test writer",
               units: str = "mm-N-s", extra_root: bytes = b"", extra_mesh: bytes = b"",
               extra_state: bytes = b"") -> Path:
    """Write a plot file.

    ``domains``: ``(name, cell_type, part_id, element_ids (k,), cells (k, c))``,
    cells 0-based. ``surfaces``: ``(name, faces (m, p))``.
    """
    path = Path(path)
    nodes = np.asarray(nodes, dtype=np.float64)
    n = len(nodes)
    hdr = u32(X.HDR_VERSION, version) + u32(X.HDR_COMPRESSION, compression)
    hdr += string(X.HDR_SOFTWARE, software) + string(X.HDR_UNITS, units)
    dic = b""
    for region in ("global", "node", "domain", "surface"):
        items = b""
        for v in variables:
            if v.region != region:
                continue
            body = u32(X.DIC_ITEM_TYPE, VTYPE[v.ncomp]) + u32(X.DIC_ITEM_FMT, FMT[v.fmt])
            body += u32(X.DIC_ITEM_ARRAYSIZE, 0) + fixed(X.DIC_ITEM_NAME, v.name)
            if v.units:
                body += fixed(X.DIC_ITEM_UNITS, v.units)
            items += chunk(X.DIC_ITEM, body)
        if items:
            dic += chunk(REGION_DIC[region], items)
    root = chunk(X.ROOT, chunk(X.HEADER, hdr) + chunk(X.DICTIONARY, dic) + extra_root)

    ids = np.arange(1, n + 1) if node_ids is None else np.asarray(node_ids)
    coords = np.empty((n, 4), dtype="<f4")
    coords[:, 1:] = nodes
    coords.view("<i4")[:, 0] = ids
    node_sec = chunk(X.NODE_HEADER, i32(X.NODE_SIZE, n) + i32(X.NODE_DIM, 3))
    node_sec += chunk(X.NODE_COORDS, coords.tobytes())
    dom_sec = b""
    for name, etype, part, eids, conn in domains:
        conn = np.asarray(conn)
        h = i32(X.DOM_ELEM_TYPE, ETYPE[etype]) + i32(X.DOM_PART_ID, part)
        h += i32(X.DOM_ELEMS, len(conn)) + string(X.DOM_NAME, name)
        table = np.concatenate([np.asarray(eids).reshape(-1, 1), conn], axis=1)
        dom_sec += chunk(X.DOMAIN, chunk(X.DOMAIN_HDR, h)
                         + records(X.DOM_ELEM_LIST, X.ELEMENT, table))
    mesh = chunk(X.NODE_SECTION, node_sec) + chunk(X.DOMAIN_SECTION, dom_sec)
    if surfaces:
        surf_sec = b""
        for k, (name, faces) in enumerate(surfaces):
            faces = np.asarray(faces)
            m, p = faces.shape
            h = i32(X.SURFACE_ID, k + 1) + i32(X.SURFACE_FACES, m) + string(X.SURFACE_NAME, name)
            h += i32(X.SURFACE_MAX_FACET_NODES, p)
            table = np.concatenate([np.arange(1, m + 1).reshape(-1, 1), np.full((m, 1), p),
                                    faces], axis=1)
            surf_sec += chunk(X.SURFACE, chunk(X.SURFACE_HDR, h)
                              + records(X.FACE_LIST, X.FACE, table))
        mesh += chunk(X.SURFACE_SECTION, surf_sec)
    if node_sets:
        ns_sec = b""
        for k, (name, idx) in enumerate(node_sets.items()):
            idx = np.asarray(idx, dtype="<i4")
            h = i32(X.NODESET_ID, k + 1) + i32(X.NODESET_SIZE, idx.size)
            h += string(X.NODESET_NAME, name)
            ns_sec += chunk(X.NODESET, chunk(X.NODESET_HDR, h)
                            + chunk(X.NODESET_LIST, idx.tobytes()))
        mesh += chunk(X.NODESET_SECTION, ns_sec)
    mesh_chunk = chunk(X.MESH, mesh + extra_mesh)

    n_elem = sum(len(d[4]) for d in domains)
    with open(path, "wb") as fh:
        fh.write(struct.pack("<I", X.MAGIC))
        fh.write(root)
        fh.write(mesh_chunk)
        for st in states:
            sh = f32(X.STATE_HDR_TIME, st.time) + i32(X.STATE_STATUS, st.status)
            body = chunk(X.STATE_HEADER, sh)
            body += chunk(X.MESH_STATE, chunk(X.ELEMENT_STATE,
                                              np.ones(n_elem, "<u4").tobytes()))
            data = b""
            for region in ("global", "node", "domain", "surface"):
                vars_r = [v for v in variables if v.region == region]
                if not vars_r:
                    continue
                block = b""
                for j, v in enumerate(vars_r):
                    val = st.data.get(v.name)
                    payload = b""
                    if val is not None:
                        if region in ("node", "global"):
                            payload = chunk(0, np.asarray(val, "<f4").tobytes())
                        else:
                            for ri, arr in val.items():  # type: ignore[union-attr]
                                payload += chunk(ri + 1, np.asarray(arr, "<f4").tobytes())
                    block += chunk(X.STATE_VARIABLE, u32(X.STATE_VAR_ID, j + 1)
                                   + chunk(X.STATE_VAR_DATA, payload))
                data += chunk(REGION_DATA[region], block)
            body += chunk(X.STATE_DATA, data) + extra_state
            raw = chunk(X.STATE, body)
            fh.write(zlib.compress(raw, 1) if compression else raw)
    return path


def block_tets(nx: int, ny: int, nz: int, h: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A box of ``nx * ny * nz`` cubes split into 6 positive tets each (Kuhn split).

    Returns ``points (n, 3)`` and ``tets (6 nx ny nz, 4)``, 0-based, positively oriented.
    """
    xs, ys, zs = (np.arange(k + 1) * h for k in (nx, ny, nz))
    P = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)

    def vid(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz),
                                              indexing="ij"))
    c = np.stack([vid(i, j, k), vid(i + 1, j, k), vid(i + 1, j + 1, k), vid(i, j + 1, k),
                  vid(i, j, k + 1), vid(i + 1, j, k + 1), vid(i + 1, j + 1, k + 1),
                  vid(i, j + 1, k + 1)], axis=1)
    # Kuhn: six tets around the diagonal 0-6
    split = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6),
             (0, 5, 1, 6)]
    T = np.concatenate([c[:, list(s)] for s in split], axis=0)
    v = P[T]
    vol = np.einsum("ij,ij->i", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]),
                    v[:, 3] - v[:, 0])
    neg = vol < 0
    T[neg] = T[neg][:, [0, 2, 1, 3]]
    return P, T.astype(np.int64)
