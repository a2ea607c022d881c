"""Self-intersections resolved exactly: the boundary of the solid the surface encloses.

A closed surface whose sheets cross (a thin wall pushed through the wall behind it, folds
larger than a smoothing reaches) is cut along its intersection curves in exact arithmetic
(CGAL, through libigl's ``igl.copyleft.cgal.mesh_boolean``: the arrangement of the
triangles, the winding number of every cell it makes, and the faces between the cells of
winding number > 0 and the others: the surface's union with itself). What lies inside the
bone (the part of a sheet that crossed into it) and what the surface turned inside out (a
dent pushed through the wall behind it encloses a cell of winding number -1) are dropped.
The outer hull (``outer_hull``) would keep the inside-out cells as solid and meet them
along non-manifold edges (four faces), which TetGen cannot take. Every face of the result
lies on a face of the input, so the result is *on* the segmented bone: nothing moves,
pieces are only cut away.

:func:`resolve_self_intersections` then

* gives the result the input's vertex numbering where it can: input vertices first, in
  their input order, then the vertices the cuts made; input faces that the cuts did not
  touch come out with the same vertices in the same order (their coordinates are the input
  doubles, bit for bit: the arrangement converts them to exact numbers and back);
* refuses when a protected face (a cartilage footprint) was cut, dropped or turned over;
* merges the tiny triangles the cuts leave along the intersection curves
  (:func:`cargen_fe.geometry.edit_mesh.collapse_short_edges` on the edges at the new
  vertices, protected faces locked), which moves those vertices by a fraction of the local
  edge length;
* reports the faces replaced and the distance to the input both ways.

The arrangement is a global computation (its cost on real bones: the docs,
explanation/bone-repair) but runs only when intersections are there.

Examples
--------
>>> import numpy as np
>>> from cargen_fe.surface import Surface
>>> p = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.]])
>>> f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
...               [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
>>> two = Surface(np.vstack([p, p + [0.5, 0, 0]]), np.vstack([f, f + 6]))
>>> res = resolve_self_intersections(two)
>>> res.report.pairs_before > 0, res.report.pairs_after, res.surface.is_closed
(True, 0, True)
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..records import Record
from ..surface import Surface
from .edit_mesh import EditMesh, collapse_short_edges
from .intersect import intersecting_pairs
from .triangles import triangle_min_angles

__all__ = ["ResolveReport", "Resolved", "resolve_self_intersections", "exact_rows"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ResolveReport(Record):
    """What :func:`resolve_self_intersections` changed (lengths in mm).

    ``faces_replaced`` input faces are not in the result as they were: ``faces_dropped`` of
    them are gone entirely (inside the bone), the others were cut and survive in pieces.
    ``removed_distance`` is the largest distance of an input vertex from the result (how deep
    the dropped pieces reached), ``removed_mean`` the mean over the input vertices that are
    not in the result; ``moved_distance`` the largest distance of a result vertex from the
    input surface (the merges of the tiny triangles along the cuts).
    """

    name: str
    pairs_before: int
    pairs_after: int
    faces_in: int
    faces_out: int
    faces_replaced: int
    faces_dropped: int
    faces_flipped: int  # kept the other way round (the boundary of an inverted region)
    pieces_dropped: int  # separate pieces of the union left out (not the bone's main piece)
    vertices_new: int  # made by the cuts and still there after the merges
    vertices_dropped: int  # input vertices no longer in the result
    collapses: int
    removed_distance: float
    removed_mean: float
    moved_distance: float
    min_angle: float  # degrees, over the faces the cuts made or the merges changed
    seconds: float

    def summary(self) -> str:
        return (f"{self.name}: arrangement: {self.pairs_before} self-intersecting pairs -> "
                f"{self.pairs_after}; {self.faces_replaced} of {self.faces_in} faces replaced "
                f"({self.faces_dropped} dropped inside, {self.faces_flipped} turned over, "
                f"{self.pieces_dropped} separate pieces left out), "
                f"{self.faces_out} faces; {self.collapses} merges of cut slivers; the "
                f"dropped parts reached {self.removed_distance:.3f} mm into the result (mean "
                f"{self.removed_mean:.3f} mm), kept vertices moved at most "
                f"{self.moved_distance:.3f} mm; min angle of the new faces "
                f"{self.min_angle:.2f} deg; {self.seconds:.2f} s")


@dataclass(frozen=True)
class Resolved:
    """A surface without self-intersections and how it maps to the input.

    Attributes
    ----------
    surface : Surface
        Closed and free of self-intersections.
    protected : (f,) int
        The protected faces' ids in ``surface`` (same order as given, same vertices in the
        same order, coordinates bit for bit).
    vertex_map : (n_in,) int
        Result vertex of each input vertex (-1: dropped).
    face_map : (m_in,) int
        Result face of each input face that is in the result unchanged (-1: cut, dropped or
        turned over).
    birth : (m_out,) int
        The input face each result face lies on.
    report : ResolveReport
    """

    surface: Surface
    protected: np.ndarray
    vertex_map: np.ndarray
    face_map: np.ndarray
    birth: np.ndarray
    report: ResolveReport

    @property
    def changed(self) -> bool:
        return self.report.pairs_before > 0


def exact_rows(reference: np.ndarray, query: np.ndarray) -> np.ndarray:
    """(q,) int: the row of ``reference`` with exactly the coordinates of each ``query`` row
    (bit for bit, -0.0 equal to 0.0), -1 where there is none. ``reference`` rows are unique."""
    ref = np.ascontiguousarray(np.asarray(reference, dtype=np.float64) + 0.0)
    qry = np.ascontiguousarray(np.asarray(query, dtype=np.float64) + 0.0)
    void = np.dtype((np.void, 24))
    keys = np.concatenate([ref.view(void).ravel(), qry.view(void).ravel()])
    _, inv = np.unique(keys, return_inverse=True)
    inv = inv.ravel()
    owner = np.full(int(inv.max()) + 1 if len(inv) else 0, -1, dtype=np.int64)
    owner[inv[:len(ref)]] = np.arange(len(ref))
    return owner[inv[len(ref):]]


def _arrangement(points: np.ndarray, faces: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The boundary of the region of winding number > 0 (the self-union), from the exact
    arrangement: vertices, faces, birth faces, and whether each face is turned over."""
    import igl.copyleft.cgal as cgal

    pts = np.ascontiguousarray(points, dtype=np.float64)
    hv, hf, birth = cgal.mesh_boolean(pts, np.ascontiguousarray(faces, dtype=np.int64),
                                      np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64),
                                      "union")
    hv = np.asarray(hv, dtype=np.float64)
    hf = np.asarray(hf, dtype=np.int64)
    birth = np.asarray(birth, dtype=np.int64).ravel()
    n_out = np.cross(hv[hf[:, 1]] - hv[hf[:, 0]], hv[hf[:, 2]] - hv[hf[:, 0]])
    fb = faces[birth]
    n_in = np.cross(pts[fb[:, 1]] - pts[fb[:, 0]], pts[fb[:, 2]] - pts[fb[:, 0]])
    return hv, hf, birth, np.einsum("ij,ij->i", n_out, n_in) < 0


def _renumber(points: np.ndarray, faces: np.ndarray, hv: np.ndarray, hf: np.ndarray,
              birth: np.ndarray, flip: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrangement in the input's numbering: points, faces, birth, input vertex of each
    point (-1 new), whether each face is its birth face unchanged, and turned over."""
    # exact duplicates merged; the input vertices first, in input order, then new ones
    src = exact_rows(points, hv)
    uniq, first, inv = np.unique(np.ascontiguousarray(hv + 0.0).view(
        np.dtype((np.void, 24))).ravel(), return_index=True, return_inverse=True)
    inv = inv.ravel()
    used = np.zeros(len(uniq), dtype=bool)
    used[inv[hf.ravel()]] = True
    rep_src = src[first]
    is_old = used & (rep_src >= 0)
    is_new = used & (rep_src < 0)
    new_ids = np.flatnonzero(is_new)
    new_ids = new_ids[np.argsort(first[new_ids], kind="stable")]
    old_ids = np.flatnonzero(is_old)
    old_ids = old_ids[np.argsort(rep_src[old_ids], kind="stable")]
    order = np.concatenate([old_ids, new_ids])
    slot = np.full(len(uniq), -1, dtype=np.int64)
    slot[order] = np.arange(len(order))
    pts = hv[first[order]]
    src_of = rep_src[order]
    f = slot[inv[hf]]
    # faces of the input kept as they were: same vertices, same orientation, rotated to the
    # input's order
    in_new = np.full(len(points), -1, dtype=np.int64)
    in_new[src_of[src_of >= 0]] = np.flatnonzero(src_of >= 0)
    want = in_new[faces[birth]]
    kept = np.zeros(len(f), dtype=bool)
    for r in range(3):
        rolled = np.roll(f, -r, axis=1)
        hit = np.all(rolled == want, axis=1) & ~kept
        f[hit] = rolled[hit]
        kept |= hit
    kept &= ~flip
    order_f = np.lexsort((np.arange(len(f)), birth))
    return pts, f[order_f], birth[order_f], src_of, kept[order_f], flip[order_f]


def _main_pieces(points: np.ndarray, faces: np.ndarray, birth: np.ndarray, kept: np.ndarray,
                 flip: np.ndarray, protected: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Keep the largest piece of the union (by faces) and every piece with a protected
    face: a flap cut off a crossing sheet would float free in the volume mesh. Returns the
    faces, births, kept flags, how many kept faces are turned over, and the pieces left."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    n_f = len(faces)
    rows = np.repeat(np.arange(n_f), 3)
    inc = sp.coo_matrix((np.ones(3 * n_f), (rows, faces.ravel())),
                        shape=(n_f, len(points))).tocsr()
    n, lab = connected_components(inc @ inc.T, directed=False)
    if n <= 1:
        return faces, birth, kept, int(flip.sum()), 0
    size = np.bincount(lab, minlength=n)
    keep = np.zeros(n, dtype=bool)
    keep[int(np.argmax(size))] = True
    if len(protected):
        on_prot = np.isin(birth, protected) & kept
        keep[np.unique(lab[on_prot])] = True
    sel = keep[lab]
    return faces[sel], birth[sel], kept[sel], int(flip[sel].sum()), int(n - keep.sum())


def resolve_self_intersections(surface: Surface, protected: np.ndarray | None = None, *,
                               merge_fraction: float = 0.2, sliver_angle: float = 10.0,
                               name: str | None = None) -> Resolved:
    """Cut a closed surface along its self-intersections and keep the solid's boundary.

    Parameters
    ----------
    surface : Surface
        Closed, outward-oriented triangle surface (mm).
    protected : (f,) int, optional
        Faces that must come out bit for bit (the cartilage footprint and a ring around
        it): none of them may intersect another face.
    merge_fraction : float
        Edges at the vertices the cuts made that are shorter than this fraction of the
        median edge length are merged away (0 keeps the arrangement as it is).
    sliver_angle : float
        Merges that leave a triangle with a smaller angle (degrees) than before are taken
        only when they do not make the worst angle worse.
    name : str, optional
        Used in messages (defaults to ``surface.name``).

    Returns
    -------
    Resolved
        ``surface`` itself with identity maps when it has no self-intersections.

    Raises
    ------
    GeometryError
        When a protected face intersects another face, or the union cuts, drops or
        turns over a protected face (it lies inside the bone).
    """
    label = name or surface.name
    t0 = time.perf_counter()
    pts0, f0 = surface.points, surface.faces
    prot = (np.zeros(0, dtype=np.int64) if protected is None
            else np.asarray(protected, dtype=np.int64).ravel())
    pairs = intersecting_pairs(pts0, f0, exclude_shared=False)
    ident_v = np.arange(surface.n_points)
    ident_f = np.arange(surface.n_faces)
    if not len(pairs):
        rep = ResolveReport(label, 0, 0, surface.n_faces, surface.n_faces, faces_replaced=0,
                            faces_dropped=0, faces_flipped=0, pieces_dropped=0,
                            vertices_new=0, vertices_dropped=0, collapses=0,
                            removed_distance=0.0, removed_mean=0.0, moved_distance=0.0,
                            min_angle=180.0, seconds=time.perf_counter() - t0)
        return Resolved(surface, prot.copy(), ident_v, ident_f, ident_f.copy(), rep)
    is_prot = np.zeros(surface.n_faces, dtype=bool)
    is_prot[prot] = True
    if is_prot[pairs].any():
        k = int(is_prot[pairs].any(axis=1).sum())
        raise GeometryError(f"{label}: {k} self-intersecting face pairs involve protected "
                            "faces; they cannot be cut")
    hv, hf, birth, flip = _arrangement(pts0, f0)
    pts, faces, birth, src, kept, flip = _renumber(pts0, f0, hv, hf, birth, flip)
    faces, birth, kept, flip_kept, pieces = _main_pieces(pts, faces, birth, kept, flip,
                                                         prot)
    face_map = np.full(surface.n_faces, -1, dtype=np.int64)
    face_map[birth[kept]] = np.flatnonzero(kept)
    lost = prot[face_map[prot] < 0]
    if len(lost):
        raise GeometryError(f"{label}: the union of the self-intersecting surface with "
                            f"itself cuts, drops or turns over {len(lost)} protected faces (first "
                            f"{lost[:3].tolist()}); they lie inside the bone")
    # merge the slivers the cuts left: edges at new vertices, protected faces locked
    m = EditMesh(pts, faces, face_map[prot])
    n_old = int((src >= 0).sum())
    new_vertex = np.zeros(len(pts), dtype=bool)
    new_vertex[n_old:] = True
    lengths = np.linalg.norm(pts0[f0[:, [1, 2, 0]]] - pts0[f0], axis=2)
    min_len = merge_fraction * float(np.median(lengths)) if merge_fraction > 0 else 0.0
    if min_len > 0:
        collapse_short_edges(m, min_len, sliver_angle, only=new_vertex)
    out, vmap_m, fmap_m = m.compact(label)
    root = m.roots()
    vertex_map = np.full(surface.n_points, -1, dtype=np.int64)
    old_slots = np.flatnonzero(src >= 0)
    vertex_map[src[old_slots]] = vmap_m[root[old_slots]]
    alive_birth = birth[m.alive]
    changed_f = np.zeros(len(m.f), dtype=bool)
    changed_f[:len(kept)] = ~kept
    changed_f |= np.any(m.touched[m.f], axis=1)
    face_map_out = np.full(surface.n_faces, -1, dtype=np.int64)
    ok = (face_map >= 0) & (fmap_m[np.maximum(face_map, 0)] >= 0)
    untouched = ok.copy()
    untouched[ok] = ~changed_f[face_map[ok]]
    face_map_out[untouched] = fmap_m[face_map[untouched]]
    pairs_after = intersecting_pairs(out.points, out.faces, exclude_shared=False)
    # distances to the input: what was dropped, and how far the merges moved vertices
    import igl

    gone = np.flatnonzero(vertex_map < 0)
    if len(gone):
        d2, _, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(pts0[gone]),
                                                   out.points, out.faces)
        d_gone = np.sqrt(np.maximum(d2, 0.0))
    else:
        d_gone = np.zeros(0)
    moved = vmap_m[np.flatnonzero(m.touched & (vmap_m >= 0))]
    if len(moved):
        d2, _, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(out.points[moved]),
                                                   pts0, f0)
        d_moved = float(np.sqrt(np.maximum(d2, 0.0)).max())
    else:
        d_moved = 0.0
    new_faces = np.flatnonzero(changed_f[m.alive])
    min_new = (float(triangle_min_angles(out.points, out.faces[new_faces]).min())
               if len(new_faces) else 180.0)
    rep = ResolveReport(
        name=label, pairs_before=len(pairs), pairs_after=len(pairs_after),
        faces_in=surface.n_faces, faces_out=out.n_faces,
        faces_replaced=int(surface.n_faces - (face_map_out >= 0).sum()),
        faces_dropped=int(surface.n_faces - len(np.unique(alive_birth))),
        faces_flipped=int(flip_kept), pieces_dropped=pieces,
        vertices_new=int((vmap_m[n_old:] >= 0).sum()),
        vertices_dropped=len(gone), collapses=m.n_collapses,
        removed_distance=float(d_gone.max(initial=0.0)),
        removed_mean=float(d_gone.mean()) if len(d_gone) else 0.0,
        moved_distance=d_moved, min_angle=min_new, seconds=time.perf_counter() - t0)
    log.info("%s", rep.summary())
    return Resolved(out, fmap_m[face_map[prot]], vertex_map, face_map_out, alive_birth, rep)
