"""Fast edge bookkeeping on index arrays (1-D int64 keys instead of row-wise ``np.unique``)."""

from __future__ import annotations

import numpy as np

__all__ = ["half_edges", "edge_keys", "unique_edges", "unique_rows_sorted",
           "boundary_half_edges"]


def half_edges(faces: np.ndarray) -> np.ndarray:
    """(3m, 2) int: half-edge ``k*m + i`` is edge ``k`` of face ``i`` (``f[i,k] -> f[i,k+1]``)."""
    f = np.asarray(faces, dtype=np.int64)
    return np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])


def edge_keys(edges: np.ndarray, n: int) -> np.ndarray:
    """(k,) int64 keys of undirected edges, ``min * n + max``."""
    e = np.asarray(edges, dtype=np.int64)
    lo = np.minimum(e[:, 0], e[:, 1])
    hi = np.maximum(e[:, 0], e[:, 1])
    return lo * np.int64(max(n, 1)) + hi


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


def unique_rows_sorted(rows: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unique triangles ignoring vertex order: (unique first indices, inverse)."""
    r = np.sort(np.asarray(rows, dtype=np.int64), axis=1)
    nn = np.int64(max(n, 1))
    keys = (r[:, 0] * nn + r[:, 1]) * nn + r[:, 2]
    _, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    return first, inv.ravel()


def boundary_half_edges(faces: np.ndarray, n: int) -> np.ndarray:
    """(b, 2) int: half-edges of edges used by one face only, directed as in their face
    (the face on the left), in half-edge order (see :func:`half_edges`)."""
    _, inv, cnt = unique_edges(faces, n)
    return half_edges(faces)[cnt[inv] == 1]
