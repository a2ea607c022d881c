"""A smooth rim for a face region: the surface cut along a smoothed curve near the region's
staircase rim, and measures of how smooth a rim is.

A region made of whole triangles ends on a staircase of triangle edges. :func:`smooth_rim_cut`
replaces it by a smooth curve on the same surface:

1. **Field.** The signed distance to the staircase (straight distance to the sampled rim,
   positive inside) on the vertices within a band around it.
2. **Smoothing.** Heat flow of that field over the band (cotangent Laplacian with positive
   weights, lumped areas, implicit steps; the band's outer vertices fixed): a Gaussian of
   width ``smoothing`` mm along the surface. The staircase's steps, a triangle long, die out;
   the rim's course over many triangles stays.
3. **Level.** Near each rim loop the cut is the level set of the smoothed field that keeps
   the area the region had there (bisection on the exact area above a level of a linear
   field), so the footprint keeps its size and a hole in it (the fovea's) its own size.
4. **Cut** (:func:`~cargen_fe.geometry.level_cut.level_cut`): the surface's triangles are
   split along that level set, with vertices close to it moved onto it, so the new rim is a
   chain of the cut surface's edges and no sliver is made. The surface stays closed,
   manifold and conforming; its vertices lie on the input surface.

A hole of the region smaller than the smoothing (what is left of a pinch made manifold)
may have no smooth rim of its own: when the cut region has a sliver (an angle below
:data:`PINHOLE_ANGLE`), such holes are filled (:func:`fill_pinholes`) and the region is cut
again.

The cut region may touch itself where two parts of the rim came close; it is then made
manifold again (:func:`~cargen_fe.geometry.regions.manifold_region`) and its largest
component kept.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree

from ..errors import GeometryError
from ..records import Record
from ..surface import Surface
from .blend import positive_laplacian
from .level_cut import LevelCut, level_cut
from .regions import (
    largest_component,
    manifold_region,
    region_edge_counts,
    region_vertices,
    rim_samples,
)
from .sizing import local_edge_length
from .triangles import triangle_min_angles

__all__ = ["RimCut", "RimSmoothness", "smooth_rim_cut", "fill_pinholes", "rim_field",
           "smooth_field", "area_above", "level_for_area", "rim_smoothness", "map_faces",
           "PINHOLE_ANGLE"]

#: Implicit heat steps of the smoothing (more steps: closer to a Gaussian).
HEAT_STEPS = 4
#: Turning angle (degrees) beyond which a re-entrant rim vertex counts as sharp.
SHARP = 45.0
#: A cut region with a triangle angle below this (degrees) is cut again with its pinholes
#: filled.
PINHOLE_ANGLE = 5.0
#: The smoothing is never narrower than this many local edge lengths: a staircase's steps
#: are a triangle long, so a Gaussian narrower than that leaves them.
EDGE_FACTOR = 1.5


@dataclass(frozen=True)
class RimSmoothness(Record):
    """How smooth a region's rim is (angles in degrees, lengths in mm).

    The turning angle at a rim vertex is the angle between the rim edges before and after
    it, seen along the surface normal: positive where the rim turns toward the region (a
    convex corner), negative where it turns away (a re-entrant corner), 0 on a straight rim.

    Attributes
    ----------
    loops, vertices : int
        Rim loops and rim vertices.
    length : float
        Total rim length.
    turning_p95, turning_max : float
        95th percentile and largest absolute turning angle.
    zigzag_per_cm : float
        The turning that cancels out, per 10 mm of rim: the sum of the absolute turning
        angles less, for each loop, the absolute sum of its turning angles. 0 for a rim
        that turns one way only (a circle); a staircase of triangle edges turns back and
        forth at every vertex (several hundred degrees per cm).
    reentrant : int
        Rim vertices that turn away from the region by more than :data:`SHARP` degrees
        (sharp re-entrant corners, where the cartilage would meet the bone at a knife edge).
    edge_min : float
        Shortest rim edge.
    """

    loops: int
    vertices: int
    length: float
    turning_p95: float
    turning_max: float
    zigzag_per_cm: float
    reentrant: int
    edge_min: float


@dataclass(frozen=True, eq=False)
class RimCut:
    """A surface cut along the smooth rim of a region (see :func:`smooth_rim_cut`).

    Attributes
    ----------
    surface : Surface
        The cut surface: the input's vertices (a few moved along an edge onto the rim),
        then the vertices made on the rim.
    region : (m2,) bool
        The region on the cut surface: the faces inside the smooth rim.
    parent : (m2,) int
        The input face each face of the cut surface lies in.
    levels : (k,) float
        The level of the smoothed field cut near each rim loop (mm).
    area_before, area_after : float
        Area of the input region and of the new one (mm^2).
    moved : (k,) int
        Input vertices moved onto the rim, and ``max_move`` the farthest move (mm).
    info : dict
        Counts and times for the record.
    """

    surface: Surface
    region: np.ndarray
    parent: np.ndarray
    levels: np.ndarray
    area_before: float
    area_after: float
    moved: np.ndarray
    max_move: float
    info: dict = field(default_factory=dict)

    def map_region(self, mask: np.ndarray) -> np.ndarray:
        """(m2,) bool: a face mask of the input surface on the cut one, within the region."""
        return map_faces(mask, self.parent) & self.region


def map_faces(mask: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """(m2,) bool: faces whose parent face is in ``mask`` ((m,) bool)."""
    return np.asarray(mask, dtype=bool)[parent]


# ----------------------------------------------------------------------------- the field
def rim_field(surface: Surface, mask: np.ndarray, band: float
              ) -> tuple[np.ndarray, np.ndarray, int]:
    """Signed distance to the region's rim and the nearest rim loop.

    Returns
    -------
    phi : (n,) float
        Distance (mm) to the rim, positive inside, capped at ``band`` (``-band`` and
        ``band`` beyond it).
    loop : (n,) int
        The rim loop nearest to each vertex (-1 farther than ``band``).
    loops : int
        Number of rim loops.
    """
    verts = region_vertices(surface, mask)
    inside = np.full(surface.n_points, -1.0)
    inside[verts] = 1.0
    samples, edge, rim = rim_samples(surface, mask, min(0.1, band / 30.0))
    inside[rim.ravel()] = 0.0
    loops, of_edge = _loop_labels(surface.n_points, rim)
    d, loop = _nearest(samples, of_edge[edge], surface.points, band)
    return inside * d, loop, loops


def _loop_labels(n: int, rim: np.ndarray) -> tuple[int, np.ndarray]:
    """Number of rim loops and the loop of each rim edge ((r,) int)."""
    g = sp.coo_matrix((np.ones(len(rim)), (rim[:, 0], rim[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    loops, of_edge = np.unique(lab[rim[:, 0]], return_inverse=True)
    return len(loops), of_edge.ravel()


def _nearest(samples: np.ndarray, label: np.ndarray, query: np.ndarray, band: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Distance to the nearest sample (capped at ``band``) and its label (-1 beyond)."""
    d, j = cKDTree(samples).query(query, distance_upper_bound=band)
    far = ~np.isfinite(d)
    return np.where(far, band, d), np.where(far, -1, label[np.minimum(j, len(label) - 1)])


def smooth_field(surface: Surface, phi: np.ndarray, free: np.ndarray,
                 sigma: float | np.ndarray, steps: int = HEAT_STEPS) -> np.ndarray:
    """Heat flow of a vertex field over some vertices, the others held fixed.

    Implicit steps ``(M + L_tau) x = M x_prev``: ``M`` the lumped vertex areas, ``L_tau``
    the cotangent Laplacian (weights kept positive) with each edge's weight times
    ``tau = sigma^2 / (2 steps)`` at the edge, so the flow spreads like a Gaussian of width
    ``sigma`` (mm) along the surface.

    Parameters
    ----------
    surface : Surface
    phi : (n,) float
    free : (n,) bool
        Vertices that change.
    sigma : float or (n,) float
        Width of the Gaussian (mm), one for all or one per vertex.
    steps : int

    Returns
    -------
    (n,) float
    """
    out = np.asarray(phi, dtype=np.float64).copy()
    fi = np.flatnonzero(free)
    sig = np.broadcast_to(np.asarray(sigma, dtype=np.float64), (surface.n_points,))
    if not len(fi) or not np.any(sig[fi] > 0):
        return out
    near = np.flatnonzero(free[surface.faces].any(axis=1))
    sub, vid = surface.submesh(near)
    local = np.full(surface.n_points, -1, dtype=np.int64)
    local[vid] = np.arange(len(vid))
    w = positive_laplacian(sub.points, sub.faces).tocoo()
    tau = sig[vid] ** 2 / (2.0 * steps)
    off = w.row != w.col
    r, c = w.row[off], w.col[off]
    val = w.data[off] * 0.5 * (tau[r] + tau[c])
    n = len(vid)
    lap = sp.coo_matrix((val, (r, c)), shape=(n, n)).tocsr()
    lap = (lap - sp.diags(np.asarray(lap.sum(axis=1)).ravel())).tocsr()
    mass = sub.vertex_areas
    lf = local[fi]
    fixed = np.setdiff1d(np.arange(n), lf)
    a = (sp.diags(mass[lf]) + lap[lf][:, lf]).tocsc()
    coupling = lap[lf][:, fixed]
    x_fixed = out[vid[fixed]]
    x = out[fi]
    lu = splu(a)
    for _ in range(steps):
        x = lu.solve(mass[lf] * x - coupling @ x_fixed)
    out[fi] = x
    return out


# ----------------------------------------------------------------------------- the level
def area_above(surface: Surface, phi: np.ndarray, level: float,
               faces: np.ndarray | None = None) -> float:
    """Area (mm^2) where the linear interpolation of ``phi`` exceeds ``level``, exactly.

    Parameters
    ----------
    surface : Surface
    phi : (n,) float
    level : float
    faces : (k,) int, optional
        Only these faces.
    """
    f = surface.faces if faces is None else surface.faces[faces]
    area = surface.face_areas if faces is None else surface.face_areas[faces]
    v = phi[f] - level
    above = v > 0
    na = above.sum(axis=1)
    frac = na.astype(np.float64) / 3.0
    frac[na == 3] = 1.0
    frac[na == 0] = 0.0
    for k_in, sign in ((1, 1.0), (2, -1.0)):
        # the lone corner (above for one, below for two) cuts a similar corner triangle
        sel = np.flatnonzero(na == k_in)
        if not len(sel):
            continue
        vs = v[sel] * sign
        j = np.argmax(vs > 0, axis=1)
        r = np.arange(len(sel))
        vj = vs[r, j]
        o1, o2 = vs[r, (j + 1) % 3], vs[r, (j + 2) % 3]
        corner = (vj / (vj - o1)) * (vj / (vj - o2))
        frac[sel] = corner if k_in == 1 else 1.0 - corner
    return float((frac * area).sum())


def level_for_area(surface: Surface, phi: np.ndarray, target: float, lo: float, hi: float,
                   faces: np.ndarray | None = None, tol: float = 1e-4) -> float:
    """The level in ``[lo, hi]`` above which ``phi`` covers ``target`` mm^2 (bisection; the
    area falls as the level rises). Clamped to the interval's ends."""
    if area_above(surface, phi, lo, faces) <= target:
        return lo
    if area_above(surface, phi, hi, faces) >= target:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if area_above(surface, phi, mid, faces) > target:
            lo = mid
        else:
            hi = mid
        if hi - lo < tol:
            break
    return 0.5 * (lo + hi)


# ----------------------------------------------------------------------------- the cut
def fill_pinholes(surface: Surface, mask: np.ndarray, sigma: np.ndarray
                  ) -> tuple[np.ndarray, int]:
    """The region with its holes narrower than the smoothing filled.

    A hole whose area is below that of a disc ``sigma`` across (``sigma`` the largest
    smoothing width at its vertices) has no smooth rim of its own: smoothed, its level set
    shrinks to a loop of slivers. A hole a few smoothing widths across (an anatomical one)
    is kept.

    Parameters
    ----------
    surface : Surface
    mask : (m,) bool
        The region.
    sigma : (n,) float
        The smoothing width at each vertex (mm).

    Returns
    -------
    mask : (m,) bool
    filled : int
        Holes filled.
    """
    rest = np.flatnonzero(~mask)
    if not len(rest):
        return mask, 0
    ncomp, lab = connected_components(surface.face_adjacency[rest][:, rest], directed=False)
    if ncomp == 1:
        return mask, 0
    area = np.bincount(lab, weights=surface.face_areas[rest], minlength=ncomp)
    width = np.zeros(ncomp)
    np.maximum.at(width, lab, sigma[surface.faces[rest]].max(axis=1))
    small = area < 0.25 * np.pi * width ** 2
    small[int(np.argmax(area))] = False  # the outside
    if not small.any():
        return mask, 0
    out = mask.copy()
    out[rest[small[lab]]] = True
    return out, int(small.sum())


def smooth_rim_cut(surface: Surface, mask: np.ndarray, smoothing: float = 2.0, *,
                   snap: float = 0.4, keep_area: bool = True, manifold_mode: str = "auto",
                   pinholes: bool = True) -> RimCut:
    """Cut ``surface`` along a smooth curve that follows the rim of a region.

    Parameters
    ----------
    surface : Surface
        Closed, edge-manifold (mm).
    mask : (m,) bool
        The region; it should be manifold (:func:`~.regions.manifold_region`).
    smoothing : float
        Width (mm along the surface) of the Gaussian that smooths the rim; where the
        surface's edges are longer it is :data:`EDGE_FACTOR` edge lengths, so that the
        staircase's steps vanish on a coarse mesh too.
    snap : float
        See :func:`~.level_cut.level_cut`.
    keep_area : bool
        Near each rim loop, cut the level set that keeps the region's area there (default),
        else the zero level.
    manifold_mode : str
        How a cut region that touches itself is made manifold (see
        :func:`~.regions.manifold_region`).
    pinholes : bool
        When the cut region has a triangle with an angle below :data:`PINHOLE_ANGLE`,
        fill the region's holes smaller than the smoothing (:func:`fill_pinholes`; how
        many in ``info["pinholes_filled"]``) and cut again.

    Returns
    -------
    RimCut

    Raises
    ------
    GeometryError
        An empty region, or nothing of it left inside the smooth rim.

    Examples
    --------
    >>> import numpy as np
    >>> from cargen_fe.phantom import hip_phantom
    >>> s = hip_phantom(2.0).head
    >>> region = s.face_centroids[:, 0] > 8.0
    >>> cut = smooth_rim_cut(s, region, 3.0)
    >>> cut.surface.is_closed, abs(cut.area_after / cut.area_before - 1) < 0.01
    (True, True)
    >>> rim_smoothness(cut.surface, cut.region).turning_p95 < rim_smoothness(
    ...     s, region).turning_p95
    True
    """
    t0 = time.perf_counter()
    mask = np.asarray(mask, dtype=bool)
    _check_region(surface, mask)
    if not mask.any():
        raise GeometryError(f"{surface.name}: smooth rim of an empty region")
    area0 = float(surface.face_areas[mask].sum())
    rim = surface.edges[region_edge_counts(surface, mask) == 1]
    if not len(rim):  # a closed region has no rim to smooth
        return RimCut(surface, mask.copy(), np.arange(surface.n_faces), np.zeros(0), area0, area0,
                      np.zeros(0, np.int64), 0.0, {"seconds": time.perf_counter() - t0})
    h = float(np.linalg.norm(surface.points[rim[:, 0]] - surface.points[rim[:, 1]],
                             axis=1).max())
    sigma = np.maximum(smoothing, EDGE_FACTOR * local_edge_length(surface))
    band = 3.0 * float(sigma[np.unique(rim)].max()) + 2.0 * h
    phi0, loop, loops = rim_field(surface, mask, band)
    free = np.abs(phi0) < band - h
    phi = smooth_field(surface, phi0, free, sigma)
    levels = np.zeros(loops)
    if keep_area:  # each loop keeps the area near it: a hole stays a hole of its size
        near = np.flatnonzero(free[surface.faces].any(axis=1))
        samples, edge, rim_e = rim_samples(surface, mask, min(0.1, band / 30.0))
        _, of_edge = _loop_labels(surface.n_points, rim_e)
        _, face_loop = _nearest(samples, of_edge[edge], surface.face_centroids[near], band)
        area = surface.face_areas
        for k in range(loops):  # a few loops
            fk = near[face_loop == k]
            levels[k] = level_for_area(surface, phi, float(area[fk][mask[fk]].sum()),
                                       h - band, band - h, faces=fk)
    shift = np.where(loop >= 0, levels[np.maximum(loop, 0)], 0.0)
    t1 = time.perf_counter()
    cut: LevelCut = level_cut(surface, phi - shift, snap=snap)
    region = cut.inside.copy()
    t2 = time.perf_counter()
    region = manifold_region(cut.surface, largest_component(cut.surface, region),
                             mode=manifold_mode)
    if not region.any():
        raise GeometryError(f"{surface.name}: nothing of the region is left inside its "
                            f"smooth rim (smoothing = {smoothing} mm)")
    s = cut.surface
    info = {"smoothing": float(smoothing), "band": band, "levels": levels.tolist(),
            "free_vertices": int(len(np.flatnonzero(free))),
            "added_vertices": cut.added_vertices, "moved_vertices": int(len(cut.moved)),
            "faces_before": surface.n_faces, "faces_after": s.n_faces,
            "changed_by_manifold": int(np.count_nonzero(region != cut.inside)),
            "seconds": {"field": t1 - t0, "cut": t2 - t1,
                        "manifold": time.perf_counter() - t2}}
    if pinholes and triangle_min_angles(s.points, s.faces[region]).min() < PINHOLE_ANGLE:
        filled, n = fill_pinholes(surface, mask, sigma)
        if n:  # the slivers may be the rim of a pinhole: cut again without them
            again = smooth_rim_cut(surface, filled, smoothing, snap=snap, keep_area=keep_area,
                                   manifold_mode=manifold_mode, pinholes=False)
            again.info["pinholes_filled"] = n
            return again
    return RimCut(s, region, cut.parent, levels, area0,
                  float(s.face_areas[region].sum()), cut.moved,
                  float(cut.displacement.max(initial=0.0)), info)


# ----------------------------------------------------------------------------- measures
def _rim_loops(surface: Surface, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directed rim edges (region on the left) and the next edge of each along its loop."""
    f = surface.faces[mask]
    he = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    n = np.int64(surface.n_points)
    key = np.minimum(he[:, 0], he[:, 1]) * n + np.maximum(he[:, 0], he[:, 1])
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    rim = he[cnt[inv.ravel()] == 1]
    nxt = np.full(len(rim), -1, dtype=np.int64)
    out_of = np.full(surface.n_points, -1, dtype=np.int64)
    out_of[rim[:, 0]] = np.arange(len(rim))  # one outgoing rim edge per vertex (manifold)
    nxt[:] = out_of[rim[:, 1]]
    return rim, nxt


def rim_smoothness(surface: Surface, mask: np.ndarray) -> RimSmoothness:
    """Turning angles of the rim of a (manifold) region (see :class:`RimSmoothness`)."""
    rim, nxt = _rim_loops(surface, mask)
    if not len(rim):
        return RimSmoothness(0, 0, 0.0, 0.0, 0.0, 0.0, 0, 0.0)
    p = surface.points
    d0 = p[rim[:, 1]] - p[rim[:, 0]]
    ok = nxt >= 0
    d1 = np.where(ok[:, None], p[rim[np.maximum(nxt, 0), 1]] - p[rim[:, 1]], d0)
    nrm = surface.vertex_normals[rim[:, 1]]
    u0 = d0 - np.einsum("ij,ij->i", d0, nrm)[:, None] * nrm
    u1 = d1 - np.einsum("ij,ij->i", d1, nrm)[:, None] * nrm
    ang = np.degrees(np.arctan2(np.einsum("ij,ij->i", np.cross(u0, u1), nrm),
                                np.einsum("ij,ij->i", u0, u1)))
    ang[~ok] = 0.0
    edge = np.linalg.norm(d0, axis=1)
    length = float(edge.sum())
    n = surface.n_points
    g = sp.coo_matrix((np.ones(len(rim)), (rim[:, 0], rim[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    loop = np.unique(lab[rim[:, 0]], return_inverse=True)[1].ravel()
    net = np.abs(np.bincount(loop, weights=ang)).sum()
    a = np.abs(ang)
    return RimSmoothness(
        loops=int(loop.max()) + 1, vertices=int(len(rim)), length=length,
        turning_p95=float(np.percentile(a, 95)), turning_max=float(a.max()),
        zigzag_per_cm=float(10.0 * (a.sum() - net) / max(length, 1e-12)),
        reentrant=int(np.count_nonzero(ang < -SHARP)), edge_min=float(edge.min()))


def _check_region(surface: Surface, mask: np.ndarray) -> None:
    if mask.shape != (surface.n_faces,):
        raise GeometryError(f"{surface.name}: region mask of shape {mask.shape} for "
                            f"{surface.n_faces} faces")
