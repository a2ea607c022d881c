"""The last few tets below the quality gate: their cavity re-tetrahedralised by TetGen.

When :func:`~cargen_fe.meshing.optimize.improve_tets` and the TetGen retries of
:func:`~cargen_fe.meshing.bone.mesh_bone` leave a handful of tets below the gate (thin walls
a fraction of the edge length thick, where every tet spans the wall; sheets that nearly
touch), :func:`remesh_cavities` cuts out the failing tets and ``rings`` rings of tets around
them (every tet sharing a vertex, ring by ring), and has TetGen mesh each cavity again
with its boundary kept exactly (switch ``Y``: the cavity's faces towards the rest of the
mesh and the bone surface's faces in it are kept, so the mesh stays conforming and the
surface -- the cartilage footprint included -- does not change) and Steiner points only
inside; the optimiser (:func:`~.optimize.improve_tets`) then works on the new tets, the
cavity's boundary fixed. A cavity's new tets replace the old ones only when fewer of them
fail the gate, or as many with a better worst quality; the rings grow (1, 2, 3 by default)
for the tets still failing. Nothing else of the mesh changes.

Examples
--------
>>> from cargen_fe.meshing.cavity import remesh_cavities   # doctest: +SKIP
>>> nodes, tets, rep = remesh_cavities(nodes, tets, QualityThresholds())  # doctest: +SKIP
>>> rep.bad_before, rep.bad_after   # doctest: +SKIP
(20, 0)
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import MeshingError
from ..records import Record
from ..surface import Surface
from ..topology import boundary_faces
from .optimize import improve_tets, tet_q
from .quality import QualityThresholds, failing_cells
from .tetgen_backend import TetgenOptions, tetrahedralize

__all__ = ["CavityReport", "remesh_cavities"]

log = logging.getLogger(__name__)

#: TetGen switches for a cavity: a tight radius-edge bound and a strong optimisation.
CAVITY_OPTIONS = TetgenOptions(min_ratio=1.3, min_dihedral=12.0, opt_max_dihedral=130.0)


@dataclass(frozen=True)
class CavityReport(Record):
    """What :func:`remesh_cavities` did."""

    bad_before: int
    bad_after: int
    cavities: int  # cavities re-meshed and taken
    tried: int  # cavities TetGen was run on
    tets_replaced: int
    tets_new: int
    steiner_points: int  # new interior nodes
    rings: int  # the most rings a taken cavity needed
    seconds: float

    def summary(self) -> str:
        return (f"tets below the gate {self.bad_before} -> {self.bad_after}: {self.cavities} "
                f"of {self.tried} cavities re-meshed ({self.tets_replaced} tets -> "
                f"{self.tets_new}, {self.steiner_points} new interior nodes, up to "
                f"{self.rings} rings); {self.seconds:.1f} s")


def _vertex_rings(tets: np.ndarray, n: int, seeds: np.ndarray, k: int) -> np.ndarray:
    """(t,) bool: the seed tets and every tet within ``k`` rings (sharing a vertex)."""
    inc = sp.coo_matrix((np.ones(tets.size), (np.repeat(np.arange(len(tets)), 4),
                                              tets.ravel())), shape=(len(tets), n)).tocsr()
    sel = np.zeros(len(tets), dtype=bool)
    sel[seeds] = True
    for _ in range(k):
        verts = np.asarray(inc[sel].sum(axis=0)).ravel() > 0
        sel = np.asarray(inc @ verts.astype(np.float64)).ravel() > 0
    return sel


def _components(tets: np.ndarray, ids: np.ndarray) -> list[np.ndarray]:
    """The tets ``ids`` grouped by shared faces."""
    sub = tets[ids]
    faces = np.sort(np.concatenate([sub[:, [1, 2, 3]], sub[:, [0, 2, 3]], sub[:, [0, 1, 3]],
                                    sub[:, [0, 1, 2]]]), axis=1)
    owner = np.tile(np.arange(len(ids)), 4)
    _, inv = np.unique(faces, axis=0, return_inverse=True)
    inv = inv.ravel()
    inc = sp.coo_matrix((np.ones(len(inv)), (owner, inv)),
                        shape=(len(ids), int(inv.max()) + 1)).tocsr()
    n, lab = connected_components(inc @ inc.T, directed=False)
    return [ids[lab == i] for i in range(n)]


def _remesh_one(nodes: np.ndarray, tets: np.ndarray, cavity: np.ndarray,
                th: QualityThresholds, name: str, timeout: float
                ) -> tuple[np.ndarray, np.ndarray] | None:
    """New points (appended after ``nodes``) and tets (global ids) for one cavity, or None
    when TetGen refuses it or the result is not better."""
    old = tets[cavity]
    bf, _ = boundary_faces(old, "tet4", len(nodes))
    verts = np.unique(bf)
    local = np.full(len(nodes), -1, dtype=np.int64)
    local[verts] = np.arange(len(verts))
    surf = Surface(nodes[verts], local[bf], f"{name} cavity")
    if not surf.is_closed or not surf.is_edge_manifold:
        return None
    try:
        pts, new = tetrahedralize(surf, name=f"{name} cavity", options=CAVITY_OPTIONS,
                                  timeout=timeout)
    except MeshingError as exc:
        log.debug("%s: cavity of %d tets refused: %s", name, len(cavity), exc)
        return None
    n_b = len(verts)
    # the optimiser on the cavity's own tets (its boundary, the first n_b points, fixed):
    # next to a thin wall TetGen's Steiner points make slivers of their own
    pts, new, _ = improve_tets(pts, new, fixed=np.arange(len(pts)) < n_b,
                               remove_boundary=False)
    gid = np.concatenate([verts, len(nodes) + np.arange(len(pts) - n_b)])
    new_pts = pts[n_b:]
    new_tets = gid[new]
    allp = np.vstack([nodes, new_pts])
    fail_old = len(failing_cells(nodes, old, "tet4", th))
    fail_new = len(failing_cells(allp, new_tets, "tet4", th))
    q_old = float(tet_q(nodes, old).min())
    q_new = float(tet_q(allp, new_tets).min())
    if fail_new < fail_old or (fail_new == fail_old and q_new > q_old):
        return new_pts, new_tets
    return None


def remesh_cavities(nodes: np.ndarray, tets: np.ndarray,
                    thresholds: QualityThresholds | None = None, *,
                    rings: tuple[int, ...] = (1, 2, 3), name: str = "bone",
                    timeout: float = 60.0) -> tuple[np.ndarray, np.ndarray, CavityReport]:
    """Re-tetrahedralise the cavities around the tets below the gate.

    Parameters
    ----------
    nodes : (n, 3) float
    tets : (k, 4) int
        Positively oriented.
    thresholds : QualityThresholds, optional
        The gate (default :class:`~cargen_fe.meshing.quality.QualityThresholds`).
    rings : tuple of int
        Cavity sizes tried in turn for the tets still failing: rings of tets (sharing a
        vertex) around them.
    name : str
        Used in messages.
    timeout : float
        TetGen time limit per cavity (s).

    Returns
    -------
    nodes : (n2, 3) float
        The input nodes (the same rows; a cavity's interior nodes are no longer used by
        any tet, the caller drops them) and the new interior ones after them.
    tets : (k2, 4) int
    report : CavityReport
    """
    t0 = time.perf_counter()
    th = thresholds or QualityThresholds()
    p = np.asarray(nodes, dtype=np.float64)
    t = np.asarray(tets, dtype=np.int64)
    bad = failing_cells(p, t, "tet4", th)
    bad_before = len(bad)
    taken = tried = replaced = made = steiner = used_rings = 0
    for k in rings:
        if not len(bad):
            break
        region = np.flatnonzero(_vertex_rings(t, len(p), bad, k))
        keep = np.ones(len(t), dtype=bool)
        add_t: list[np.ndarray] = []
        add_p: list[np.ndarray] = []
        n_next = len(p)
        for cav in _components(t, region):
            tried += 1
            got = _remesh_one(p, t, cav, th, name, timeout)
            if got is None:
                continue
            new_pts, new_tets = got
            # renumber this cavity's new points after those of the cavities taken before
            shift = n_next - len(p)
            new_tets = np.where(new_tets >= len(p), new_tets + shift, new_tets)
            n_next += len(new_pts)
            keep[cav] = False
            add_t.append(new_tets)
            add_p.append(new_pts)
            taken += 1
            replaced += len(cav)
            made += len(new_tets)
            steiner += len(new_pts)
            used_rings = max(used_rings, k)
        if add_t:
            p = np.vstack([p, *add_p])
            t = np.vstack([t[keep], *add_t])
        bad = failing_cells(p, t, "tet4", th)
    rep = CavityReport(bad_before, len(bad), taken, tried, replaced, made, steiner,
                       used_rings, time.perf_counter() - t0)
    log.info("%s: cavities: %s", name, rep.summary())
    return p, t, rep
