"""Mesh cleaning: turn a raw triangle soup into a closed, manifold, outward surface.

Steps (each counted in :class:`CleanReport`): merge duplicate vertices, drop degenerate and
duplicate faces, keep the largest connected piece, fill small holes, orient faces
consistently outward, and flip the edges of cap-shaped sliver triangles. The result
is *the* bone from then on: cartilage is built on it and it is what gets written out.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import InputError
from .geometry.triangles import corner_normals, triangle_angles
from .records import Record
from .surface import Surface
from .topology import (
    boundary_half_edges,
    drop_unused,
    half_edges,
    unique_edges,
    unique_triangles,
)

__all__ = ["CleanReport", "clean_surface"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CleanReport(Record):
    """What :func:`clean_surface` changed (counts)."""

    name: str
    points_in: int
    faces_in: int
    merged_vertices: int = 0
    degenerate_faces: int = 0
    duplicate_faces: int = 0
    unreferenced_vertices: int = 0
    dropped_pieces: int = 0
    dropped_piece_faces: int = 0
    filled_holes: int = 0
    flipped_orientation: bool = False
    flipped_edges: int = 0
    min_angle_before: float = float("nan")
    min_angle_after: float = float("nan")
    points_out: int = 0
    faces_out: int = 0
    notes: tuple[str, ...] = field(default_factory=tuple)

    def with_note(self, note: str) -> CleanReport:
        return replace(self, notes=(*self.notes, note))


def _merge_close(points: np.ndarray, faces: np.ndarray, tol: float) -> tuple[np.ndarray,
                                                                             np.ndarray, int]:
    """Merge vertices closer than ``tol``; representative = mean of its cluster."""
    n = len(points)
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    if len(pairs) == 0:
        return points, faces, 0
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    ncomp, label = connected_components(g, directed=False)
    counts = np.bincount(label, minlength=ncomp)
    new_pts = np.zeros((ncomp, 3))
    np.add.at(new_pts, label, points)
    new_pts /= counts[:, None]
    # keep exact coordinates for singletons
    single = counts[label] == 1
    new_pts[label[single]] = points[single]
    return new_pts, label[faces], n - ncomp


def _drop_bad_faces(faces: np.ndarray) -> tuple[np.ndarray, int, int]:
    f = faces
    ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    n_degen = int(np.count_nonzero(~ok))
    f = f[ok]
    first, _ = unique_triangles(f, int(f.max()) + 1 if len(f) else 1)
    n_dup = len(f) - len(first)
    return f[np.sort(first)], n_degen, n_dup


def _compact(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """The used points and the faces on them, and how many points were dropped."""
    kept, faces, _ = drop_unused(points, faces)
    return kept, faces, len(points) - len(kept)


def _boundary_loops(faces: np.ndarray) -> list[np.ndarray]:
    """Ordered vertex loops of the boundary (directed so the fill keeps orientation)."""
    bnd = boundary_half_edges(faces, int(faces.max()) + 1)
    if len(bnd) == 0:
        return []
    nxt: dict[int, list[int]] = {}
    for a, b in bnd:  # boundary edges only: small
        nxt.setdefault(int(a), []).append(int(b))
    loops = []
    seen: set[int] = set()
    for start in list(nxt):
        if start in seen:
            continue
        loop = [start]
        seen.add(start)
        cur = start
        while True:
            cands = nxt.get(cur, [])
            if not cands:
                break
            cur = cands.pop()
            if cur == start:
                break
            if cur in seen:
                break
            seen.add(cur)
            loop.append(cur)
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def _fill_holes(points: np.ndarray, faces: np.ndarray, name: str,
                max_perimeter: float) -> tuple[np.ndarray, np.ndarray, int]:
    loops = _boundary_loops(faces)
    if not loops:
        return points, faces, 0
    new_pts = [points]
    new_faces = [faces]
    n = len(points)
    for loop in loops:
        p = points[loop]
        per = float(np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1).sum())
        if per > max_perimeter or len(loop) < 3:
            raise InputError(
                f"{name}: the surface is open: a hole with {len(loop)} boundary edges and "
                f"perimeter {per:.1f} mm (at {np.round(p.mean(axis=0), 1).tolist()}); holes up "
                f"to {max_perimeter:g} mm are filled automatically, close larger ones first")
        c = p.mean(axis=0)
        # boundary half-edges run a->b inside the mesh; the fill runs b->a
        ring = np.c_[np.roll(loop, -1), loop, np.full(len(loop), n)]
        new_pts.append(c[None])
        new_faces.append(ring)
        n += 1
    log.warning("%s: filled %d hole(s) in the surface", name, len(loops))
    return np.vstack(new_pts), np.vstack(new_faces), len(loops)


def _flip_caps(points: np.ndarray, faces: np.ndarray, ang: np.ndarray, max_angle: float = 150.0,
               rounds: int = 8) -> tuple[np.ndarray, int]:
    """Flip the edge opposite a cap's obtuse angle when that raises the pair's min angle.

    ``ang`` (m, 3) are the faces' angles; it is updated in place.
    """
    total = 0
    f = faces.copy()
    m = len(f)
    n = len(points)

    for _ in range(rounds):
        cap = np.flatnonzero(ang.max(axis=1) > max_angle)
        if len(cap) == 0:
            break
        uniq, inv, cnt = unique_edges(f, n)
        # half-edge k*m+i is edge (f[i,k], f[i,k+1]); the angle opposite it is at corner k+2
        corner = ang[cap].argmax(axis=1)
        he_idx = ((corner + 1) % 3) * m + cap  # edge opposite the obtuse corner
        order = np.argsort(inv, kind="stable")
        starts = np.searchsorted(inv[order], np.arange(len(uniq)))
        eid = inv[he_idx]
        good = cnt[eid] == 2
        he_idx, eid = he_idx[good], eid[good]
        h0 = order[starts[eid]]
        h1 = order[starts[eid] + 1]
        twin = np.where(h0 == he_idx, h1, h0)
        f1, f2 = he_idx % m, twin % m
        k1, k2 = he_idx // m, twin // m
        a = f[f1, k1]
        b = f[f1, (k1 + 1) % 3]
        c = f[f1, (k1 + 2) % 3]
        d = f[f2, (k2 + 2) % 3]
        ukeys = uniq[:, 0] * n + uniq[:, 1]
        nk = np.minimum(c, d) * n + np.maximum(c, d)
        pos = np.clip(np.searchsorted(ukeys, nk), 0, len(ukeys) - 1)
        exists = ukeys[pos] == nk  # the new edge c-d must not exist already
        t_new1 = np.c_[a, d, c]
        t_new2 = np.c_[d, b, c]
        a1, a2 = triangle_angles(points, t_new1), triangle_angles(points, t_new2)
        old_min = np.minimum(ang[f1].min(axis=1), ang[f2].min(axis=1))
        new_min = np.minimum(a1.min(axis=1), a2.min(axis=1))
        # flips must not fold the surface
        n_old = corner_normals(points[f[f1]]) + corner_normals(points[f[f2]])
        ok_orient = (np.einsum("ij,ij->i", corner_normals(points[t_new1]), n_old) > 0) & (
            np.einsum("ij,ij->i", corner_normals(points[t_new2]), n_old) > 0)
        ok = (~exists) & (new_min > old_min + 1e-9) & ok_orient & (c != d)
        idx = np.flatnonzero(ok)
        # an independent set: each face in at most one flip (worst first; caps are few)
        used = np.zeros(m, dtype=bool)
        chosen = []
        for i in idx[np.argsort(old_min[idx])]:
            if used[f1[i]] or used[f2[i]]:
                continue
            used[f1[i]] = used[f2[i]] = True
            chosen.append(i)
        if not chosen:
            break
        ch = np.array(chosen)
        f[f1[ch]] = t_new1[ch]
        f[f2[ch]] = t_new2[ch]
        ang[f1[ch]] = a1[ch]
        ang[f2[ch]] = a2[ch]
        total += len(ch)
    return f, total


def _orient(points: np.ndarray, faces: np.ndarray, name: str) -> tuple[np.ndarray, bool]:
    import igl

    he = half_edges(faces)
    n = np.int64(len(points))
    consistent = len(np.unique(he[:, 0] * n + he[:, 1])) == len(he)
    ff = faces if consistent else igl.bfs_orient(faces)[0]
    vol = np.einsum("ij,ij->i", points[ff[:, 0]],
                    np.cross(points[ff[:, 1]], points[ff[:, 2]])).sum() / 6.0
    flipped = not np.array_equal(ff, faces)
    if vol < 0:
        ff = ff[:, ::-1].copy()
        flipped = True
    return ff, flipped


def _largest_piece(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, int, int]:
    n = len(points)
    e = half_edges(faces)
    g = sp.coo_matrix((np.ones(len(e), dtype=np.int8), (e[:, 0], e[:, 1])), shape=(n, n))
    ncomp, vlab = connected_components(g, directed=False)
    if ncomp == 1:
        return faces, 0, 0
    lab = vlab[faces[:, 0]]
    area = 0.5 * np.linalg.norm(corner_normals(points[faces]), axis=1)
    comp_area = np.bincount(lab, weights=area, minlength=ncomp)
    keep = int(np.argmax(comp_area))
    mask = lab == keep
    dropped = len(np.unique(lab)) - 1
    return faces[mask], dropped, int(np.count_nonzero(~mask))


def clean_surface(points: np.ndarray, faces: np.ndarray, name: str = "surface", *,
                  merge_tol: float | None = None, repair_slivers: bool = True,
                  max_hole_perimeter: float = 200.0,
                  ) -> tuple[Surface, CleanReport]:
    """Clean a triangle surface.

    Parameters
    ----------
    points : (n, 3) float
        Vertex coordinates in mm.
    faces : (m, 3) int
        Triangles.
    name : str
        Label for messages (the file name).
    merge_tol : float, optional
        Vertices closer than this are merged (mm). Default: 1e-6 x the bounding-box diagonal.
    repair_slivers : bool
        Flip the edge opposite each angle above 150 degrees ("caps") when that improves the
        pair's smallest angle. No vertex moves. (Needle triangles with a very short edge are
        left to the meshing stage's repair, which may move bone vertices away from the
        cartilage footprint.)
    max_hole_perimeter : float
        Holes up to this perimeter (mm) are closed with a fan; larger ones are an error.

    Returns
    -------
    surface : Surface
    report : CleanReport

    Raises
    ------
    InputError
        Non-manifold edges, large holes, or nothing left after cleaning.
    """
    points = np.asarray(points, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"{name}: vertices must be (n, 3) coordinates, got shape "
                         f"{points.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(f"{name}: faces must be (m, 3) triangles, got shape {faces.shape}")
    if faces.size and (faces.min() < 0 or faces.max() >= len(points)):
        raise InputError(f"{name}: faces reference vertex {int(faces.max())} but there are "
                         f"{len(points)} vertices")
    rep: dict = dict(name=name, points_in=len(points), faces_in=len(faces))
    if len(faces) == 0:
        raise InputError(f"{name}: the mesh has no faces")
    if not np.all(np.isfinite(points)):
        raise InputError(f"{name}: NaN or infinite vertex coordinates")
    diag = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    tol = merge_tol if merge_tol is not None else 1e-6 * max(diag, 1e-12)
    pts, f, merged = _merge_close(points, faces, tol)
    f, degen, dup = _drop_bad_faces(f)
    pts, f, unref = _compact(pts, f)
    if len(f) == 0:
        raise InputError(f"{name}: no valid faces remain after removing degenerate ones")
    ang = triangle_angles(pts, f)
    ang_before = ang.min()
    # non-manifold edges
    _, _, cnt = unique_edges(f, len(pts))
    nonman = int(np.count_nonzero(cnt > 2))
    if nonman:
        raise InputError(f"{name}: {nonman} non-manifold edges (shared by more than two faces); "
                         "repair the segmentation surface (e.g. remesh it) first")
    f, dropped, dropped_faces = _largest_piece(pts, f)
    if dropped:
        log.warning("%s: kept the largest connected piece, dropped %d small piece(s) with %d "
                    "faces", name, dropped, dropped_faces)
    pts, f, unref2 = _compact(pts, f)
    pts, f, holes = _fill_holes(pts, f, name, max_hole_perimeter)
    f, flipped = _orient(pts, f, name)
    nflip = 0
    if repair_slivers:
        if len(f) != len(ang) or flipped:  # pieces dropped, holes filled or faces reversed
            ang = triangle_angles(pts, f)
        f, nflip = _flip_caps(pts, f, ang)
    surf = Surface(pts, f, name)
    if not surf.is_closed:
        raise InputError(f"{name}: the surface is not closed after cleaning "
                         f"({len(surf.boundary_edges)} open edges)")
    ang_after = ang.min() if repair_slivers and len(ang) == surf.n_faces else (
        triangle_angles(surf.points, surf.faces).min())
    report = CleanReport(**rep, merged_vertices=merged, degenerate_faces=degen,
                         duplicate_faces=dup, unreferenced_vertices=unref + unref2,
                         dropped_pieces=dropped, dropped_piece_faces=dropped_faces,
                         filled_holes=holes, flipped_orientation=flipped,
                         flipped_edges=nflip,
                         min_angle_before=float(ang_before), min_angle_after=float(ang_after),
                         points_out=surf.n_points, faces_out=surf.n_faces)
    return surf, report
