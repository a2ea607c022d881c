"""Local, topology-preserving repair of a closed surface inside a zone of faces.

Used on the bone under and around the cartilage before the cartilage is built: a fold or a
self-intersection there would be copied into the cartilage (its base *is* the bone), and a
sliver triangle there becomes a sliver wedge. Only vertex positions change - faces and
their ids stay - so footprints given as face ids remain valid, and the repaired surface is
simply *the* bone from then on.

1. **Self-intersections and folds** (face pairs found by
   :func:`~cargen_fe.geometry.intersect.intersecting_pairs`, contacts beyond a shared
   vertex or edge included, each confirmed in exact arithmetic by
   :func:`~cargen_fe.geometry.exact.confirm_pairs`): the vertex in the most intersecting
   pairs moves toward the centroid of its neighbours by the smallest fraction (bisection)
   that leaves its fan free of intersections and flipped faces, with no angle below
   ``sliver_angle`` where the full move allows that; repeated while pairs remain. Defects a
   single vertex cannot undo (a crossing sheet) are relaxed as a group: the vertices of the
   remaining faces and a growing ring around them move to their neighbours' centroid, the
   rest fixed, until no pair is left.
2. **Slivers** (smallest angle below ``sliver_angle``): the obtuse vertex of a cap, or one
   end of the short edge of a needle, moves tangentially toward its neighbours' centroid by
   the smallest fraction that lifts its fan above the threshold (or as far as that improves
   the fan's smallest angle), never creating an intersection or a flipped face.

The tests after a move look only at the faces near the moved vertex; the zone is checked
as a whole once at the start.

Examples
--------
>>> import numpy as np
>>> from cargen_fe.phantom import hip_phantom
>>> bone = hip_phantom(3.0).head
>>> top = np.flatnonzero(bone.face_centroids[:, 2] > 15)
>>> pts = bone.points.copy()
>>> v = bone.faces[top[0], 0]
>>> w = bone.faces[top[0], 1]
>>> pts[v] = pts[w] + 0.6 * (pts[w] - pts[v])        # fold v over its neighbour w
>>> from cargen_fe.surface import Surface
>>> fixed, rep = repair_zone(Surface(pts, bone.faces), top)
>>> rep.intersections_before > 0, rep.intersections_after, rep.vertices_moved
(True, 0, 1)
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import GeometryError
from ..records import Record
from ..surface import Surface
from ..topology import grow_rings
from .exact import confirm_pairs
from .intersect import intersecting_pairs
from .triangles import corner_normals, triangle_angles, triangle_min_angles

__all__ = ["LocalRepairReport", "repair_zone", "zone_pairs"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LocalRepairReport(Record):
    """What :func:`repair_zone` found and changed (lengths in mm, angles in degrees).

    ``places`` are the centres of the first few defects (clusters of intersecting pairs).
    """

    name: str
    zone_faces: int  # checked (the zone less the faces known clean)
    intersections_before: int
    intersections_after: int
    slivers_before: int
    slivers_after: int
    min_angle_before: float
    min_angle_after: float
    vertices_moved: int
    max_displacement: float
    mean_displacement: float
    places: list[list[float]] = field(default_factory=list)
    faces_replaced: int = 0  # input faces the arrangement cut or dropped (0: faces kept)
    removed_distance: float = 0.0  # how far the dropped pieces reached from the result

    @property
    def changed(self) -> bool:
        return self.vertices_moved > 0 or self.faces_replaced > 0

    def summary(self) -> str:
        return (f"{self.name}: {self.intersections_before} self-intersecting pairs and "
                f"{self.slivers_before} slivers (< angle) in the {self.zone_faces}-face zone; "
                f"{self.vertices_moved} vertices moved (max {self.max_displacement:.3f} mm, "
                f"mean {self.mean_displacement:.3f} mm); {self.intersections_after} pairs and "
                f"{self.slivers_after} slivers left, smallest angle "
                f"{self.min_angle_before:.2f} -> {self.min_angle_after:.2f} deg"
                + (f"; crossing sheets cut by the exact arrangement: {self.faces_replaced} "
                   f"faces replaced, the dropped parts up to {self.removed_distance:.3f} mm "
                   "from the result" if self.faces_replaced else ""))


class _Fans:
    """Vertex fans and a face-centroid tree for local queries over a subset of the faces
    (all the faces of every vertex it touches; topology never changes)."""

    def __init__(self, points: np.ndarray, faces: np.ndarray, subset: np.ndarray) -> None:
        sub = faces[subset]
        flat = sub.ravel()
        order = np.argsort(flat, kind="stable")
        self.starts = np.searchsorted(flat[order], np.arange(len(points) + 1))
        self.fid = subset[order // 3]
        self.faces = faces
        self.ids = subset
        self.tree = cKDTree(points[sub].mean(axis=1))
        edges = points[sub] - points[sub[:, [1, 2, 0]]]
        self.reach = 2.0 * float(np.linalg.norm(edges, axis=2).max())

    def fan(self, v: int) -> np.ndarray:
        return self.fid[self.starts[v]:self.starts[v + 1]]

    def ring(self, v: int) -> np.ndarray:
        r = np.unique(self.faces[self.fan(v)])
        return r[r != v]

    def near(self, x: np.ndarray, radius: float) -> np.ndarray:
        """Faces whose centroid lies within ``radius`` + twice the longest edge of ``x``."""
        hits = self.tree.query_ball_point(x, radius + self.reach)
        return self.ids[np.asarray(hits, dtype=np.int64)]


def _around(points: np.ndarray, faces: np.ndarray, seeds: np.ndarray, radius: float
            ) -> np.ndarray:
    """(k,) int: the faces with a vertex within ``radius`` of a vertex of the ``seeds`` faces,
    and every other face of those vertices (complete fans)."""
    tree = cKDTree(points[np.unique(faces[seeds])])
    d, _ = tree.query(points, distance_upper_bound=radius)
    near = np.isfinite(d)
    return np.flatnonzero(near[faces].any(axis=1))


def zone_pairs(points: np.ndarray, faces: np.ndarray, zone: np.ndarray) -> np.ndarray:
    """(k, 2) int: intersecting face pairs (contacts beyond a shared vertex or edge
    included) that involve a face of ``zone``, sorted rows.

    The same pairs as ``intersecting_pairs(..., exclude_shared=False, only=zone)``, found by
    testing the whole of the faces whose boxes overlap the zone's box (a self test over a
    subset pairs its faces faster than ball queries around each zone face do).
    """
    zone = np.unique(np.asarray(zone, dtype=np.int64))
    if len(zone) < 2000:
        pr = intersecting_pairs(points, faces, exclude_shared=False, only=zone)
        return pr if len(pr) else pr.reshape(0, 2)
    tri = points[faces]
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    zlo, zhi = lo[zone].min(axis=0), hi[zone].max(axis=0)
    near = np.flatnonzero(np.all((hi >= zlo) & (lo <= zhi), axis=1))
    pr = intersecting_pairs(points, faces[near], exclude_shared=False)
    if not len(pr):
        return pr.reshape(0, 2)
    pr = near[pr]
    in_zone = np.zeros(len(faces), dtype=bool)
    in_zone[zone] = True
    return np.sort(pr[in_zone[pr].any(axis=1)], axis=1)


def _pairs_with(points: np.ndarray, faces: np.ndarray, local: np.ndarray,
                focus: np.ndarray) -> np.ndarray:
    """Intersecting pairs (global face ids) among the ``local`` faces that involve ``focus``."""
    ids = np.union1d(local, focus)
    pos = np.flatnonzero(np.isin(ids, focus))
    pr = intersecting_pairs(points, faces[ids], exclude_shared=False, only=pos)
    return ids[pr] if len(pr) else pr.reshape(0, 2)


def _clusters(pairs: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """Groups of intersecting pairs connected through shared vertices, largest first."""
    if not len(pairs):
        return []
    k = len(pairs)
    rows = np.repeat(np.arange(k), 6)
    inc = sp.coo_matrix((np.ones(rows.size), (rows, faces[pairs].ravel())),
                        shape=(k, int(faces.max()) + 1)).tocsr()
    n, lab = connected_components(inc @ inc.T, directed=False)
    return sorted((pairs[lab == i] for i in range(n)), key=len, reverse=True)


def _place(points: np.ndarray, faces: np.ndarray, pairs: np.ndarray) -> list[float]:
    return [round(float(x), 1) for x in points[faces[pairs].ravel()].mean(axis=0)]


def _relax_groups(points: np.ndarray, faces: np.ndarray, pairs: np.ndarray,
                  find_pairs: Callable[[], np.ndarray], max_rings: int = 4,
                  iterations: int = 10) -> np.ndarray:
    """Move the vertices of the intersecting faces, and a ring around them growing by one per
    attempt, to their neighbours' centroid (Jacobi steps of 0.5, the rest fixed) until no
    pair is left; ``points`` is changed in place. Returns the pairs left."""
    n = len(points)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    adj = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    adj = ((adj + adj.T) > 0).astype(np.float64).tocsr()
    deg = np.maximum(np.asarray(adj.sum(axis=1)).ravel(), 1.0)
    for k in range(max_rings + 1):
        sel = np.zeros(n, dtype=bool)
        sel[faces[pairs.ravel()]] = True
        sel = grow_rings(adj, sel, k)
        vs = np.flatnonzero(sel)
        sub = adj[vs]
        for _ in range(iterations * (k + 1)):
            points[vs] += 0.5 * (sub @ points / deg[vs, None] - points[vs])
        pairs = find_pairs()
        if not len(pairs):
            break
    return pairs


def repair_zone(surface: Surface, zone_faces: np.ndarray, *, sliver_angle: float = 10.0,
                max_move: float = 3.0, max_rounds: int = 8,
                known_clean: np.ndarray | None = None, resolve: bool = True,
                name: str | None = None) -> tuple[Surface, LocalRepairReport]:
    """Remove self-intersections, folds and sliver triangles in a zone by moving vertices.

    Parameters
    ----------
    surface : Surface
        Closed triangle surface (mm).
    zone_faces : (z,) int
        Faces to check (for example a cartilage footprint and two rings around it); their
        vertices may move. Intersections of zone faces with faces outside it count too.
    sliver_angle : float
        Triangles with a smaller angle (degrees) are improved where a move can do it.
    max_move : float
        No vertex may move farther than this (mm): a defect that needs more is not a local
        one (a sheet through the bone), and is refused.
    max_rounds : int
        Rounds over the remaining defects.
    known_clean : (m,) bool, optional
        Faces already known to be free of intersections with each other (the zone of an
        earlier call on this surface): only the other zone faces are checked, and their
        pairs with any face.
    resolve : bool
        When moving vertices leaves intersecting pairs (sheets that cross), cut the surface
        along its self-intersections and keep the boundary of the solid it encloses
        (:func:`~cargen_fe.geometry.self_intersections.resolve_self_intersections`, nothing
        protected), then repair the zone's slivers on that surface. Faces then change (the
        report's ``faces_replaced``): footprints given as face ids must be found again on
        the result. False raises instead.
    name : str, optional
        Used in messages (default ``surface.name``).

    Returns
    -------
    surface : Surface
        The same faces with some vertices moved (``surface`` itself when nothing was found),
        or, when the arrangement was needed, the surface it made (same vertex numbering
        for the vertices it kept, new faces along the cuts).
    report : LocalRepairReport

    Raises
    ------
    GeometryError
        When removing the intersections by moves would move a vertex farther than
        ``max_move`` (not a local defect), naming where, or (``resolve=False``) when
        intersecting pairs remain.
    """
    label = name or surface.name
    faces = surface.faces
    zone = np.unique(np.asarray(zone_faces, dtype=np.int64))
    pts = surface.points.copy()
    clean = (np.zeros(surface.n_faces, dtype=bool) if known_clean is None
             else np.asarray(known_clean, dtype=bool))
    check = zone[~clean[zone]]

    in_zone = np.zeros(surface.n_faces, dtype=bool)
    in_zone[zone] = True
    min_angle = np.full(surface.n_faces, 180.0)
    if len(check):
        min_angle[check] = triangle_min_angles(pts, faces[check])

    def moved_faces() -> np.ndarray:
        mv = np.any(pts != surface.points, axis=1)
        if not mv.any():
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(mv[faces].any(axis=1))

    def find_pairs() -> np.ndarray:
        ids = np.union1d(check, moved_faces())
        if not len(ids):
            return np.zeros((0, 2), dtype=np.int64)
        pr = zone_pairs(pts, faces, ids)
        # the float test also flags exactly coplanar neighbours (a subdivided mesh): keep the
        # pairs that exact arithmetic confirms
        return pr[confirm_pairs(pts, faces, pr)] if len(pr) else pr

    def find_slivers() -> tuple[np.ndarray, float]:
        mf = moved_faces()
        mf = mf[in_zone[mf]]
        if len(mf):
            min_angle[mf] = triangle_min_angles(pts, faces[mf])
        ids = np.union1d(check, mf)
        if not len(ids):
            return ids, 180.0
        return ids[min_angle[ids] < sliver_angle], float(min_angle[ids].min())

    pairs0 = find_pairs()
    slivers0, min0 = find_slivers()
    if not len(pairs0) and not len(slivers0):
        return surface, LocalRepairReport(label, len(check), 0, 0, 0, 0, min0, min0, 0, 0.0,
                                          0.0)
    seeds = np.unique(np.concatenate([pairs0.ravel(), slivers0]))
    local_edge = float(np.linalg.norm(pts[faces[seeds]] - pts[faces[seeds][:, [1, 2, 0]]],
                                      axis=2).max())
    fans = _Fans(pts, faces, _around(pts, faces, seeds, 2 * max_move + 4 * local_edge))
    places = [_place(pts, faces, c) for c in _clusters(pairs0, faces)[:5]]

    def fan_state(v: int, local: np.ndarray, ref: np.ndarray) -> tuple[bool, float]:
        """(fan clear of intersections and flips, its smallest angle) at v's position."""
        fan = fans.fan(v)
        angle = float(triangle_angles(pts, faces[fan]).min())
        if np.any(corner_normals(pts[faces[fan]]) @ ref <= 0):
            return False, angle
        return not len(_pairs_with(pts, faces, local, fan)), angle

    def relocate(v: int, tangential: bool) -> bool:
        """Move v toward its neighbours' centroid by the smallest fraction that works."""
        ring = fans.ring(v)
        if len(ring) < 3:
            return False
        start = pts[v].copy()
        around = np.unique(np.concatenate([fans.fan(int(u)) for u in ring]))
        n = corner_normals(pts[faces[around]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        ref = n.sum(axis=0)
        ref /= max(float(np.linalg.norm(ref)), 1e-300)
        delta = pts[ring].mean(axis=0) - start
        if tangential:
            delta -= (delta @ ref) * ref
            far = float(np.linalg.norm(start + delta - surface.points[v]))
            if far > max_move:  # slivers are fixed by small moves only
                return False
        local = fans.near(start, float(np.linalg.norm(delta)))
        ok0, a0 = fan_state(v, local, ref)

        def at(lam: float) -> tuple[bool, float]:
            pts[v] = start + lam * delta
            return fan_state(v, local, ref)

        ok1, a1 = at(1.0)
        # a fold must come out clear; a sliver's fan must also get better angles
        if not ok1 or ((tangential or ok0) and a1 <= a0):
            pts[v] = start
            return False
        goal = min(sliver_angle, a1)
        lo, hi = 0.0, 1.0
        for _ in range(8):
            mid = 0.5 * (lo + hi)
            ok, a = at(mid)
            if ok and a >= goal - 1e-9:
                hi = mid
            else:
                lo = mid
        pts[v] = start + hi * delta
        return True

    pairs = pairs0
    for _ in range(max_rounds):
        if not len(pairs):
            break
        verts, cnt = np.unique(faces[pairs.ravel()], return_counts=True)
        moved = False
        for v in verts[np.argsort(-cnt, kind="stable")].tolist():
            if not np.isin(v, faces[pairs.ravel()]):
                continue
            if relocate(v, tangential=False):
                moved = True
                # only v's fan changed, and it is clear now
                pairs = pairs[~np.isin(pairs, fans.fan(v)).any(axis=1)]
                if not len(pairs):
                    break
        if not moved:
            break
    if len(pairs):
        pairs = _relax_groups(pts, faces, pairs, find_pairs)
    disp = np.linalg.norm(pts - surface.points, axis=1)
    if disp.max() > max_move:
        far = int(np.argmax(disp))
        raise GeometryError(
            f"{label}: removing the {len(pairs0)} self-intersecting face pairs under or next "
            f"to the cartilage would move the bone by {disp[far]:.1f} mm near "
            f"{np.round(surface.points[far], 1).tolist()} mm (more than {max_move:g} mm: not a "
            "local defect); repair the segmentation there")
    if len(pairs):
        if not resolve:
            where = [_place(pts, faces, c) for c in _clusters(pairs, faces)[:3]]
            raise GeometryError(
                f"{label}: {len(pairs)} self-intersecting face pairs under or next to the "
                f"cartilage remain after local repair (around {where} mm); repair the "
                "segmentation there")
        return _resolve_and_retry(surface, Surface(pts, faces, surface.name), zone, pairs0,
                                  pairs, places, sliver_angle=sliver_angle,
                                  max_move=max_move, max_rounds=max_rounds, label=label)
    slivers, _ = find_slivers()
    tried: set[int] = set()  # vertices a tangential move could not help
    for _ in range(min(max_rounds, 3)):
        if not len(slivers):
            break
        moved = False
        for f in slivers.tolist():
            tri = faces[f]
            ang = triangle_angles(pts, tri[None])[0]
            if ang.min() >= sliver_angle:
                continue
            if ang.max() > 120.0:  # a cap: its obtuse corner
                cands = [int(tri[int(np.argmax(ang))])]
            else:  # a needle: the ends of the edge opposite its smallest angle
                k = int(np.argmin(ang))
                cands = [int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3])]
            for v in cands:
                if v in tried:
                    continue
                if relocate(v, tangential=True):
                    moved = True
                    break
                tried.add(v)
        slivers, _ = find_slivers()
        if not moved:
            break
    slivers, min1 = find_slivers()
    disp = np.linalg.norm(pts - surface.points, axis=1)
    mv = disp > 0
    rep = LocalRepairReport(label, len(check), len(pairs0), 0, len(slivers0), len(slivers),
                            min0, min1, int(mv.sum()), float(disp.max()),
                            float(disp[mv].mean()) if mv.any() else 0.0, places)
    log.info("repair: %s", rep.summary())
    return Surface(pts, faces, surface.name), rep


def _resolve_and_retry(original: Surface, moved: Surface, zone: np.ndarray,
                       pairs0: np.ndarray, pairs: np.ndarray, places: list[list[float]], *,
                       sliver_angle: float, max_move: float, max_rounds: int, label: str
                       ) -> tuple[Surface, LocalRepairReport]:
    """Crossing sheets the moves could not separate: the exact arrangement of ``moved``,
    then :func:`repair_zone` over the faces that lie on the zone (its slivers, the cuts'
    ones included). The report counts from ``original``."""
    from .self_intersections import resolve_self_intersections

    log.info("%s: %d self-intersecting pairs left by the local moves: cutting them",
             label, len(pairs))
    res = resolve_self_intersections(moved, name=label)
    in_zone = np.zeros(original.n_faces, dtype=bool)
    in_zone[zone] = True
    new_zone = np.flatnonzero(in_zone[res.birth])
    fixed, again = repair_zone(res.surface, new_zone, sliver_angle=sliver_angle,
                               max_move=max_move, max_rounds=max_rounds, resolve=False,
                               name=label)
    # kept input vertices: how far they moved in all
    kept = np.flatnonzero(res.vertex_map >= 0)
    disp = np.linalg.norm(fixed.points[res.vertex_map[kept]] - original.points[kept], axis=1)
    mv = disp > 0
    rep = LocalRepairReport(
        label, again.zone_faces, len(pairs0), again.intersections_after,
        again.slivers_before, again.slivers_after, again.min_angle_before,
        again.min_angle_after, int(mv.sum()), float(disp.max(initial=0.0)),
        float(disp[mv].mean()) if mv.any() else 0.0, places,
        faces_replaced=res.report.faces_replaced,
        removed_distance=res.report.removed_distance)
    log.info("repair: %s", rep.summary())
    return Surface(fixed.points, fixed.faces, original.name), rep
