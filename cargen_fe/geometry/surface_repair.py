"""Local repair of a closed bone surface before TetGen, leaving protected faces bit for bit.

The segmented bones self-intersect in small crumpled patches (TetGen refuses them: "input
surface mesh contain self-intersections") and carry needle and cap triangles (minimum angle
far below 5 degrees) that would give tetrahedra with tiny dihedral angles or scaled
Jacobians. :func:`repair_surface` fixes both *outside* a protected set of faces (the
cartilage footprint: the cartilage base lies exactly on it, so neither those faces nor their
vertices may change):

1. **slivers**: short edges are collapsed (needles), the longest edge of a cap triangle is
   flipped when the neighbour across it is nearly coplanar, and what remains gets a few
   steps of tangential Laplacian smoothing;
2. **self-intersections** (found with :func:`cargen_fe.geometry.intersect.intersecting_pairs`,
   shared-vertex folds included): the free vertices of the intersecting faces and a ring
   around them are smoothed (Taubin lambda/mu, little shrinkage); the ring grows until no
   pair is left.

Both steps repeat until the surface is clean or ``max_rounds`` is reached. If pairs are left
then (sheets that cross, folds larger than the smoothing reaches), the repair does not give
up but escalates: 3. **the exact arrangement** -- the surface is cut along its
self-intersections and the boundary of the solid it encloses is kept
(:func:`cargen_fe.geometry.self_intersections.resolve_self_intersections`: every face on
the input surface, the guard bit for bit), then the same rounds clean the slivers and
creases along the cuts; the report gives the faces replaced and how far the dropped parts
reached. Pairs that involve a guard face (the arrangement would cut the footprint) are
instead removed by **fairing** -- a growing region around them (2, 3, 5, 8, ... rings) is
replaced by the harmonic membrane its surroundings span (every free vertex at the mean of its
neighbours, a sparse solve); only pairs inside the guard raise. The same fairing, seeded by
the caller (``fair_vertices``), flattens the spots where TetGen made tets below the quality
gate (:func:`cargen_fe.meshing.bone.mesh_bone`). Every vertex of a protected face is locked;
a collapse next to the footprint merges the free vertex into the locked one. The loops run
over the few hundred bad triangles only, never over all faces.

Examples
--------
>>> import numpy as np
>>> from cargen_fe.surface import Surface
>>> from cargen_fe.geometry.surface_repair import repair_surface
>>> # a regular octahedron: nothing to do
>>> p = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.]])
>>> f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
...               [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
>>> res = repair_surface(Surface(p, f))
>>> res.report.n_vertices_moved, res.report.intersections_after
(0, 0)
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import GeometryError, MeshingError
from ..records import Record
from ..surface import Surface
from ..topology import grow_rings
from .edit_mesh import EditMesh as _Mesh
from .edit_mesh import collapse_short_edges as _collapse_short
from .edit_mesh import fix_slivers as _fix_slivers
from .exact import confirm_pairs
from .intersect import intersecting_pairs
from .self_intersections import resolve_self_intersections
from .triangles import triangle_min_angles

__all__ = ["RepairReport", "RepairResult", "repair_surface"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RepairReport(Record):
    """What :func:`repair_surface` changed (all lengths in mm)."""

    intersections_before: int
    intersections_after: int
    slivers_before: int  # free faces with a minimum angle below ``sliver_angle``
    slivers_after: int
    creases_before: int  # convex edges sharper than ``crease_angle``
    creases_after: int
    min_angle_before: float  # over free faces, degrees
    min_angle_after: float
    n_collapses: int
    n_flips: int
    n_vertices_moved: int  # surviving vertices whose position changed
    n_vertices_removed: int  # merged away by collapses
    max_displacement: float  # largest move of any vertex (removed ones: to their merge point)
    rounds: int
    locked_vertices: int
    faired_vertices: int = 0  # moves by the harmonic fairing (escalation or fair_vertices)
    fairing_rounds: int = 0
    arrangements: int = 0  # exact arrangements (self-unions) for crossing sheets
    arranged_pairs: int = 0  # the self-intersecting pairs they resolved
    faces_replaced: int = 0  # input faces they cut or dropped
    vertices_dropped: int = 0  # input vertices not in the result (in dropped pieces)
    removed_distance: float = 0.0  # how far the dropped pieces reached from the result
    arrangement_seconds: float = 0.0

    def summary(self) -> str:
        parts = [f"self-intersecting pairs {self.intersections_before} -> "
                 f"{self.intersections_after}",
                 f"slivers {self.slivers_before} -> {self.slivers_after} (min angle "
                 f"{self.min_angle_before:.2f} -> {self.min_angle_after:.2f} deg)",
                 f"sharp creases {self.creases_before} -> {self.creases_after}",
                 f"{self.n_collapses} collapses", f"{self.n_flips} flips",
                 f"{self.n_vertices_moved} vertices moved (max {self.max_displacement:.3f} "
                 "mm)", f"{self.n_vertices_removed} removed"]
        if self.faired_vertices:
            parts.append(f"{self.faired_vertices} faired in {self.fairing_rounds} rounds")
        if self.arrangements:
            parts.append(f"{self.arranged_pairs} pairs cut by {self.arrangements} exact "
                         f"arrangement(s) ({self.faces_replaced} faces replaced, "
                         f"{self.vertices_dropped} vertices dropped, up to "
                         f"{self.removed_distance:.3f} mm from the result)")
        return ", ".join(parts)


@dataclass(frozen=True)
class RepairResult:
    """A repaired surface and how it maps to the input.

    Attributes
    ----------
    surface : Surface
        The repaired surface.
    protected : (f,) int
        The protected faces' ids in ``surface`` (same order as given).
    vertex_map : (n_in,) int
        New vertex id of each input vertex (a collapsed vertex maps to the one it merged
        into).
    face_map : (m_in,) int
        New face id of each input face, -1 for faces removed by collapses.
    report : RepairReport
    """

    surface: Surface
    protected: np.ndarray
    vertex_map: np.ndarray
    face_map: np.ndarray
    report: RepairReport


# ----------------------------------------------------------------------------- steps

def _smooth(m: _Mesh, verts: np.ndarray, iterations: int, tangential: bool) -> None:
    """Taubin (lambda/mu) smoothing of ``verts`` (free vertices only)."""
    verts = verts[~m.locked[verts]]
    if not len(verts):
        return
    adj = m.vertex_adjacency()
    deg = np.asarray(adj.sum(axis=1)).ravel()
    sub = adj[verts]
    dsub = np.maximum(deg[verts], 1)[:, None]
    for _ in range(iterations):
        for lam in (0.5, -0.53):
            delta = sub @ m.p / dsub - m.p[verts]
            if tangential:
                n = m.vertex_normals()[verts]
                delta -= np.einsum("ij,ij->i", delta, n)[:, None] * n
            m.p[verts] += lam * delta
    m.dirty[verts] = True


def _rings(m: _Mesh, seeds: np.ndarray, k: int) -> np.ndarray:
    mask = np.zeros(len(m.p), dtype=bool)
    mask[seeds] = True
    return np.flatnonzero(grow_rings(m.vertex_adjacency(), mask, k))


def _sharp_edges(m: _Mesh, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Convex surface edges whose interior dihedral angle is below ``angle`` (degrees).

    Any tet at such an edge has a dihedral angle no larger than the crease's. Returns the
    edges ``(e, 2)`` and their vertices.
    """
    alive = m.faces_alive()
    f = m.f[alive]
    if not len(f) or angle <= 0:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    he = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    fid = np.tile(np.arange(len(f)), 3)
    key = np.sort(he, axis=1)
    k1 = key[:, 0] * np.int64(len(m.p)) + key[:, 1]
    order = np.argsort(k1, kind="stable")
    ks = k1[order]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    fa, fb = fid[order[same]], fid[order[same + 1]]
    edge = key[order[same]]
    p = m.p
    na = np.cross(p[f[fa, 1]] - p[f[fa, 0]], p[f[fa, 2]] - p[f[fa, 0]])
    nb = np.cross(p[f[fb, 1]] - p[f[fb, 0]], p[f[fb, 2]] - p[f[fb, 0]])
    la = np.linalg.norm(na, axis=1)
    lb = np.linalg.norm(nb, axis=1)
    ok = (la > 0) & (lb > 0)
    cosang = np.einsum("ij,ij->i", na, nb) / np.where(ok, la * lb, 1.0)
    opp_b = f[fb].sum(axis=1) - edge.sum(axis=1)
    side = np.einsum("ij,ij->i", p[opp_b] - p[edge[:, 0]], na)
    between = np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))
    interior = np.where(side <= 0, 180.0 - between, 180.0 + between)
    sharp = ok & (interior < angle)
    e = edge[sharp]
    return e, np.unique(e)


def _confirmed(m: _Mesh, alive: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """The ``pairs`` (ids into ``alive``, (k, 2) int) that intersect in exact arithmetic."""
    if not len(pairs):
        return pairs
    return pairs[confirm_pairs(m.p, m.f[alive], pairs)]


def _intersections(m: _Mesh, known: np.ndarray | None = None) -> np.ndarray:
    """Global ids of intersecting face pairs (shared-vertex folds included), every pair the
    float test flags confirmed in exact arithmetic (a pair sharing a vertex can be flagged
    by rounding alone).

    With ``known`` (the pairs of the previous call), only faces touching a vertex changed
    since then are re-tested; the other known pairs are kept.
    """
    alive = m.faces_alive()
    if known is None:
        pr = _confirmed(m, alive, intersecting_pairs(m.p, m.f[alive], exclude_shared=False))
        m.dirty[:] = False
        return alive[pr] if len(pr) else pr
    changed = np.any(m.dirty[m.f[alive]], axis=1)
    m.dirty[:] = False
    gone = ~m.alive
    gone[alive[changed]] = True
    keep = known[~np.any(gone[known], axis=1)] if len(known) else known
    if not changed.any():
        return keep
    pr = _confirmed(m, alive, intersecting_pairs(m.p, m.f[alive], exclude_shared=False,
                                                 only=np.flatnonzero(changed)))
    new = alive[pr] if len(pr) else pr.reshape(0, 2)
    out = np.concatenate([keep.reshape(-1, 2), new])
    return np.unique(np.sort(out, axis=1), axis=0)


def _fair(m: _Mesh, verts: np.ndarray) -> int:
    """Move the free ``verts`` onto the uniform harmonic membrane spanned by the other
    vertices (each at the mean of its neighbours); returns how many moved.

    Uniform weights keep the solve well posed on any mesh, folded or not (cotangent weights
    turn negative on folds); a region component without a fixed neighbour keeps its place.
    """
    from scipy.sparse.csgraph import connected_components
    from scipy.sparse.linalg import spsolve

    verts = np.unique(verts[~m.locked[verts]])
    if not len(verts):
        return 0
    adj = m.vertex_adjacency()
    inside = np.zeros(len(m.p), dtype=bool)
    inside[verts] = True
    rows = adj[verts]
    to_fixed = np.asarray(rows[:, ~inside].sum(axis=1)).ravel() > 0
    sub = rows[:, verts]
    _, comp = connected_components(sub, directed=False)
    anchored = np.zeros(comp.max() + 1, dtype=bool)
    anchored[comp[to_fixed]] = True
    keep = anchored[comp]  # components touching a fixed vertex
    verts, rows = verts[keep], rows[keep]
    if not len(verts):
        return 0
    inside[:] = False
    inside[verts] = True
    deg = np.asarray(rows.sum(axis=1)).ravel()
    a_rr = (sp.diags(deg) - rows[:, verts]).tocsc()
    x = np.asarray(spsolve(a_rr, rows[:, ~inside] @ m.p[~inside])).reshape(-1, 3)
    ok = np.all(np.isfinite(x), axis=1)
    m.p[verts[ok]] = x[ok]
    m.dirty[verts[ok]] = True
    return int(ok.sum())


# ----------------------------------------------------------------------------- entry point
def _rounds(m: _Mesh, pairs: np.ndarray, label: str, max_rounds: int, min_len: float,
            sliver_angle: float, crease_angle: float) -> tuple[np.ndarray, int]:
    """Rounds of sliver fixing + intersection smoothing, then (when no pair is left)
    tangential smoothing of slivers and smoothing of sharp creases. Returns the pairs left
    and the rounds run."""
    rounds = 0
    ring = 2
    for rounds in range(1, max_rounds + 1):  # noqa: B007 - rounds is reported
        if min_len > 0:
            _collapse_short(m, min_len, sliver_angle)
        _fix_slivers(m, sliver_angle)
        pairs = _intersections(m, pairs)
        if len(pairs):
            _refuse_guarded(m, pairs, label)
            seeds = np.unique(m.f[pairs.ravel()])
            _smooth(m, _rings(m, seeds, ring), 3, tangential=False)
            ring += 1
            continue
        # no intersections: smooth what is left of slivers (tangentially) and sharp creases
        alive = m.faces_alive()
        free = alive[~m.locked_face[alive]]
        ang = triangle_min_angles(m.p, m.f[free])
        sliver_seeds = np.unique(m.f[free[ang < sliver_angle]])
        sliver_seeds = sliver_seeds[~m.locked[sliver_seeds]]
        crease_seeds = _sharp_edges(m, crease_angle)[1]
        crease_seeds = crease_seeds[~m.locked[crease_seeds]]
        if not len(sliver_seeds) and not len(crease_seeds):
            break
        if len(sliver_seeds):
            _smooth(m, _rings(m, sliver_seeds, 1), 3, tangential=True)
        if len(crease_seeds):
            _smooth(m, _rings(m, crease_seeds, 1), 3, tangential=False)
    return _intersections(m, pairs), rounds


def _refuse_guarded(m: _Mesh, pairs: np.ndarray, label: str) -> None:
    if np.all(m.locked_face[pairs]):
        raise MeshingError(f"{label}: {len(pairs)} self-intersecting face pairs lie in "
                           "the protected footprint; repair the bone before choosing it")


@dataclass
class _Track:
    """Where the input's vertices and faces are in the current mesh (-1: gone), and what
    the meshes replaced so far did."""

    vertex: np.ndarray
    face: np.ndarray
    collapses: int = 0
    flips: int = 0
    removed: int = 0
    resolves: int = 0
    resolved_pairs: int = 0
    faces_replaced: int = 0
    removed_distance: float = 0.0
    seconds: float = 0.0


def _resolve(m: _Mesh, track: _Track, label: str, sliver_angle: float) -> _Mesh:
    """Replace ``m`` by the boundary of the solid it encloses
    (:func:`~cargen_fe.geometry.self_intersections.resolve_self_intersections`), the
    guard kept bit for bit; ``track`` follows the input through."""
    surf, vmap, fmap = m.compact(label)
    root = m.roots()
    guard = np.flatnonzero(m.locked_face & m.alive)
    try:
        res = resolve_self_intersections(surf, fmap[guard], sliver_angle=sliver_angle,
                                         name=label)
    except GeometryError as exc:
        raise MeshingError(str(exc)) from None
    ok = track.vertex >= 0
    v = np.full_like(track.vertex, -1)
    v[ok] = vmap[root[track.vertex[ok]]]
    ok = v >= 0
    v[ok] = res.vertex_map[v[ok]]
    f = np.full_like(track.face, -1)
    ok = track.face >= 0
    f[ok] = fmap[track.face[ok]]
    ok = f >= 0
    f[ok] = res.face_map[f[ok]]
    track.vertex, track.face = v, f
    track.collapses += m.n_collapses
    track.flips += m.n_flips
    track.removed += int((root != np.arange(len(root))).sum())
    track.resolves += 1
    track.resolved_pairs += res.report.pairs_before
    track.faces_replaced += res.report.faces_replaced
    track.removed_distance = max(track.removed_distance, res.report.removed_distance)
    track.seconds += res.report.seconds
    out = _Mesh(res.surface.points, res.surface.faces, res.protected)
    out.n_collapses = res.report.collapses  # the merges of the cut slivers
    return out


def repair_surface(surface: Surface, guard: np.ndarray | None = None, *,
                   sliver_angle: float = 10.0, crease_angle: float = 30.0,
                   short_edge: float = 0.2,
                   max_rounds: int = 8, fair_rounds: int = 8,
                   fair_vertices: np.ndarray | None = None, fair_rings: int = 1,
                   resolve: bool = True, verify: bool = False,
                   name: str | None = None) -> RepairResult:
    """Remove self-intersections and sliver triangles outside ``guard``.

    Parameters
    ----------
    surface : Surface
        Closed, consistently oriented triangle surface (mm).
    guard : (f,) int, optional
        Faces that must stay exactly as they are (with their vertices): the cartilage
        footprint and a ring of faces around it.
    sliver_angle : float
        Free triangles with a smaller minimum angle (degrees) are improved.
    short_edge : float
        Free edges shorter than this fraction of the median edge length are collapsed
        (clusters of tiny faces make TetGen grade badly); 0 switches it off.
    crease_angle : float
        Convex edges whose interior dihedral angle (degrees) is smaller are smoothed: every
        tet at such an edge would have a dihedral angle at most this small.
    max_rounds : int
        Rounds of sliver fixing + intersection smoothing.
    fair_rounds : int
        Rounds of harmonic fairing on growing regions for self-intersecting pairs that
        involve a guard face (the arrangement cannot cut those) when the smoothing rounds
        leave them (0: none).
    fair_vertices : (v,) int, optional
        Vertices whose neighbourhood (``fair_rings`` rings) is faired before anything else
        (free ones only), for example where the tets below the quality gate touch the
        surface.
    fair_rings : int
        Rings around ``fair_vertices``.
    resolve : bool
        Resolve the self-intersections the smoothing rounds leave by the exact arrangement
        (the boundary of the solid the surface encloses, see
        :func:`~cargen_fe.geometry.self_intersections.resolve_self_intersections`), then
        clean its slivers with the same rounds; False raises instead.
    verify : bool
        Re-test the whole surface for self-intersections at the end (the loop re-tests only
        the faces it changed, which is exact but local).
    name : str, optional
        Used in messages (defaults to ``surface.name``).

    Returns
    -------
    RepairResult

    Raises
    ------
    MeshingError
        When intersecting faces all lie in the guard, or intersections that involve guard
        faces remain after the smoothing and fairing rounds.
    """
    label = name or surface.name
    prot = (np.zeros(0, dtype=np.int64) if guard is None
            else np.unique(np.asarray(guard, dtype=np.int64)))
    if prot.size and (prot.min() < 0 or prot.max() >= surface.n_faces):
        raise MeshingError(f"{label}: protected face ids outside 0..{surface.n_faces - 1}")
    m = _Mesh(surface.points, surface.faces, prot)
    p0 = m.p.copy()
    track = _Track(np.arange(surface.n_points), np.arange(surface.n_faces))
    free0 = np.flatnonzero(~m.locked_face)
    ang0 = triangle_min_angles(m.p, m.f[free0])
    slivers_before = int((ang0 < sliver_angle).sum())
    pairs = _intersections(m)
    inter_before = len(pairs)
    creases_before = len(_sharp_edges(m, crease_angle)[0])
    n_fair = fair_round = 0
    if fair_vertices is not None and len(fair_vertices):
        seeds = np.asarray(fair_vertices, dtype=np.int64)
        n_fair += _fair(m, _rings(m, seeds, max(fair_rings, 0)))
    min_len = short_edge * float(np.median(surface.edge_lengths)) if short_edge > 0 else 0.0
    pairs, rounds = _rounds(m, pairs, label, max_rounds, min_len, sliver_angle, crease_angle)
    k = 2
    while len(pairs) and fair_round < fair_rounds and (
            m.locked_face[pairs].any() or not resolve):
        # pairs with a guard face: the arrangement would cut it; fair the free side
        _refuse_guarded(m, pairs, label)
        near = pairs[m.locked_face[pairs].any(axis=1)] if resolve else pairs
        fair_round += 1
        n_fair += _fair(m, _rings(m, np.unique(m.f[near.ravel()]), k))
        if min_len > 0:
            _collapse_short(m, min_len, sliver_angle)
        _fix_slivers(m, sliver_angle)
        pairs = _intersections(m, pairs)
        k = int(np.ceil(1.5 * k))
    if fair_round:
        log.info("%s: repair: fairing (%d rounds) for self-intersections the smoothing left",
                 label, fair_round)
    while resolve and len(pairs) and track.resolves < 3 and not m.locked_face[pairs].any():
        # sheets that cross: the boundary of the solid they enclose, then its slivers
        m = _resolve(m, track, label, sliver_angle)
        pairs, more = _rounds(m, _intersections(m), label, max_rounds, min_len,
                              sliver_angle, crease_angle)
        rounds += more
    if verify:
        pairs = _intersections(m)
    if len(pairs):
        raise MeshingError(f"{label}: {len(pairs)} self-intersecting face pairs remain after "
                           f"{rounds} repair rounds, {fair_round} fairing rounds and "
                           f"{track.resolves} arrangements (first faces {pairs[:3].tolist()})")
    # compact
    new_surface, vmap, fmap = m.compact(label)
    root = m.roots()
    alive = m.faces_alive()
    ok = track.vertex >= 0
    vertex_map = np.full(surface.n_points, -1, dtype=np.int64)
    vertex_map[ok] = vmap[root[track.vertex[ok]]]
    face_map = np.full(surface.n_faces, -1, dtype=np.int64)
    ok = track.face >= 0
    face_map[ok] = fmap[track.face[ok]]
    kept = np.flatnonzero(vertex_map >= 0)
    merged = root[track.vertex[kept]] != track.vertex[kept]
    disp = np.linalg.norm(new_surface.points[vertex_map[kept]] - p0[kept], axis=1)
    free1 = np.flatnonzero(~m.locked_face[alive])
    ang1 = triangle_min_angles(new_surface.points, new_surface.faces[free1])
    protected_new = face_map[np.asarray(guard, dtype=np.int64)] if (
        guard is not None) else np.zeros(0, dtype=np.int64)
    report = RepairReport(
        intersections_before=inter_before,
        intersections_after=0,
        slivers_before=slivers_before,
        slivers_after=int((ang1 < sliver_angle).sum()),
        creases_before=creases_before,
        creases_after=len(_sharp_edges(m, crease_angle)[0]),
        min_angle_before=float(ang0.min()) if len(ang0) else 180.0,
        min_angle_after=float(ang1.min()) if len(ang1) else 180.0,
        n_collapses=track.collapses + m.n_collapses,
        n_flips=track.flips + m.n_flips,
        n_vertices_moved=int(((disp > 0) & ~merged).sum()),
        n_vertices_removed=track.removed + int((root != np.arange(len(root))).sum()),
        max_displacement=float(disp.max(initial=0.0)),
        rounds=rounds,
        locked_vertices=int(m.locked.sum()),
        faired_vertices=n_fair,
        fairing_rounds=fair_round,
        arrangements=track.resolves,
        arranged_pairs=track.resolved_pairs,
        faces_replaced=track.faces_replaced,
        vertices_dropped=int((vertex_map < 0).sum()),
        removed_distance=track.removed_distance,
        arrangement_seconds=track.seconds,
    )
    log.info("%s: repair: %s", label, report.summary())
    return RepairResult(new_surface, protected_new, vertex_map, face_map, report)
