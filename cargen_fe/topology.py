"""Topology on index arrays: cell types, their faces and edges, keys, boundaries.

The one home of the bookkeeping every stage needs: how many nodes a cell type has, which
local corners form its faces (outward for a positively oriented cell, FEBio's node order)
and edges, one key per undirected edge or unordered triangle, and the boundary of a surface
or of a volume mesh. Everything is bulk numpy on ``(m, k) int64`` arrays; nothing here
knows about files, materials or FEBio sections.

Examples
--------
>>> import numpy as np
>>> tet = np.array([[0, 1, 2, 3]])
>>> faces, owner = boundary_faces(tet, "tet4")
>>> faces.shape, owner.tolist()
((4, 3), [0, 0, 0, 0])
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = [
    "edge_adjacency",
    "vertex_adjacency",
    "CELL_NODES",
    "SUPPORTED_CELL_TYPES",
    "FACET_NODES",
    "cell_faces",
    "cell_edges",
    "cell_corners",
    "half_edges",
    "edge_keys",
    "unique_edges",
    "boundary_half_edges",
    "drop_unused",
    "grow_rings",
    "triangle_keys",
    "unique_triangles",
    "match_triangles",
    "element_faces",
    "face_neighbours",
    "boundary_faces",
]

#: Nodes per cell for every FEBio solid element type.
CELL_NODES = {"tet4": 4, "tet10": 10, "tet15": 15, "tet20": 20, "penta6": 6, "penta15": 15,
              "hex8": 8, "hex20": 20, "hex27": 27, "pyra5": 5, "pyra13": 13}

#: The cell types a :class:`~cargen_fe.part.Part` holds (linear elements).
SUPPORTED_CELL_TYPES = ("tet4", "penta6", "hex8")

#: Nodes per surface facet for FEBio's facet types.
FACET_NODES = {"tri3": 3, "quad4": 4, "tri6": 6, "tri7": 7, "quad8": 8, "quad9": 9}

# Faces of each element family as local corner ids, outward for a positive cell, triangles
# first. Higher-order types use their corner nodes (the first nodes, in the same order).
_FACES: dict[str, tuple[tuple[int, ...], ...]] = {
    "tet": ((0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2)),
    "penta": ((0, 2, 1), (3, 4, 5), (0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5)),
    "hex": ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6),
            (3, 0, 4, 7)),
    "pyra": ((0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4), (0, 3, 2, 1)),
}
_EDGES: dict[str, tuple[tuple[int, int], ...]] = {
    "tet": ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)),
    "penta": ((0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (0, 3), (1, 4), (2, 5)),
    "hex": ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5),
            (2, 6), (3, 7)),
    "pyra": ((0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 4), (2, 4), (3, 4)),
}


# Each corner with its three edge neighbours in right-handed order (positive determinant
# for a positive cell): the corner frames of Jacobians and scaled Jacobians.
_CORNERS: dict[str, tuple[tuple[int, int, int, int], ...]] = {
    "tet": ((0, 1, 2, 3), (1, 2, 0, 3), (2, 0, 1, 3), (3, 0, 2, 1)),
    "penta": ((0, 1, 2, 3), (1, 2, 0, 4), (2, 0, 1, 5), (3, 5, 4, 0), (4, 3, 5, 1),
              (5, 4, 3, 2)),
    "hex": ((0, 1, 3, 4), (1, 2, 0, 5), (2, 3, 1, 6), (3, 0, 2, 7), (4, 7, 5, 0), (5, 4, 6, 1),
            (6, 5, 7, 2), (7, 6, 4, 3)),
}


def _family(cell_type: str) -> str:
    for key in _FACES:
        if cell_type.startswith(key):
            return key
    raise ValueError(f"unknown cell type {cell_type!r}; known: {', '.join(CELL_NODES)}")


def cell_faces(cell_type: str) -> tuple[tuple[int, ...], ...]:
    """Local corner ids of each face of a cell type, outward, triangles first."""
    return _FACES[_family(cell_type)]


def cell_edges(cell_type: str) -> tuple[tuple[int, int], ...]:
    """Local corner id pairs of each edge of a cell type."""
    return _EDGES[_family(cell_type)]


def cell_corners(cell_type: str) -> tuple[tuple[int, int, int, int], ...]:
    """Each corner of a cell type with its three edge neighbours, right-handed."""
    fam = _family(cell_type)
    if fam not in _CORNERS:
        raise ValueError(f"no corner frames for cell type {cell_type!r}")
    return _CORNERS[fam]


# ----------------------------------------------------------------------------- keys
def _bits(n: int) -> int:
    return max(int(n) - 1, 1).bit_length()


def edge_keys(edges: np.ndarray, n: int) -> np.ndarray:
    """(k,) int64 keys of undirected edges, ``min * n + max`` (exact below 3e9 points)."""
    e = np.asarray(edges, dtype=np.int64)
    lo = np.minimum(e[:, 0], e[:, 1])
    hi = np.maximum(e[:, 0], e[:, 1])
    return lo * np.int64(max(n, 1)) + hi


def triangle_keys(tris: np.ndarray, n: int) -> np.ndarray:
    """One key per unordered triangle: equal keys <=> the same three vertices.

    ``int64`` (lexicographic in the sorted vertex ids) while three ids fit in 63 bits
    (``n`` below about 2.1 million points), a row-structured array otherwise; both sort,
    ``np.unique`` and ``np.searchsorted`` alike.

    Parameters
    ----------
    tris : (m, 3) int
    n : int
        Number of points (an upper bound of the ids).

    Returns
    -------
    (m,) int64 or structured array
    """
    s = np.sort(np.asarray(tris, dtype=np.int64).reshape(-1, 3), axis=1)
    b = _bits(n)
    if 3 * b <= 63:
        return (s[:, 0] << np.int64(2 * b)) | (s[:, 1] << np.int64(b)) | s[:, 2]
    return np.ascontiguousarray(s).view([("a", np.int64), ("b", np.int64),
                                         ("c", np.int64)]).ravel()


# ----------------------------------------------------------------------------- surfaces
def half_edges(faces: np.ndarray) -> np.ndarray:
    """(3m, 2) int: half-edge ``k*m + i`` is edge ``k`` of face ``i`` (``f[i,k] -> f[i,k+1]``)."""
    f = np.asarray(faces, dtype=np.int64)
    return np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])


def unique_edges(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges of a triangle mesh.

    Returns
    -------
    edges : (e, 2) int
        Sorted vertex pairs.
    inverse : (3m,) int
        Unique edge of each half-edge (see :func:`half_edges`).
    counts : (e,) int
        Faces per edge.
    """
    keys = edge_keys(half_edges(faces), n)
    uk, inv, cnt = np.unique(keys, return_inverse=True, return_counts=True)
    nn = np.int64(max(n, 1))
    edges = np.c_[uk // nn, uk % nn]
    return edges, inv.ravel(), cnt


def edge_adjacency(edges: np.ndarray, n: int, weights: np.ndarray | None = None
                   ) -> sp.csr_matrix:
    """(n, n) symmetric sparse matrix of undirected edges (each listed once).

    Parameters
    ----------
    edges : (k, 2) int
    n : int
        Number of vertices.
    weights : (k,) float, optional
        The entry of each edge (default 1).
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    w = np.ones(len(e)) if weights is None else np.asarray(weights, dtype=np.float64)
    return sp.coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                         shape=(n, n)).tocsr()


def vertex_adjacency(faces: np.ndarray, n: int) -> sp.csr_matrix:
    """(n, n) sparse float: 1 between the vertices of every edge of a triangle mesh."""
    return edge_adjacency(unique_edges(faces, n)[0], n)


def boundary_half_edges(faces: np.ndarray, n: int) -> np.ndarray:
    """(b, 2) int: half-edges of edges used by one face only, directed as in their face
    (the face on the left), in half-edge order (see :func:`half_edges`)."""
    _, inv, cnt = unique_edges(faces, n)
    return half_edges(faces)[cnt[inv] == 1]


def grow_rings(adjacency: sp.spmatrix, mask: np.ndarray, rings: int) -> np.ndarray:
    """(n,) bool: ``mask`` grown by ``rings`` rings of neighbours.

    Parameters
    ----------
    adjacency : (n, n) sparse
        Non-zero between neighbours (:func:`vertex_adjacency`).
    mask : (n,) bool
    rings : int
    """
    out = np.asarray(mask, dtype=bool).copy()
    for _ in range(rings):
        out |= (adjacency @ out.astype(np.float64)) > 0
    return out


def drop_unused(points: np.ndarray, cells: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The points some cell uses, in their order, and the cells renumbered onto them.

    Parameters
    ----------
    points : (n, d) array
    cells : (k, c) int
        Indices into ``points`` (triangles, tets, any cells).

    Returns
    -------
    points : (m, d) array
        The used points, in increasing index order.
    cells : (k, c) int64
    remap : (n,) int64
        The new index of each input point, -1 for a dropped one.
    """
    used = np.zeros(len(points), dtype=bool)
    used[np.asarray(cells).ravel()] = True
    remap = np.full(len(points), -1, dtype=np.int64)
    remap[used] = np.arange(int(used.sum()))
    return points[used], remap[cells], remap


def unique_triangles(tris: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unique triangles ignoring vertex order.

    Returns
    -------
    first : (u,) int
        Index of the first occurrence of each distinct triangle, in key order.
    inverse : (m,) int
        Distinct triangle of each row.
    """
    _, first, inv = np.unique(triangle_keys(tris, n), return_index=True, return_inverse=True)
    return first, inv.ravel()


def match_triangles(query: np.ndarray, ref: np.ndarray, n: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Find each query triangle among the ``ref`` triangles.

    Returns
    -------
    index : (m,) int
        Row of ``ref`` with the same three vertices, or -1.
    same : (m,) bool
        True where the query has the same orientation (cyclic order) as its match.
    """
    query = np.asarray(query, dtype=np.int64).reshape(-1, 3)
    ref = np.asarray(ref, dtype=np.int64).reshape(-1, 3)
    idx = np.full(len(query), -1, dtype=np.int64)
    same = np.zeros(len(query), dtype=bool)
    if not len(query) or not len(ref):
        return idx, same
    kr = triangle_keys(ref, n)
    kq = triangle_keys(query, n)
    order = np.argsort(kr, kind="stable")
    pos = np.clip(np.searchsorted(kr[order], kq), 0, len(kr) - 1)
    hit = kr[order][pos] == kq
    idx[hit] = order[pos[hit]]
    same[hit] = _after_smallest(query[hit]) == _after_smallest(ref[idx[hit]])
    return idx, same


def _after_smallest(tris: np.ndarray) -> np.ndarray:
    """The vertex after the smallest one, in cyclic order (equal iff same orientation)."""
    j = np.argmin(tris, axis=1)
    return tris[np.arange(len(tris)), (j + 1) % 3]


# ----------------------------------------------------------------------------- volumes
def element_faces(cells: np.ndarray, cell_type: str) -> tuple[np.ndarray, np.ndarray]:
    """Every face of every cell, cell by cell (faces of cell 0 first).

    Parameters
    ----------
    cells : (k, c) int
        Node ids; only corner nodes are used (tet10 works like tet4).
    cell_type : str
        FEBio element type name.

    Returns
    -------
    faces : (k * f, w) int64
        Corner nodes in outward order, padded with -1 where a cell type mixes triangles and
        quads (``w`` = the largest face size).
    owner : (k * f,) int64
        The cell of each face.
    """
    c = np.asarray(cells, dtype=np.int64)
    table = cell_faces(cell_type)
    width = max(len(f) for f in table)
    k = len(c)
    out = np.full((k, len(table), width), -1, dtype=np.int64)
    for j, f in enumerate(table):
        out[:, j, :len(f)] = c[:, list(f)]
    return out.reshape(-1, width), np.repeat(np.arange(k, dtype=np.int64), len(table))


def _face_keys(faces: np.ndarray, n: int) -> np.ndarray:
    """Order-free keys of -1 padded faces (triangles and quads of one mesh never collide)."""
    if faces.shape[1] == 3:
        return triangle_keys(faces, n)
    s = np.sort(faces, axis=1)
    b = _bits(n + 1)
    if faces.shape[1] * b <= 63:
        key = np.zeros(len(s), dtype=np.int64)
        for j in range(faces.shape[1]):
            key = (key << np.int64(b)) | (s[:, j] + 1)
        return key
    return np.ascontiguousarray(s).view([(f"c{j}", np.int64) for j in range(s.shape[1])]).ravel()


def _face_counts(faces: np.ndarray, n: int) -> np.ndarray:
    """(m,) int: how many times each face occurs."""
    _, inv, cnt = np.unique(_face_keys(faces, n), return_inverse=True, return_counts=True)
    return cnt[inv.ravel()]


def _n_points(cells: np.ndarray, n_points: int | None) -> int:
    if n_points is not None:
        return int(n_points)
    return int(cells.max()) + 1 if cells.size else 0


def face_neighbours(cells: np.ndarray, cell_type: str = "tet4") -> np.ndarray:
    """Pairs of cells that share a face.

    Returns
    -------
    (p, 2) int64
        Cell index pairs ``(i, j)`` with ``i < j``.
    """
    c = np.asarray(cells, dtype=np.int64)
    if len(c) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    faces, owner = element_faces(c, cell_type)
    key = _face_keys(faces, _n_points(c, None))
    order = np.argsort(key, kind="stable")
    ks = key[order]
    hit = np.flatnonzero(ks[1:] == ks[:-1])
    a, b = owner[order[hit]], owner[order[hit + 1]]
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    return pairs[pairs[:, 0] != pairs[:, 1]]


def boundary_faces(cells: np.ndarray, cell_type: str, n_points: int | None = None, *,
                   quads: str = "omit") -> tuple[np.ndarray, np.ndarray]:
    """The faces of a volume mesh that belong to one cell only, outward.

    Parameters
    ----------
    cells : (k, c) int
    cell_type : str
    n_points : int, optional
        Number of points (default ``cells.max() + 1``).
    quads : {"omit", "split", "keep"}
        Quadrilateral faces: left out (triangles only), split into two triangles each (a
        closed triangle surface, for winding numbers), or kept (rows padded with -1).

    Returns
    -------
    faces : (b, 3) int, or (b, w) with ``quads="keep"``
        Triangles first (cell by cell), then the quads (cell by cell; split: the first
        triangle of every quad, then the second ones).
    owner : (b,) int
        The cell each face belongs to.
    """
    c = np.asarray(cells, dtype=np.int64)
    if quads not in ("omit", "split", "keep"):
        raise ValueError(f"quads must be 'omit', 'split' or 'keep', got {quads!r}")
    n = _n_points(c, n_points)
    table = cell_faces(cell_type)
    tri = [f for f in table if len(f) == 3]
    quad = [f for f in table if len(f) == 4]
    k = len(c)
    out_f, out_c = [], []
    if tri and k:
        f = c[:, tri].reshape(-1, 3)
        owner = np.repeat(np.arange(k), len(tri))
        once = _face_counts(f, n) == 1
        out_f.append(f[once])
        out_c.append(owner[once])
    if quad and k and quads != "omit":
        q = c[:, quad].reshape(-1, 4)
        owner = np.repeat(np.arange(k), len(quad))
        once = _face_counts(q, n) == 1
        q, owner = q[once], owner[once]
        if quads == "split":
            out_f.append(np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]))
            out_c.append(np.concatenate([owner, owner]))
        else:
            out_f = [np.concatenate([f, np.full((len(f), 1), -1, np.int64)], axis=1)
                     for f in out_f]
            out_f.append(q)
            out_c.append(owner)
    width = 4 if quads == "keep" and quad else 3
    if not out_f:
        return np.zeros((0, width), dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(out_f), np.concatenate(out_c)
