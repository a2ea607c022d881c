"""Gap layers: the layer that fills the joint space of a gap joint - the sacroiliac joint,
the pubic symphysis (Moshfeghifar et al.: thickness factor 1).

Unlike a ball-and-socket joint, where two cartilages slide on each other, a gap joint is
bridged by one layer whose base lies on the **primary** bone and whose top lies on the
**secondary** bone:

1. **Joint.** Exact distances from the primary's face centroids to the secondary. A face
   *faces* the joint where its own normal makes at most ``max_angle`` with the direction to
   its closest secondary point; faces that merely lie near the other bone (rim side walls,
   the far side of a ridge) would fold the layer. The joint's **core gap** is the distance
   within which the closest :data:`CORE_AREA` mm^2 of facing primary area lie: a robust measure
   of the joint space (spikes and osteophytes cover a few mm^2).
2. **Footprint.** Facing faces within ``delta`` (default: core gap + ``delta_margin``),
   trimmed by ``trim_width`` mm along the surface, ears removed, the largest component, the
   places where it touches itself at a vertex or across an edge cut off
   (:func:`~cargen_fe.geometry.regions.manifold_region`). Where the bones come closer than
   ``min_thickness`` anywhere in the joint the layer is refused
   (:class:`~cargen_fe.errors.CartilageError` naming the place and the distance) instead of
   making degenerate elements.
3. **Top.** Each footprint vertex's top is its closest point on the secondary: exactly on
   a secondary triangle, the layer fills the gap.
4. **Columns.** A footprint triangle and its top triangle bound a wedge. Columns that would
   be inverted or distorted (scaled Jacobian below :data:`MIN_SCALED_JACOBIAN`), and rim columns
   whose top edge is squeezed to under half its base edge (the wall would be a sliver), are
   repaired by relaxing the top-minus-base displacement field around them (two rings) and
   projecting the tops back onto the secondary; columns that stay bad are dropped from the
   footprint (counted in ``info["dropped_faces"]``).
5. **Closed surface.** Bottom (the primary's own triangles, flipped), top, and a rim wall cut
   into rows (about square triangles) with the quad diagonal that keeps the larger smallest
   angle.

The bones are never moved. The top triangles are chords of the faceted secondary surface:
their vertices lie on it, their interiors dip into it by the chord sag where it bends;
:func:`~cargen_fe.cartilage.gap_checks.gap_checks` measures that sag (and every other
invariant) before anything is written.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..cells import column_jacobians
from ..errors import CartilageError, InputError
from ..geometry.distance import SurfaceDistance, WindingNumbers
from ..geometry.regions import (
    largest_component,
    manifold_region,
    region_vertices,
    remove_ears,
    trim,
)
from ..geometry.triangles import triangle_min_angles
from ..joints import get_gap_layer
from ..surface import Surface
from ..topology import boundary_half_edges, half_edges, vertex_adjacency
from .interface import inside_mask
from .model import Cartilage
from .params import GapLayerParams, GapParams

__all__ = ["GapCartilage", "generate_gap_cartilage"]

log = logging.getLogger(__name__)

#: The core gap is the distance within which the closest this many mm^2 of facing primary
#: area lie.
CORE_AREA = 100.0
#: A joint whose core gap is wider than this (mm) is refused: no joint space is.
MAX_CORE_GAP = 8.0
#: Wedge columns below this scaled Jacobian are repaired (or dropped from the footprint).
MIN_SCALED_JACOBIAN = 0.2
#: Rounds of that repair.
RELAX_ROUNDS = 30
#: Rounds in which squeezed rim columns are relaxed too: they improve in the first few, or
#: sit where the secondary's own rim folds, where more rounds do not help.
_SQUEEZE_ROUNDS = 8
#: A rim column is squeezed when its top edge is shorter than this fraction of its base edge.
_SQUEEZE = 0.5


# ---------------------------------------------------------------------------- helpers
def _rim_faces(faces: np.ndarray, rim: np.ndarray) -> np.ndarray:
    """(r,) int: the face of each directed rim edge (as :func:`boundary_half_edges` gives)."""
    he = half_edges(faces)
    n = np.int64(max(int(faces.max()) + 1, 1))
    key = he[:, 0] * n + he[:, 1]
    order = np.argsort(key)
    pos = np.searchsorted(key[order], rim[:, 0] * n + rim[:, 1])
    return order[pos] % len(faces)


# ---------------------------------------------------------------------------- the layer
@dataclass(frozen=True, eq=False)
class GapCartilage(Cartilage):
    """A gap layer between a primary and a secondary bone: a :class:`Cartilage` on the primary
    (``bone``) whose tops lie on the ``secondary``.

    Make one with :meth:`from_tops`. Its ``normals`` are the unit directions from each base
    vertex to its top and ``thickness`` the distances (the local gap), so ``top_points`` are
    the tops.

    Parameters (beyond :class:`Cartilage`'s; ``name`` is the layer's)
    ----------------------------------------------------------------
    secondary : Surface
        The bone the top lies on (never moved).
    top_faces : (p,) int
        The secondary face each top vertex lies on.
    """

    secondary: Surface = None  # type: ignore[assignment]  # required: checked below
    top_faces: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        super().__post_init__()
        p = len(self.vertices)
        if self.secondary is None or self.top_faces is None or np.shape(self.top_faces) != (p,):
            raise ValueError(f"{self.name} gap cartilage: needs the secondary bone and one "
                             f"secondary face per top vertex ({p})")
        a = np.array(self.top_faces, dtype=np.int64)
        a.flags.writeable = False
        object.__setattr__(self, "top_faces", a)

    @classmethod
    def from_tops(cls, layer: str, primary: Surface, secondary: Surface, footprint: np.ndarray,
                  vertices: np.ndarray, top_points: np.ndarray, top_faces: np.ndarray,
                  params: GapLayerParams, info: dict[str, Any] | None = None) -> GapCartilage:
        """The layer from its footprint on the primary and its tops (p, 3) on the secondary."""
        d = np.asarray(top_points, dtype=np.float64) - primary.points[vertices]
        t = np.linalg.norm(d, axis=1)
        return cls(layer, primary, footprint, vertices, d / np.maximum(t, 1e-300)[:, None], t,
                   np.ones(len(t), dtype=bool), params, dict(info or {}), secondary, top_faces)

    @property
    def primary(self) -> Surface:
        """The primary bone (the layer's bottom lies on its triangles)."""
        return self.bone

    @cached_property
    def wall_rows(self) -> int:
        """Rows of the rim wall: about square wall triangles (rim height over rim edge)."""
        r = self.rim_edges
        if not len(r):
            return 1
        height = float(np.median(self.thickness[np.unique(r)]))
        edge = float(np.median(np.linalg.norm(self.base_points[r[:, 1]]
                                              - self.base_points[r[:, 0]], axis=1)))
        return int(np.clip(round(height / max(edge, 1e-9)), 1, 8))

    @cached_property
    def closed_surface(self) -> Surface:  # type: ignore[override]
        """Closed, outward surface: base (flipped), top, rim wall in :attr:`wall_rows` rows.

        Faces: the ``f`` base faces, the ``f`` top faces, then the wall row by row (row 0
        on the primary). Vertex ``i < p`` is base vertex ``i``, ``p + i`` top vertex ``i``,
        then the wall's inner rows (row ``k`` of a rim vertex at ``base + k/rows (top -
        base)``).
        """
        p = len(self.vertices)
        base, top, f = self.base_points, self.top_points, self.faces
        rows = self.wall_rows
        a, b = self.rim_edges[:, 0], self.rim_edges[:, 1]
        rim_v = np.unique(self.rim_edges)
        slot = np.full(p, -1, dtype=np.int64)
        slot[rim_v] = np.arange(len(rim_v))
        mids = [base[rim_v] + (k / rows) * (top[rim_v] - base[rim_v]) for k in range(1, rows)]
        pts = np.vstack([base, top, *mids])

        def vid(v: np.ndarray, k: int) -> np.ndarray:
            if k == 0:
                return v
            if k == rows:
                return v + p
            return 2 * p + (k - 1) * len(rim_v) + slot[v]

        wall = []
        for k in range(rows):
            a0, b0, a1, b1 = vid(a, k), vid(b, k), vid(a, k + 1), vid(b, k + 1)
            t1, t2 = np.c_[a0, b0, b1], np.c_[a0, b1, a1]
            u1, u2 = np.c_[a0, b0, a1], np.c_[b0, b1, a1]
            keep = (np.minimum(triangle_min_angles(pts, t1), triangle_min_angles(pts, t2))
                    >= np.minimum(triangle_min_angles(pts, u1), triangle_min_angles(pts, u2)))
            wall += [np.where(keep[:, None], t1, u1), np.where(keep[:, None], t2, u2)]
        faces = np.vstack([f[:, ::-1], f + p, *wall])
        return Surface(pts, faces, f"{self.name} cartilage")

    def __repr__(self) -> str:
        return (f"GapCartilage({self.name!r}, faces={len(self.footprint)}, "
                f"area={self.base_surface.area:.0f} mm^2, "
                f"thickness={self.thickness.min():.2f}..{self.thickness.max():.2f} mm)")


# ---------------------------------------------------------------------------- generation
def _check_overlap(primary: Surface, secondary: Surface, to_sec: SurfaceDistance,
                   to_pri: SurfaceDistance, reach: float) -> None:
    """Refuse bones that interpenetrate (vertices of one inside the other near the joint)."""
    for a, b, dist in ((primary, secondary, to_sec), (secondary, primary, to_pri)):
        dv, _ = cKDTree(b.points).query(a.points, distance_upper_bound=reach)
        q = a.points[np.isfinite(dv)]
        depth = np.zeros(len(q))
        inside = inside_mask(b, q, distance=dist, winding=WindingNumbers(b), depth=depth)
        if inside.any():
            raise InputError(
                f"{a.name} and {b.name} overlap: {int(inside.sum())} vertices of {a.name} lie "
                f"inside {b.name}, up to {float(depth[inside].max()):.2f} mm deep; the bones "
                "must not interpenetrate (check the segmentation and the relative position)")


def _clean_region(bone: Surface, mask: np.ndarray) -> np.ndarray:
    """Ears, largest component, and no pinch (the closed surface stays manifold): where the
    footprint touches itself, faces are dropped, never added (the layer stays within the
    faces that face the joint)."""
    return manifold_region(bone, largest_component(bone, remove_ears(bone, mask)),
                           mode="drop")


def _check_thickness(primary: Surface, secondary: Surface, to_sec: SurfaceDistance,
                     d: np.ndarray, region: np.ndarray, delta: float, min_thickness: float,
                     name: str) -> float:
    """The smallest bone-to-bone distance in the joint; refuse it below ``min_thickness``.

    The joint is the region and every distance-filtered face connected to it, facing or not,
    so that a spike the facing filter cut out of the region is still seen.
    """
    near = np.flatnonzero(d <= delta)
    _, lab = connected_components(primary.face_adjacency[near][:, near], directed=False)
    keep = np.zeros(primary.n_faces, dtype=bool)
    keep[near[np.isin(lab, np.unique(lab[region[near]]))]] = True
    verts = region_vertices(primary, keep)
    dist = to_sec(primary.points[verts])[0]
    close = np.flatnonzero(dist < min_thickness)
    if len(close):
        k = close[np.argmin(dist[close])]
        raise CartilageError(
            f"{name}: {primary.name} and {secondary.name} come within {dist[k]:.3f} mm of "
            f"each other at {np.round(primary.points[verts[k]], 1).tolist()} ({len(close)} "
            f"joint vertices closer than min_thickness = {min_thickness} mm); a layer there "
            "would be degenerate: check the segmentation (the joint space should separate "
            "the bones) or lower the minimum thickness")
    return float(dist.min())


def _relax(base: np.ndarray, top: np.ndarray, top_faces: np.ndarray, faces: np.ndarray,
           to_sec: SurfaceDistance, p: GapLayerParams
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Repair bad and squeezed columns (see the module notes, step 4).

    Returns
    -------
    top, top_faces : the relaxed tops and their secondary faces
    bad : (f,) bool columns still below ``min_scaled_jacobian``
    rounds : int
    """
    n = len(base)
    adj = vertex_adjacency(faces, n)
    deg = np.maximum(np.asarray(adj.sum(axis=1)).ravel(), 1.0)
    rim = boundary_half_edges(faces, n)
    rim_face = _rim_faces(faces, rim)
    base_len = np.linalg.norm(base[rim[:, 1]] - base[rim[:, 0]], axis=1)
    bad = ~(column_jacobians(base, top, faces) >= MIN_SCALED_JACOBIAN)
    rounds = 0
    for rounds in range(RELAX_ROUNDS + 1):  # noqa: B007 (rounds is returned)
        act_faces = bad.copy()
        if rounds < _SQUEEZE_ROUNDS:
            top_len = np.linalg.norm(top[rim[:, 1]] - top[rim[:, 0]], axis=1)
            act_faces[rim_face[top_len < _SQUEEZE * base_len]] = True
        if not act_faces.any() or rounds == RELAX_ROUNDS:
            break
        act = np.zeros(n)
        act[faces[act_faces].ravel()] = 1.0
        for _ in range(2):
            act = np.maximum(act, (adj @ act > 0).astype(float))
        ids = np.flatnonzero(act)
        disp = top - base
        q = base[ids] + 0.5 * disp[ids] + 0.5 * (adj @ disp)[ids] / deg[ids, None]
        _, fi, c = to_sec(q)
        top, top_faces = top.copy(), top_faces.copy()
        top[ids], top_faces[ids] = c, fi
        touched = np.flatnonzero(act[faces].any(axis=1))
        bad = bad.copy()
        bad[touched] = ~(column_jacobians(base, top, faces[touched]) >= MIN_SCALED_JACOBIAN)
    return top, top_faces, bad, rounds


def generate_gap_cartilage(primary: Surface, secondary: Surface, layer: str = "sacroiliac",
                           params: GapParams | GapLayerParams | None = None) -> GapCartilage:
    """Generate the layer that fills the joint space between two bones.

    Parameters
    ----------
    primary : Surface
        The bone the layer's base lies on (:attr:`~cargen_fe.joints.GapLayer.primary_label`):
        cleaned, closed, in mm (see :func:`cargen_fe.io.read_surface`).
    secondary : Surface
        The bone its top lies on (:attr:`~cargen_fe.joints.GapLayer.secondary_label`).
    layer : {"sacroiliac", "pubic"}
    params : GapParams or GapLayerParams, optional
        Default: the layer's defaults.

    Returns
    -------
    GapCartilage

    Raises
    ------
    InputError
        Unknown layer, or the bones interpenetrate.
    CartilageError
        No joint (the bones are far apart), the bones come closer than ``min_thickness``,
        or columns stay inverted after the repair.

    Examples
    --------
    >>> from cargen_fe.phantom import gap_phantom
    >>> ph = gap_phantom(2.0, gap=3.0)
    >>> gc = generate_gap_cartilage(ph.primary, ph.secondary, "sacroiliac")
    >>> round(float(gc.thickness.mean()), 1)
    3.0
    """
    layer = get_gap_layer(layer).name
    if params is None:
        params = GapParams()
    p = params.layer(layer) if isinstance(params, GapParams) else params
    name = f"{layer} cartilage"
    tm: dict[str, float] = {}
    t0 = time.perf_counter()
    to_sec, to_pri = SurfaceDistance(secondary), SurfaceDistance(primary)
    tm["distance trees"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    reach = max(3.0 * p.delta, 15.0) if p.delta > 0 else 15.0
    _check_overlap(primary, secondary, to_sec, to_pri, reach=5.0)
    tm["overlap check"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    c = primary.face_centroids
    dv, _ = cKDTree(secondary.points).query(
        c, distance_upper_bound=reach + float(secondary.edge_lengths.max()))
    cand = np.flatnonzero(np.isfinite(dv))
    if not len(cand):
        closest = float(cKDTree(secondary.points).query(c)[0].min())
        raise CartilageError(f"{name}: {primary.name} and {secondary.name} are {closest:.1f} "
                             "mm apart at the closest: no joint (are they this joint's bones, "
                             "in their natural relative position?)")
    d = np.full(primary.n_faces, np.inf)
    dc, _, cp = to_sec(c[cand])
    d[cand] = dc
    cos = np.einsum("ij,ij->i", cp - c[cand], primary.face_normals[cand]) / np.maximum(dc, 1e-300)
    facing = np.zeros(primary.n_faces, dtype=bool)
    facing[cand] = cos >= math.cos(math.radians(p.max_angle))
    if not facing.any():
        raise CartilageError(f"{name}: no face of {primary.name} within {reach:.0f} mm faces "
                             f"{secondary.name} (max_angle = {p.max_angle} degrees)")
    idx = np.flatnonzero(facing)
    order = idx[np.argsort(d[idx], kind="stable")]
    cum = np.cumsum(primary.face_areas[order])
    core_gap = float(d[order[min(int(np.searchsorted(cum, CORE_AREA)), len(order) - 1)]])
    if core_gap > MAX_CORE_GAP or cum[-1] < CORE_AREA:
        raise CartilageError(
            f"{name}: {primary.name} and {secondary.name} face each other over only "
            f"{cum[-1]:.0f} mm^2 within {reach:.0f} mm, {core_gap:.1f} mm apart at the closest "
            f"{CORE_AREA:.0f} mm^2 (the core gap); a joint space is 1 to 6 mm across more than "
            f"that: are they this joint's bones, in their natural relative position?")
    delta = core_gap + p.delta_margin if p.derived_delta else float(p.delta)
    info: dict[str, Any] = {
        "core_gap": core_gap, "delta": delta,
        "delta_source": "derived" if p.derived_delta else "given",
        "delta_note": (f"derived from this joint: core gap {core_gap:.3f} + delta_margin "
                       f"{p.delta_margin}" if p.derived_delta else "given")}
    mask = facing & (d <= delta)
    info["filtered_area"] = float(primary.face_areas[mask].sum())
    mask = trim(primary, mask, p.trim_width)
    if not mask.any():
        raise CartilageError(f"{name}: trim_width = {p.trim_width} mm removed the whole "
                             f"{info['filtered_area']:.0f} mm^2 distance-filtered region")
    mask = _clean_region(primary, mask)
    info["min_bone_distance"] = _check_thickness(primary, secondary, to_sec, d, mask, delta,
                                                 p.min_thickness, name)
    tm["footprint"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    dropped, rounds = 0, 0
    for _ in range(4):
        verts = region_vertices(primary, mask)
        faces = np.searchsorted(verts, primary.faces[mask])
        base = primary.points[verts]
        _, fi, top = to_sec(base)
        top, fi, bad, r = _relax(base, top, fi, faces, to_sec, p)
        rounds += r
        if not bad.any():
            break
        ids = np.flatnonzero(mask)
        mask = mask.copy()
        mask[ids[bad]] = False
        dropped += int(bad.sum())
        mask = _clean_region(primary, mask)
        if not mask.any():
            break
    if bad.any() or not mask.any():
        raise CartilageError(f"{name}: {int(bad.sum())} wedge columns stay inverted or "
                             f"distorted (scaled Jacobian < {MIN_SCALED_JACOBIAN}) after "
                             "repair; the bones' surfaces may be folded in the joint")
    info.update(relax_rounds=int(rounds), dropped_faces=dropped,
                area=float(primary.face_areas[mask].sum()))
    tm["top"] = time.perf_counter() - t0
    info["timings_s"] = tm
    log.info("%s: %d faces, %.0f mm^2, delta %.2f mm (%s), %d relax rounds, %d dropped",
             name, int(mask.sum()), info["area"], delta, info["delta_source"], rounds, dropped)
    return GapCartilage.from_tops(layer, primary, secondary, np.flatnonzero(mask), verts, top,
                                  fi, p, info)
