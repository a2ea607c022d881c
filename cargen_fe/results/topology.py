"""Element faces: which elements are face neighbours, which faces bound a domain.

Faces are matched by their sorted corner nodes (one lexsort over all faces), so a domain of
a million tets costs about a second, once.
"""

from __future__ import annotations

import numpy as np

__all__ = ["element_faces", "face_neighbours", "boundary_faces"]

# faces of each element family as local corner indices, outward for FEBio's node order
_FACES: dict[str, list[tuple[int, ...]]] = {
    "tet": [(0, 1, 3), (1, 2, 3), (0, 3, 2), (0, 2, 1)],
    "hex": [(0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7), (0, 3, 2, 1),
            (4, 5, 6, 7)],
    "penta": [(0, 1, 4, 3), (1, 2, 5, 4), (0, 3, 5, 2), (0, 2, 1), (3, 4, 5)],
    "pyra": [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4), (0, 3, 2, 1)],
}


def _face_table(elem_type: str) -> list[tuple[int, ...]]:
    for key, faces in _FACES.items():
        if elem_type.startswith(key):
            return faces
    raise ValueError(f"no face table for element type {elem_type!r}")


def element_faces(connectivity: np.ndarray, elem_type: str = "tet4"
                  ) -> tuple[np.ndarray, np.ndarray]:
    """All faces of all elements.

    Parameters
    ----------
    connectivity : (k, c) int
        Node indices; only corner nodes are used (tet10 works like tet4).
    elem_type : str
        FEBio element type name.

    Returns
    -------
    faces : (k * f, w) int64
        Corner nodes in outward order, padded with -1 when an element family mixes
        triangles and quads (``w`` = the largest face size).
    owner : (k * f,) int64
        Element index of each face.
    """
    conn = np.asarray(connectivity, dtype=np.int64)
    k = conn.shape[0]
    table = _face_table(elem_type)
    width = max(len(f) for f in table)
    rows = []
    for f in table:
        cols = conn[:, list(f)]
        if len(f) < width:
            cols = np.concatenate([cols, np.full((k, width - len(f)), -1, np.int64)], axis=1)
        rows.append(cols)
    faces = np.concatenate(rows, axis=0) if rows else np.zeros((0, width), np.int64)
    owner = np.tile(np.arange(k, dtype=np.int64), len(table))
    return faces, owner


def _matched(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sort faces by their node sets; return (order, same) with same[i] = row i == row i+1."""
    key = np.sort(faces, axis=1)
    order = np.lexsort(key.T[::-1])
    ks = key[order]
    same = np.all(ks[1:] == ks[:-1], axis=1) if len(ks) > 1 else np.zeros(0, bool)
    return order, same


def face_neighbours(connectivity: np.ndarray, elem_type: str = "tet4") -> np.ndarray:
    """Pairs of elements that share a face.

    Returns
    -------
    (p, 2) int64
        Element index pairs ``(i, j)`` with ``i < j``.
    """
    conn = np.asarray(connectivity, dtype=np.int64)
    if conn.shape[0] < 2:
        return np.zeros((0, 2), dtype=np.int64)
    faces, owner = element_faces(conn, elem_type)
    order, same = _matched(faces)
    idx = np.nonzero(same)[0]
    a, b = owner[order[idx]], owner[order[idx + 1]]
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    return pairs[pairs[:, 0] != pairs[:, 1]]


def boundary_faces(connectivity: np.ndarray, elem_type: str = "tet4"
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Faces that belong to one element only (the domain's boundary).

    Returns
    -------
    faces : (b, w) int64
        Outward corner nodes, -1 padded (see :func:`element_faces`).
    owner : (b,) int64
        Element index of each boundary face.
    """
    conn = np.asarray(connectivity, dtype=np.int64)
    faces, owner = element_faces(conn, elem_type)
    if len(faces) == 0:
        return faces, owner
    order, same = _matched(faces)
    shared = np.zeros(len(faces), dtype=bool)
    shared[:-1] |= same
    shared[1:] |= same
    keep = order[~shared]
    keep.sort()
    return faces[keep], owner[keep]
