"""A layered cartilage mesh built directly on the bone-side triangles.

Each bone-side triangle is extruded to its articulating counterpart and cut into
``n_layers`` layers through the thickness. Layer ``k`` of vertex ``i`` is
``base[i] + s_k (top[i] - base[i])`` with ``s_0 = 0`` and ``s_n = 1`` (assigned exactly, so
layer 0 *is* ``base_points`` bit for bit and the tied bone-cartilage faces coincide, distance
0). Node id = ``k * p + i`` (base points no face uses are dropped and the rest renumbered
in order).

Cell types
----------
``penta6`` (default)
    One 6-node wedge per triangle per layer in FEBio's order: nodes 0-2 the lower triangle
    (counter-clockwise seen from above), nodes 3-5 the ones above them. A wedge's scaled
    Jacobian and dihedral angles do not depend on its thickness, so the 0.1 mm rim is as good
    as the 2 mm centre.
``tet4``
    Each wedge split into three tets by the rule of Dompierre et al. (1999): every quad side is
    cut along the diagonal through its smallest global node id, so neighbouring columns always
    agree and the mesh is conforming. Thin layers make flat tets: with 1 mm triangles a layer
    thinner than about 0.1 mm falls below 5 degrees of dihedral angle, so the blunted rim of
    a real cartilage fails the gate with tets but passes with wedges.

Wedges pass the gate where tets of the same layers do not (measured in the docs,
explanation/meshing): use ``penta6`` unless a tet-only solver path is required.

The layer count is the same everywhere (conforming without transition elements), so the
"at least 2 layers wherever the cartilage is thicker than a fraction of its maximum" rule is
met trivially; ``grading`` makes the layers geometrically thicker (>1) or thinner (<1)
toward the top.

Surfaces (normals pointing out of the cartilage) and node sets: ``base`` (bone side, normal
toward the bone), ``top`` (articulating), ``rim`` (side wall). A wedge's side faces are
quads, which a :class:`~cargen_fe.part.Part` surface (triangles) cannot hold, so for penta6
the rim is a node set only (its quads: :func:`rim_quads`); for tet4 it is also a surface of
real tet faces.

Examples
--------
>>> import numpy as np
>>> base = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.]])
>>> part = layered_cartilage(base, base + [0, 0, 0.5], np.array([[0, 1, 2]]), n_layers=2)
>>> part.cell_type, part.n_cells, sorted(part.surfaces), sorted(part.node_sets)
('penta6', 2, ['base', 'top'], ['base', 'rim', 'top'])
"""

from __future__ import annotations

import logging

import numpy as np

from ..errors import InputError
from ..part import Part
from ..surface import check_faces, check_points
from ..topology import boundary_half_edges

__all__ = ["layered_cartilage", "split_wedges", "layer_fractions", "rim_quads"]

log = logging.getLogger(__name__)

# Dompierre et al.: rotation of the prism that brings vertex i to position 0
_PRISM_PERM = np.array([[0, 1, 2, 3, 4, 5], [1, 2, 0, 4, 5, 3], [2, 0, 1, 5, 3, 4],
                        [3, 5, 4, 0, 2, 1], [4, 3, 5, 1, 0, 2], [5, 4, 3, 2, 1, 0]])
_SPLIT_A = np.array([[0, 1, 2, 5], [0, 1, 5, 4], [0, 4, 5, 3]])  # min(P1,P5) < min(P2,P4)
_SPLIT_B = np.array([[0, 1, 2, 4], [0, 4, 2, 5], [0, 4, 5, 3]])


def split_wedges(wedges: np.ndarray) -> np.ndarray:
    """Split penta6 cells into tets conformingly (diagonals through the smallest node id).

    Parameters
    ----------
    wedges : (k, 6) int
        FEBio order (0-2 bottom counter-clockwise seen from the top, 3-5 above 0-2).

    Returns
    -------
    (3k, 4) int
        Tets of wedge ``j`` are rows ``3j .. 3j+2``, positively oriented when the wedge is.
    """
    w = np.asarray(wedges, dtype=np.int64)
    perm = _PRISM_PERM[np.argmin(w, axis=1)]
    P = np.take_along_axis(w, perm, axis=1)
    use_a = np.minimum(P[:, 1], P[:, 5]) < np.minimum(P[:, 2], P[:, 4])
    idx = np.where(use_a[:, None, None], _SPLIT_A[None], _SPLIT_B[None])  # (k, 3, 4)
    tets = np.take_along_axis(P[:, None, :].repeat(3, axis=1), idx, axis=2)
    return tets.reshape(-1, 4)


def layer_fractions(n_layers: int, grading: float = 1.0) -> np.ndarray:
    """(n+1,) float: 0 = base .. 1 = top; layer k is ``grading`` times layer k-1."""
    if n_layers < 1:
        raise InputError(f"n_layers must be at least 1, got {n_layers}")
    if grading <= 0:
        raise InputError(f"grading must be positive, got {grading}")
    if abs(grading - 1.0) < 1e-12:
        s = np.arange(n_layers + 1) / n_layers
    else:
        w = grading ** np.arange(n_layers)
        s = np.concatenate([[0.0], np.cumsum(w) / w.sum()])
    s[0], s[-1] = 0.0, 1.0
    return s


def rim_quads(faces: np.ndarray, n_points: int, n_layers: int) -> np.ndarray:
    """(r * n_layers, 4) int: the rim's side quads, normals outward, for the node numbering
    ``k * n_points + i`` of :func:`layered_cartilage` (before unused points are dropped).

    Quad ``(a_k, b_k, b_k+1, a_k+1)`` for every boundary edge ``a -> b`` (as in its face).
    """
    rim = boundary_half_edges(np.asarray(faces, dtype=np.int64), n_points)
    a, b = rim[:, 0], rim[:, 1]
    out = [np.stack([a + k * n_points, b + k * n_points, b + (k + 1) * n_points,
                     a + (k + 1) * n_points], axis=1) for k in range(n_layers)]
    return np.concatenate(out) if out else np.zeros((0, 4), dtype=np.int64)


def layered_cartilage(base_points: np.ndarray, top_points: np.ndarray, faces: np.ndarray,
                      n_layers: int = 3, cell_type: str = "penta6", *,
                      name: str = "cartilage", role: str = "cartilage",
                      grading: float = 1.0) -> Part:
    """Extrude the bone-side triangles into a layered cartilage mesh.

    Parameters
    ----------
    base_points : (p, 3) float
        Bone-side vertices (bone vertices under the cartilage).
    top_points : (p, 3) float
        Articulating vertices; ``top_points[i]`` lies above ``base_points[i]`` and the
        thickness ``|top - base|`` is positive everywhere.
    faces : (f, 3) int
        Bone-side triangles into ``base_points``, counter-clockwise seen from outside the
        bone (normal from base toward top). Reversed input is detected and flipped.
    n_layers : int
        Element layers through the thickness.
    cell_type : {"penta6", "tet4"}
    name, role : str
        Part name and material role.
    grading : float
        Ratio of consecutive layer thicknesses (1 = equal layers).

    Returns
    -------
    Part
        Surfaces ``base``, ``top`` (and ``rim`` for tet4); node sets ``base``, ``top``,
        ``rim``.

    Raises
    ------
    InputError
        Shapes do not match, a thickness is not positive, or faces are mixed up.
    """
    base = check_points(base_points, f"{name}: base_points")
    top = check_points(top_points, f"{name}: top_points")
    p = len(base)
    if top.shape != base.shape:
        raise InputError(f"{name}: top_points {top.shape} and base_points {base.shape} differ")
    f = check_faces(faces, p, f"{name}: faces")
    if not len(f):
        raise InputError(f"{name}: no faces")
    if cell_type not in ("penta6", "tet4"):
        raise InputError(f"{name}: cell_type must be 'penta6' or 'tet4', got {cell_type!r}")
    used = np.unique(f)
    d = top - base
    thick = np.linalg.norm(d, axis=1)
    bad = used[~(thick[used] > 0)]
    if len(bad):
        raise InputError(f"{name}: thickness is not positive at {len(bad)} vertices (first "
                         f"{int(bad[0])} at {np.round(base[bad[0]], 3).tolist()} mm)")
    nrm = np.cross(base[f[:, 1]] - base[f[:, 0]], base[f[:, 2]] - base[f[:, 0]])
    up = np.einsum("ij,ij->i", nrm, d[f].mean(axis=1))
    if np.count_nonzero(up < 0) > len(f) // 2:
        log.warning("%s: faces point from top to base; flipping all %d", name, len(f))
        f = f[:, [0, 2, 1]]
        up = -up
    if np.any(up <= 0):
        log.warning("%s: %d faces have their top below the base plane (inverted elements "
                    "likely)", name, int(np.count_nonzero(up <= 0)))
    s = layer_fractions(n_layers, grading)
    pts = np.empty(((n_layers + 1) * p, 3))
    pts[:p] = base
    for k in range(1, n_layers):
        pts[k * p:(k + 1) * p] = base + s[k] * d
    pts[n_layers * p:] = top
    wedges = np.concatenate([np.hstack([f + k * p, f + (k + 1) * p]) for k in range(n_layers)])
    rim = boundary_half_edges(f, p)
    quads = rim_quads(f, p, n_layers)
    a, b = rim[:, 0], rim[:, 1]
    rim_tris = []
    for k in range(n_layers):
        ak, bk, a1, b1 = a + k * p, b + k * p, a + (k + 1) * p, b + (k + 1) * p
        # diagonal through the quad's smallest id (a_k if a < b else b_k), as split_wedges
        t1 = np.where((a < b)[:, None], np.stack([ak, bk, b1], 1), np.stack([ak, bk, a1], 1))
        t2 = np.where((a < b)[:, None], np.stack([ak, b1, a1], 1), np.stack([bk, b1, a1], 1))
        rim_tris.append(np.stack([t1, t2], axis=1).reshape(-1, 3))
    rim_f = np.concatenate(rim_tris) if rim_tris else np.zeros((0, 3), np.int64)
    if cell_type == "penta6":
        cells = wedges
    else:
        cells = split_wedges(wedges)
    surfaces = {"base": f[:, [0, 2, 1]], "top": f + n_layers * p}
    if cell_type == "tet4":
        surfaces["rim"] = rim_f
    rim_nodes = np.unique(quads) if len(quads) else np.zeros(0, np.int64)
    node_sets = {"base": used, "top": used + n_layers * p, "rim": rim_nodes}
    # drop unreferenced base points (keep the k * p + i numbering otherwise)
    if len(used) < p:
        keep = np.concatenate([used + k * p for k in range(n_layers + 1)])
        remap = np.full(len(pts), -1, dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        pts = pts[keep]
        cells = remap[cells]
        surfaces = {k: remap[v] for k, v in surfaces.items()}
        node_sets = {k: remap[v] for k, v in node_sets.items()}
    part = Part(name, role, pts, cells, cell_type, surfaces, node_sets)
    log.info("%s: %d layers, %d %s cells, %d nodes", name, n_layers, part.n_cells, cell_type,
             part.n_points)
    return part
