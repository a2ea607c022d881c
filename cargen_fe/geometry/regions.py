"""Face regions on a surface, as boolean masks: boundary, trimming in mm, ears, components,
growth, rings, distance to the rim, pinches and how to remove them.

A *region* is a ``(m,) bool`` mask over ``surface.faces``. All widths are in millimetres and
measured along the surface (Dijkstra over mesh edges; :func:`rim_distance` by the distance
to the sampled rim), so they mean the same on a fine and a coarse mesh of the same bone.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from ..errors import GeometryError
from ..surface import Surface

__all__ = [
    "region_edge_counts",
    "boundary_vertices",
    "region_vertices",
    "trim",
    "remove_ears",
    "largest_component",
    "fill_holes",
    "grow",
    "distance_from_boundary",
    "rim_distance",
    "rim_samples",
    "face_rings",
    "pinch_vertices",
    "pinch_edges",
    "manifold_region",
    "MANIFOLD_MODES",
]

#: How :func:`manifold_region` removes a pinch: by dropping region faces, by adding
#: (filling) faces, or by whichever changes the smaller area.
MANIFOLD_MODES = ("auto", "drop", "fill")


def region_edge_counts(surface: Surface, mask: np.ndarray) -> np.ndarray:
    """(e,) int: how many region faces use each unique edge of the surface."""
    _, inv, _ = surface._edge_map
    w = np.tile(mask.astype(np.int64), 3)
    return np.bincount(inv, weights=w, minlength=len(surface.edges)).astype(np.int64)


def boundary_vertices(surface: Surface, mask: np.ndarray) -> np.ndarray:
    """(b,) int: vertices on the region's boundary (edges used by exactly one region face)."""
    cnt = region_edge_counts(surface, mask)
    e = surface.edges[cnt == 1]
    return np.unique(e)


def region_vertices(surface: Surface, mask: np.ndarray) -> np.ndarray:
    """(p,) int: sorted vertices used by the region's faces."""
    return np.unique(surface.faces[mask])


def distance_from_boundary(surface: Surface, mask: np.ndarray, limit: float = np.inf
                           ) -> np.ndarray:
    """Geodesic (edge-path) distance of every vertex from the region boundary, in mm.

    Returns
    -------
    dist : (n,) float
        ``inf`` for vertices outside the region or farther than ``limit``.
    """
    n = surface.n_points
    verts = region_vertices(surface, mask)
    src = boundary_vertices(surface, mask)
    out = np.full(n, np.inf)
    if len(src) == 0 or len(verts) == 0:
        return out
    # restrict the graph to the region's edges
    cnt = region_edge_counts(surface, mask)
    e = surface.edges[cnt > 0]
    w = surface.edge_lengths[cnt > 0]
    # add a super source joined to all boundary vertices with weight 0 (use tiny weight)
    s = n
    rows = np.r_[e[:, 0], e[:, 1], np.full(len(src), s)]
    cols = np.r_[e[:, 1], e[:, 0], src]
    data = np.r_[w, w, np.full(len(src), 1e-300)]
    g = sp.csr_matrix((data, (rows, cols)), shape=(n + 1, n + 1))
    d = dijkstra(g, directed=True, indices=s, limit=limit)
    out[:] = d[:n]
    out[src] = 0.0
    return out


def trim(surface: Surface, mask: np.ndarray, width: float) -> np.ndarray:
    """Remove the band of faces within ``width`` mm (along the surface) of the boundary.

    A face is removed when any of its vertices lies closer than ``width`` to the region
    boundary. ``width = 0`` removes nothing; a tiny positive width removes the faces that
    touch the boundary (one "layer").
    """
    if width <= 0 or not mask.any():
        return mask.copy()
    d = distance_from_boundary(surface, mask, limit=width * 1.0001)
    near = d < width
    return mask & ~near[surface.faces].any(axis=1)


def remove_ears(surface: Surface, mask: np.ndarray, max_rounds: int = 1000) -> np.ndarray:
    """Repeatedly drop region faces with two or three boundary edges ("ears")."""
    m = mask.copy()
    _, inv, _ = surface._edge_map
    nf = surface.n_faces
    for _ in range(max_rounds):
        cnt = region_edge_counts(surface, m)
        b = (cnt[inv] == 1).reshape(3, nf).sum(axis=0)
        ears = m & (b >= 2)
        if not ears.any():
            break
        m &= ~ears
    return m


def largest_component(surface: Surface, mask: np.ndarray) -> np.ndarray:
    """Keep the largest (by area) edge-connected component of the region."""
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return mask.copy()
    adj = surface.face_adjacency[idx][:, idx]
    ncomp, lab = connected_components(adj, directed=False)
    if ncomp == 1:
        return mask.copy()
    area = np.bincount(lab, weights=surface.face_areas[idx], minlength=ncomp)
    keep = idx[lab == int(np.argmax(area))]
    out = np.zeros_like(mask)
    out[keep] = True
    return out


def fill_holes(surface: Surface, mask: np.ndarray) -> np.ndarray:
    """The region with the faces it encloses added: every edge-connected component of the
    rest of the surface except the largest (by area) - the outside - joins the region.

    Examples
    --------
    >>> import numpy as np
    >>> from cargen_fe.phantom import sphere
    >>> ball = sphere(10.0, 1.0)
    >>> z = ball.face_centroids[:, 2]
    >>> ring = (z > 0) & (np.abs(z - 7) > 1)      # a cap with a ring-shaped hole
    >>> bool((fill_holes(ball, ring) == (z > 0)).all())
    True
    """
    rest = np.flatnonzero(~mask)
    out = mask.copy()
    if len(rest) == 0:
        return out
    adj = surface.face_adjacency[rest][:, rest]
    ncomp, lab = connected_components(adj, directed=False)
    if ncomp == 1:
        return out
    area = np.bincount(lab, weights=surface.face_areas[rest], minlength=ncomp)
    out[rest[lab != int(np.argmax(area))]] = True
    return out


def grow(surface: Surface, mask: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """Grow the region across its boundary through ``allowed`` faces until nothing is added.

    Equivalent to repeated one-ring growth: the result is every face of ``mask | allowed``
    that is edge-connected to ``mask`` through such faces.
    """
    cand = mask | allowed
    idx = np.flatnonzero(cand)
    adj = surface.face_adjacency[idx][:, idx]
    _, lab = connected_components(adj, directed=False)
    seeds = np.unique(lab[mask[idx]])
    keep = idx[np.isin(lab, seeds)]
    out = np.zeros_like(mask)
    out[keep] = True
    return out


def rim_distance(surface: Surface, mask: np.ndarray, vertices: np.ndarray, limit: float,
                 spacing: float | None = None) -> np.ndarray:
    """Distance (mm) of some vertices to the rim of a region, capped at ``limit``.

    The rim (every boundary loop of the region) is sampled every ``spacing`` mm (default
    ``limit / 30``, at most 0.1 mm) and the distance is the straight one to the nearest
    sample. Within a few mm of the rim it equals the distance along a bone surface to well
    under 1 % (curvature radii above 10 mm), and unlike a path along mesh edges it does not
    depend on how the surface is triangulated.

    Parameters
    ----------
    surface : Surface
    mask : (m,) bool
        Region faces.
    vertices : (p,) int
        Vertex ids to measure.
    limit : float
        Distances are capped here (mm); the cost grows with it.
    spacing : float, optional
        Rim sampling step (mm).

    Returns
    -------
    (p,) float
        ``limit`` where the region has no rim (a closed region).
    """
    vertices = np.asarray(vertices, dtype=np.int64)
    if limit <= 0:
        return np.zeros(len(vertices))
    samples, _, _ = rim_samples(surface, mask, spacing or min(0.1, limit / 30.0))
    if not len(samples):
        return np.full(len(vertices), float(limit))
    d, _ = cKDTree(samples).query(surface.points[vertices], distance_upper_bound=limit)
    return np.minimum(d, limit)


def rim_samples(surface: Surface, mask: np.ndarray, step: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points along the rim of a region, every ``step`` mm or closer.

    Returns
    -------
    samples : (s, 3) float
        Both ends of every rim edge and points between them.
    edge : (s,) int
        The rim edge each sample lies on (a row of ``edges``).
    edges : (r, 2) int
        The rim edges.
    """
    e = surface.edges[region_edge_counts(surface, mask) == 1]
    if not len(e):
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64), e
    a, b = surface.points[e[:, 0]], surface.points[e[:, 1]]
    ns = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(np.int64))
    seg = np.repeat(np.arange(len(e)), ns + 1)
    first = np.repeat(np.cumsum(np.r_[0, ns[:-1] + 1]), ns + 1)
    frac = (np.arange(len(seg)) - first) / np.repeat(ns, ns + 1)
    return a[seg] + frac[:, None] * (b - a)[seg], seg, e


def face_rings(surface: Surface, faces: np.ndarray, rings: int) -> np.ndarray:
    """(k,) int: the given faces and every face within ``rings`` vertex rings of them
    (ring 1 = the faces sharing a vertex with one of them), sorted."""
    m = np.zeros(surface.n_faces, dtype=bool)
    m[np.asarray(faces, dtype=np.int64)] = True
    for _ in range(max(rings, 0)):
        v = np.zeros(surface.n_points, dtype=bool)
        v[surface.faces[m].ravel()] = True
        m = v[surface.faces].any(axis=1)
    return np.flatnonzero(m)


# ----------------------------------------------------------------------------- pinches
def pinch_vertices(surface: Surface, mask: np.ndarray) -> np.ndarray:
    """(k,) int: vertices where the region touches itself.

    Around such a vertex the region's faces form more than one fan (more than two rim edges
    meet there): the closed cartilage surface built on the region would have an edge shared
    by four faces, and the bone-side surface a bow-tie vertex.
    """
    e = surface.edges[region_edge_counts(surface, mask) == 1]
    return np.flatnonzero(np.bincount(e.ravel(), minlength=surface.n_points) > 2)


def pinch_edges(surface: Surface, mask: np.ndarray) -> np.ndarray:
    """(k, 2) int: interior region edges whose two ends both lie on the rim.

    The region touches itself across such an edge: it is one edge wide there (a neck
    between two parts, or the tip of a notch meeting the other side), so the cartilage is at
    the rim thickness across it and a smooth rim cannot pass between its ends.
    """
    cnt = region_edge_counts(surface, mask)
    on_rim = np.zeros(surface.n_points, dtype=bool)
    on_rim[surface.edges[cnt == 1].ravel()] = True
    e = surface.edges
    return e[(cnt == 2) & on_rim[e[:, 0]] & on_rim[e[:, 1]]]


def _edge_faces(surface: Surface) -> np.ndarray:
    """(e, 2) int: the two faces of each unique edge (-1 for an edge with one face)."""
    _, inv, cnt = surface._edge_map
    m = surface.n_faces
    order = np.argsort(inv, kind="stable")
    start = np.r_[0, np.cumsum(cnt)[:-1]]
    face = order % m
    out = np.full((len(cnt), 2), -1, dtype=np.int64)
    out[:, 0] = face[start]
    two = cnt >= 2
    out[two, 1] = face[start[two] + 1]
    return out


def _fans(surface: Surface, mask: np.ndarray, vertices: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The fans around some vertices: runs of faces of one class (in or out of the region)
    joined through the edges at the vertex.

    Returns
    -------
    corner_face : (c,) int
        The faces around the vertices (a face appears once per vertex it has among them).
    corner_fan : (c,) int
        The fan of each of them.
    fan_vertex : (k,) int
    fan_inside : (k,) bool
        Whether the fan is made of region faces.
    fan_area : (k,) float
    """
    f = surface.faces
    m = len(f)
    sel = np.zeros(surface.n_points, dtype=bool)
    sel[np.asarray(vertices, dtype=np.int64)] = True
    fi, k = np.nonzero(sel[f])
    cv = f[fi, k]
    key = cv * np.int64(m) + fi
    order = np.argsort(key)
    key_s = key[order]
    ef = _edge_faces(surface)
    e = surface.edges
    rows, cols = [], []
    for end in (0, 1):
        v = e[:, end]
        ok = sel[v] & (ef[:, 1] >= 0)
        ok &= mask[ef[:, 0]] == mask[np.maximum(ef[:, 1], 0)]
        a = np.searchsorted(key_s, v[ok] * m + ef[ok, 0])
        b = np.searchsorted(key_s, v[ok] * m + ef[ok, 1])
        rows.append(order[a])
        cols.append(order[b])
    r, c = np.concatenate(rows), np.concatenate(cols)
    g = sp.coo_matrix((np.ones(len(r)), (r, c)), shape=(len(cv), len(cv)))
    nfan, lab = connected_components(g, directed=False)
    first = np.unique(lab, return_index=True)[1]
    area = np.bincount(lab, weights=surface.face_areas[fi], minlength=nfan)
    return fi, lab, cv[first], mask[fi[first]], area


def _all_but_largest(fan_vertex: np.ndarray, fan_area: np.ndarray, take: np.ndarray,
                     n: int) -> tuple[np.ndarray, np.ndarray]:
    """Among the fans ``take`` (bool), all but the largest of each vertex: (k,) bool, and
    their area per vertex (n,)."""
    idx = np.flatnonzero(take)
    order = idx[np.lexsort((fan_area[idx], fan_vertex[idx]))]
    out = np.zeros(len(fan_vertex), dtype=bool)
    if len(order):
        last = np.r_[fan_vertex[order][1:] != fan_vertex[order][:-1], True]
        out[order[~last]] = True
    cost = np.bincount(fan_vertex[out], weights=fan_area[out], minlength=n)
    return out, cost


def _one_round(surface: Surface, mask: np.ndarray, pv: np.ndarray, pe: np.ndarray,
               mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Faces to add and to drop (both (m,) bool) that remove the pinches of one round."""
    n, nf = surface.n_points, surface.n_faces
    ends = np.unique(pe.ravel())
    cf, cl, fv, fin, fa = _fans(surface, mask, np.union1d(pv, ends))
    add = np.zeros(nf, dtype=bool)
    drop = np.zeros(nf, dtype=bool)
    # a pinch vertex: keep the largest region fan (drop the rest) or the largest outside fan
    # (fill the rest), whichever changes less
    at_pv = np.isin(fv, pv)
    drop_fan, drop_cost = _all_but_largest(fv, fa, at_pv & fin, n)
    fill_fan, fill_cost = _all_but_largest(fv, fa, at_pv & ~fin, n)
    fill_v = np.zeros(n, dtype=bool)
    fill_v[pv] = fill_cost[pv] <= drop_cost[pv] if mode == "auto" else mode == "fill"
    add[cf[fill_fan[cl] & fill_v[fv[cl]]]] = True
    drop[cf[drop_fan[cl] & ~fill_v[fv[cl]]]] = True
    if len(pe):
        # a pinch edge: drop its two faces, or fill the outside fan at the end where it is
        # smaller
        ef = _edge_faces(surface)
        key = pe[:, 0] * np.int64(n) + pe[:, 1]
        ekey = surface.edges[:, 0] * np.int64(n) + surface.edges[:, 1]
        two = ef[np.searchsorted(ekey, key)]
        two_area = surface.face_areas[two].sum(axis=1)
        out_area = np.bincount(fv[~fin], weights=fa[~fin], minlength=n)
        end = np.where(out_area[pe[:, 0]] <= out_area[pe[:, 1]], pe[:, 0], pe[:, 1])
        fill_e = np.full(len(pe), mode == "fill")
        if mode == "auto":
            fill_e = out_area[end] <= two_area
        fill_at = np.zeros(n, dtype=bool)
        fill_at[end[fill_e]] = True
        add[cf[~fin[cl] & fill_at[fv[cl]]]] = True
        drop[two[~fill_e].ravel()] = True
    return add & ~mask, drop & mask


def manifold_region(surface: Surface, mask: np.ndarray, *, mode: str = "auto",
                    max_rounds: int = 20) -> np.ndarray:
    """The region without pinches: no vertex where it touches itself
    (:func:`pinch_vertices`) and no edge across which it does (:func:`pinch_edges`).

    Each pinch is removed by changing only the faces around it. At a pinch vertex either
    every region fan but the largest is dropped, or every outside fan but the largest is
    added (the gap between the fans filled); across a pinch edge either its two faces are
    dropped or the faces around one end are added. Ears and all but the largest component
    are then removed again, and the round repeats until nothing is left to fix (a region
    without pinches is returned unchanged). After ``max_rounds`` rounds only faces are
    dropped, which always ends.

    Parameters
    ----------
    surface : Surface
        A closed, edge-manifold surface.
    mask : (m,) bool
        Region faces.
    mode : {"auto", "drop", "fill"}
        ``drop``: only ever remove faces (the region stays within the given one); ``fill``:
        add faces where a pinch can be filled; ``auto``: whichever changes the smaller
        area, pinch by pinch.
    max_rounds : int

    Returns
    -------
    (m,) bool
        Edge-connected, without ears or pinches (empty if dropping ate it all).

    Raises
    ------
    GeometryError
        Unknown ``mode``.

    Examples
    --------
    >>> import numpy as np
    >>> from cargen_fe.phantom import hip_phantom
    >>> s = hip_phantom(3.0).head
    >>> z = s.face_centroids[:, 2]
    >>> band = (z > 5) & (z < 15)
    >>> len(pinch_vertices(s, band)), len(pinch_vertices(s, manifold_region(s, band)))
    (0, 0)
    """
    if mode not in MANIFOLD_MODES:
        raise GeometryError(f"manifold_region: mode must be one of {', '.join(MANIFOLD_MODES)},"
                            f" got {mode!r}")
    m = np.asarray(mask, dtype=bool).copy()
    for rnd in range(max_rounds + surface.n_faces):
        pv, pe = pinch_vertices(surface, m), pinch_edges(surface, m)
        if not (len(pv) or len(pe)) or not m.any():
            return m
        add, drop = _one_round(surface, m, pv, pe, mode if rnd < max_rounds else "drop")
        if not (add.any() or drop.any()):  # nothing local helps: drop the pinch's faces
            drop = m & np.isin(surface.faces, np.union1d(pv, pe.ravel())).any(axis=1)
        m = largest_component(surface, remove_ears(surface, (m | add) & ~drop))
    return m
