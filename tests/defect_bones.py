"""Bones made in code with the defects real segmentations have.

The base bone is the phantom femur with a 2 mm collar around the shaft (a thin wall like an
iliac wing; near-equilateral triangles), or a marching-cubes bone (the needles and caps of a
segmentation everywhere, the footprint included). The defects sit away from the joint:

* :func:`crossing_sheets` -- a dent pushed through the wall behind it (thin cortical walls
  that cross);
* :func:`fold` -- a vertex dragged past its neighbour within the surface (a tangential
  fold: its fan folds over); :func:`twisted_patch` -- a disc of vertices rotated about the normal
  (many triangles turned over in the tangent plane);
* :func:`needle` -- one edge split at 1 % of its length; :func:`needles_and_caps` -- many,
  and vertices moved onto the opposite edge's line;
* :func:`ledge` -- an overhanging ledge on the femoral head, under the cartilage (the lip of
  an osteophyte, a segmentation's undercut): the bone is clean, but its faces there turn
  away from the smoothed normals along which the cartilage is extruded;
* :func:`vertex_pinch` -- two faces of one vertex's fan taken out of a footprint, on
  opposite sides: the footprint touches itself at the vertex (an edge of the closed
  cartilage surface in four faces);
* :func:`crossing_walls` -- two thin walls, one pushed through the other over a large
  sector (a segmented iliac wing whose cortices cross); :func:`swapped_sheets` -- the two
  sheets of the collar exchanged over a sector (a wall turned inside out).
"""

from __future__ import annotations

import functools

import numpy as np

from cargen_fe.surface import Surface

COLLAR = (-50.0, 32.0, 2.0)  # z, outer radius, thickness (mm)


@functools.lru_cache(maxsize=2)
def collared(edge: float = 2.0):
    """The phantom hip whose femur has a thin collar; returns the phantom."""
    from cargen_fe.phantom import hip_phantom

    return hip_phantom(edge, collar=COLLAR)


@functools.lru_cache(maxsize=2)
def collared_footprint(edge: float = 2.0) -> np.ndarray:
    """The femoral cartilage footprint on the collared femur (of whole triangles: the
    smooth rim would cut the femur, and the footprint would be on the cut one)."""
    from cargen_fe.cartilage.generate import generate_cartilage
    from cargen_fe.cartilage.params import CartilageParams
    from cargen_fe.config import override

    ph = collared(edge)
    jc = generate_cartilage(ph.femur, ph.pelvis,
                            override(CartilageParams(), {"rim.smooth": False}))
    assert jc.bones["femur"] is ph.femur
    return np.asarray(jc.head.footprint)


def crossing_sheets(s: Surface, center, radius: float, depth: float,
                    axis=(0.0, 0.0, 1.0)) -> Surface:
    """Push the sheet facing ``axis`` at ``center`` down by ``depth`` mm over a disc of
    ``radius`` mm (smooth cos^2 profile): deeper than the wall is thick, it crosses the
    sheet behind."""
    p = s.points.copy()
    ax = np.asarray(axis, dtype=np.float64)
    ax /= np.linalg.norm(ax)
    d = p - np.asarray(center, dtype=np.float64)
    along = d @ ax
    perp = np.linalg.norm(d - along[:, None] * ax, axis=1)
    sel = (along > -0.25) & (along < 0.5) & (perp < radius) & (s.vertex_normals @ ax > 0.5)
    w = np.cos(0.5 * np.pi * np.clip(perp / radius, 0.0, 1.0)) ** 2
    p[sel] -= (depth * w[sel])[:, None] * ax
    return Surface(p, s.faces, s.name + " crossing")


def fold(s: Surface, near: np.ndarray, factor: float = 1.6) -> tuple[Surface, int]:
    """Drag the vertex nearest ``near`` past one of its neighbours within the surface (a
    tangential fold: its fan folds over); returns the surface and the vertex."""
    p = s.points.copy()
    v = int(np.argmin(np.linalg.norm(p - near, axis=1)))
    nbr = np.unique(s.faces[np.any(s.faces == v, axis=1)])
    w = int([x for x in nbr if x != v][0])
    p[v] = p[v] + factor * (p[w] - p[v])
    return Surface(p, s.faces, "folded"), v


def needle(s: Surface, near: np.ndarray, t: float = 0.01) -> Surface:
    """Split the edge nearest ``near`` at 1 % of its length: two needle triangles."""
    f = s.faces
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    mid = s.points[e].mean(axis=1)
    a, b = e[int(np.argmin(np.linalg.norm(mid - near, axis=1)))]
    x = len(s.points)
    p = np.vstack([s.points, s.points[a] + t * (s.points[b] - s.points[a])])
    new = []
    for tri in f.tolist():
        if a in tri and b in tri:
            i = tri.index(a)
            # rotate to (a, ., .) keeping orientation, then split the edge a-b
            r = tri[i:] + tri[:i]
            if r[1] == b:
                new += [[a, x, r[2]], [x, b, r[2]]]
            else:
                new += [[a, r[1], x], [x, r[1], b]]
        else:
            new.append(tri)
    return Surface(p, np.array(new), "needles")


def twisted_patch(s: Surface, near, radius: float = 5.0, angle: float = 360.0) -> Surface:
    """Rotate the vertices within ``radius`` of the vertex nearest ``near`` about its normal,
    by ``angle`` degrees at the centre falling to 0 at the rim."""
    p = s.points.copy()
    i0 = int(np.argmin(np.linalg.norm(p - np.asarray(near), axis=1)))
    n = s.vertex_normals[i0]
    d = p - p[i0]
    r = np.linalg.norm(d - (d @ n)[:, None] * n, axis=1)
    sel = r < radius
    t = np.radians(angle) * (1.0 - r[sel] / radius)
    x = d[sel]
    cos, sin = np.cos(t)[:, None], np.sin(t)[:, None]
    p[sel] = p[i0] + x * cos + np.cross(n, x) * sin + n * (x @ n)[:, None] * (1 - cos)
    return Surface(p, s.faces, s.name + " twist")


def needles_and_caps(s: Surface, near, count: int = 10) -> Surface:
    """Near ``near``: ``count`` edges split at 1 % of their length (two needle triangles on
    each side), and ``count`` vertices moved to 2 % of their height above the opposite edge
    (caps, an angle near 180 degrees)."""
    p = list(s.points)
    faces = s.faces.copy()
    cen = s.face_centroids
    order = np.argsort(np.linalg.norm(cen - np.asarray(near), axis=1))
    used = np.zeros(s.n_points, dtype=bool)
    alive = np.ones(len(faces), dtype=bool)
    extra = []
    done = 0
    for fi in order[: 8 * count]:
        if done == count:
            break
        a, b, c = (int(x) for x in faces[fi])
        other = np.flatnonzero(np.isin(faces, [a, b]).sum(axis=1) == 2)
        other = other[other != fi]
        if used[[a, b, c]].any() or len(other) != 1 or used[faces[other[0]]].any():
            continue
        o = int(other[0])
        d = int(next(x for x in faces[o] if x not in (a, b)))
        x = len(p)
        p.append(s.points[a] + 0.01 * (s.points[b] - s.points[a]))
        extra += [[a, x, c], [x, b, c], [b, x, d], [x, a, d]]
        alive[[fi, o]] = False
        used[[a, b, c, d]] = True
        done += 1
    pts = np.array(p)
    out = np.vstack([faces[alive], np.array(extra, dtype=np.int64).reshape(-1, 3)])
    moved = np.zeros(len(pts), dtype=bool)
    caps = 0
    for fi in order[8 * count: 16 * count]:
        if caps == count:
            break
        a, b, c = faces[fi]
        if not alive[fi] or moved[[a, b, c]].any() or used[[a, b, c]].any():
            continue
        m = 0.5 * (pts[a] + pts[b])
        pts[c] = m + 0.02 * (pts[c] - m)
        moved[[a, b, c]] = True
        caps += 1
    return Surface(pts, out, s.name + " needles")


def _mc(sdf, lo, hi, spacing: float, name: str) -> Surface:
    """Marching-cubes surface of an implicit function, cleaned."""
    import igl

    from cargen_fe.cleaning import clean_surface

    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    n = np.ceil((hi - lo) / spacing).astype(int) + 1
    axes = [np.arange(k) * spacing + lo[i] for i, k in enumerate(n)]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")  # x fastest
    grid = np.c_[x.ravel(), y.ravel(), z.ravel()]
    v, f, _ = igl.marching_cubes(sdf(grid), grid, int(n[0]), int(n[1]), int(n[2]), 0.0)
    return clean_surface(v, f, name)[0]


@functools.lru_cache(maxsize=1)
def marching_cubes_hip(spacing: float = 1.0) -> tuple[Surface, Surface]:
    """A femur-like capsule with a spherical head (radius 12 at z = 25) and a cup over the
    head 2 mm away, both by marching cubes: segmentation triangles everywhere (min angle a
    few degrees), the joint included."""
    a, b, c = np.array([0.0, 0, -40]), np.array([0.0, 0, 20]), np.array([0.0, 0, 25])

    def femur(x):
        t = np.clip((x - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        shaft = np.linalg.norm(x - (a + t[:, None] * (b - a)), axis=1) - 8.0
        return np.minimum(shaft, np.linalg.norm(x - c, axis=1) - 12.0)

    def cup(x):
        r = np.linalg.norm(x - c, axis=1)
        return np.maximum(np.maximum(14.0 - r, r - 18.0), c[2] + 2.0 - x[:, 2])

    return (_mc(femur, [-14, -14, -50], [14, 14, 39], spacing, "mc femur"),
            _mc(cup, [-22, -22, 24], [22, 22, 47], spacing, "mc cup"))


def _flange(zc: float, rc: float, tc: float) -> np.ndarray:
    """(r, z) profile of a flange of thickness ``tc`` at height ``zc`` out to radius ``rc``."""
    a = np.linspace(0.5 * np.pi, -0.5 * np.pi, 9)
    tip = np.c_[rc - tc / 2 + tc / 2 * np.cos(a), zc + tc / 2 * np.sin(a)]
    return np.vstack([[[12.0, zc + tc / 2 + 1.0], [13.0, zc + tc / 2]], tip,
                      [[13.0, zc - tc / 2], [12.0, zc - tc / 2 - 1.0]]])


@functools.lru_cache(maxsize=2)
def two_walls(edge: float = 1.5) -> tuple[Surface, np.ndarray]:
    """A post (radius 12, z from -40 to 0) with two thin flanges (1.5 mm thick, out to
    radius 34, mid-planes at z = -15 and -19), and a made-up footprint: the flat top."""
    from cargen_fe.phantom import revolve

    prof = np.vstack([[[0.0, 0.0], [12.0, 0.0]], _flange(-15.0, 34.0, 1.5),
                      _flange(-19.0, 34.0, 1.5), [[12.0, -40.0], [0.0, -40.0]]])
    s = revolve(prof, edge, "two walls")
    return s, np.flatnonzero(s.face_centroids[:, 2] > -0.01)


def crossing_walls(s: Surface, half_angle: float = 40.0, depth: float = 3.0) -> Surface:
    """Push the upper flange of :func:`two_walls` down by ``depth`` mm over a sector of
    ``half_angle`` degrees (tapered over 25 degrees and, inward, 6 mm): both of its sheets
    cross both sheets of the lower flange."""
    p = s.points.copy()
    r = np.hypot(p[:, 0], p[:, 1])
    phi = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    upper = (p[:, 2] > -16.5) & (p[:, 2] < -13.5) & (r > 13.0)
    wa = np.clip((half_angle - np.abs(phi)) / 25.0, 0.0, 1.0)
    wr = np.clip((r - 16.0) / 6.0, 0.0, 1.0)
    w = np.sin(0.5 * np.pi * wa) ** 2 * np.sin(0.5 * np.pi * wr) ** 2
    p[upper, 2] -= depth * w[upper]
    return Surface(p, s.faces, s.name + " crossing")


def swapped_sheets(s: Surface, r0: float = 24.0, r1: float = 30.0, half_angle: float = 45.0,
                   zc: float = COLLAR[0]) -> Surface:
    """Exchange the two sheets of the collar (mirror them through its mid-plane ``zc``) over
    the band ``r0``-``r1`` mm of a sector of ``half_angle`` degrees, tapered over 3 mm and
    20 degrees: the wall turned inside out (a cell of winding number -1)."""
    p = s.points.copy()
    r = np.hypot(p[:, 0], p[:, 1])
    phi = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    along = p[:, 2] - zc
    sel = ((np.abs(along) < 1.5) & (r > r0 - 3) & (r < r1 + 3)
           & (np.abs(phi) < half_angle + 20))
    wr = np.clip(np.minimum(r - (r0 - 3), (r1 + 3) - r) / 3, 0, 1)
    wa = np.clip((half_angle + 20 - np.abs(phi)) / 20, 0, 1)
    w = np.sin(0.5 * np.pi * wr) ** 2 * np.sin(0.5 * np.pi * wa) ** 2
    p[sel, 2] -= (2.0 * w * along)[sel]
    return Surface(p, s.faces, s.name + " swapped")


@functools.lru_cache(maxsize=4)
def thin_flange(edge: float = 1.5, thickness: float = 0.45) -> tuple[Surface, np.ndarray]:
    """A post (radius 12, z from -40 to 0) with one flange ``thickness`` mm thick out to
    radius 34 at z = -15, meshed at ``edge`` mm (a wall a third of its triangles' size
    thick: every tet TetGen puts there spans it), and a made-up footprint: the flat top."""
    from cargen_fe.phantom import revolve

    prof = np.vstack([[[0.0, 0.0], [12.0, 0.0]], _flange(-15.0, 34.0, thickness),
                      [[12.0, -40.0], [0.0, -40.0]]])
    s = revolve(prof, edge, "thin flange")
    return s, np.flatnonzero(s.face_centroids[:, 2] > -0.01)


def ledge(s: Surface, polar: float = 60.0, radius: float = 12.0, depth: float = 2.0,
          width: float = 1.0, shift: float = 4.0) -> Surface:
    """An overhanging ledge on the phantom femur's head (centred at the origin) at ``polar``
    degrees from +z in the xz plane: over a disc of ``radius`` mm (cos^2 taper) the side
    toward the pole is lowered by ``depth`` mm and pushed ``shift`` mm along the surface
    toward the neck, the change falling to 0 over ``width`` mm across the ledge's line
    (smoothstep), so that the side beyond the line overhangs the lowered side. The surface
    stays closed and free of self-intersections."""
    p = s.points.copy()
    a = np.radians(polar)
    n = np.array([np.sin(a), 0.0, np.cos(a)])
    e = np.array([np.cos(a), 0.0, -np.sin(a)])  # along the surface, toward the neck
    d = p - 24.0 * n
    along = d @ n
    perp = np.linalg.norm(d - along[:, None] * n, axis=1)
    sel = (perp < radius) & (np.abs(along) < 3.0) & (s.vertex_normals @ n > 0.5)
    g = np.cos(0.5 * np.pi * np.clip(perp / radius, 0.0, 1.0)) ** 2
    u = np.clip((d @ e) / width, 0.0, 1.0)
    low = g * (1.0 - u * u * (3.0 - 2.0 * u))
    p[sel] += (low[sel] * -depth)[:, None] * n + (low[sel] * shift)[:, None] * e
    return Surface(p, s.faces, s.name + " ledge")


def vertex_pinch(s: Surface, mask: np.ndarray, near) -> tuple[np.ndarray, int]:
    """``mask`` with two faces of the fan of its vertex nearest ``near`` (one whose whole
    fan is in ``mask``) taken out, on opposite sides: two holes meeting at the vertex.
    Returns the mask and the vertex."""
    from cargen_fe.geometry.regions import region_vertices

    inner = np.setdiff1d(region_vertices(s, mask), np.unique(s.faces[~mask]))
    v = int(inner[np.argmin(np.linalg.norm(s.points[inner] - np.asarray(near), axis=1))])
    fan = np.flatnonzero((s.faces == v).any(axis=1))
    n = s.vertex_normals[v]
    d = s.face_centroids[fan] - s.points[v]
    d -= np.outer(d @ n, n)
    e1 = d[0] / np.linalg.norm(d[0])
    fan = fan[np.argsort(np.arctan2(d @ np.cross(n, e1), d @ e1))]
    out = np.asarray(mask, dtype=bool).copy()
    out[fan[0]] = out[fan[len(fan) // 2]] = False
    return out, v
