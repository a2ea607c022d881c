"""Folds of a layer's closed surface over a clean bone: resolved, not passed on.

A layer's articulating surface is its base - the bone's own triangles - offset along
smoothed normals (:mod:`.sides`). The local repair of the bone (:mod:`.bone_repair`) leaves a
bone free of self-intersections, folds and slivers, but a bone may still overhang: the lip of
an osteophyte or a segmentation's undercut, where the bone's faces turn away from the
smoothed normal. There the offset goes into the bone and the articulating surface crosses
the base: the closed surface intersects itself although the bone is clean (the ledge of
``tests/defect_bones.py``).

:func:`resolve_folds` finds the pairs of the closed surface that involve an articulating or
rim-wall face (exact test, confirmed in rational arithmetic) and, round by round, on the
base vertices of those faces and up to :data:`GROW_RINGS` rings around them:

1. turns the extrusion direction of every vertex not seen from all its footprint faces (the
   cosine with one of their normals below :data:`MIN_COS`) to the direction seen best from
   all of them (:func:`best_directions`: the largest smallest cosine);
2. from the second round on, halves their thickness (never below :data:`MIN_THICKNESS`).

Where that is not enough - a crease of the bone so sharp that no direction is seen from all
the faces around a vertex, so that any thickness crosses - it returns the footprint faces
there (those of such vertices among the pairs left, or of every vertex of the pairs left
when none is, and :data:`DROP_RINGS` rings around them): the layer cannot be extruded over
them, and the caller builds it again without them
(:func:`~cargen_fe.cartilage.generate.generate_cartilage`). The bone never changes, and a
layer without such pairs is returned as it is.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from ..geometry.exact import confirm_pairs
from ..geometry.intersect import intersecting_pairs
from ..records import Record
from ..topology import grow_rings, vertex_adjacency
from .model import Cartilage

__all__ = ["FoldReport", "resolve_folds", "fold_pairs", "best_directions", "MIN_COS",
           "MIN_THICKNESS", "ROUNDS", "GROW_RINGS", "DROP_RINGS"]

log = logging.getLogger(__name__)

#: An extrusion direction is seen from a face when its cosine with the face's normal is at
#: least this.
MIN_COS = 0.2
#: No thickness is halved below this (mm).
MIN_THICKNESS = 0.05
#: Rounds of turning and lowering (the thickness halved up to ``ROUNDS - 1`` times).
ROUNDS = 6
#: The vertices turned and lowered grow by a ring a round, up to this many rings.
GROW_RINGS = 2
#: Rings of vertices around those of the pairs left whose faces are dropped.
DROP_RINGS = 1
#: Iterations of the min-norm point search in :func:`best_directions`.
_ITERATIONS = 100


@dataclass(frozen=True)
class FoldReport(Record):
    """What :func:`resolve_folds` changed.

    Attributes
    ----------
    name : str
        The layer.
    pairs_before : int
        Face pairs of the closed surface that crossed (involving an articulating or wall
        face).
    rounds : int
    vertices_turned, vertices_lowered : int
        Footprint vertices whose extrusion direction was turned, whose thickness was lowered.
    max_turn : float
        The largest turn of a direction (degrees).
    min_thickness : float
        The smallest thickness of the layer after (mm).
    where : list of float
        Near where the first pair was (mm).
    pairs_left : int
        Pairs left after the rounds.
    faces_dropped : int
        Footprint faces over which no offset is possible, which the caller drops.
    """

    name: str
    pairs_before: int
    rounds: int
    vertices_turned: int
    vertices_lowered: int
    max_turn: float
    min_thickness: float
    where: list[float]
    pairs_left: int = 0
    faces_dropped: int = 0

    @property
    def changed(self) -> bool:
        """True when a direction, a thickness or the footprint changed."""
        return bool(self.vertices_turned or self.vertices_lowered or self.faces_dropped)

    def summary(self) -> str:
        """One line of what changed."""
        out = (f"{self.name}: {self.pairs_before} face pairs of the closed surface crossed "
               f"near {self.where} mm; {self.vertices_turned} extrusion directions turned "
               f"(up to {self.max_turn:.0f} deg), {self.vertices_lowered} vertices lowered "
               f"(to {self.min_thickness:.2f} mm) in {self.rounds} rounds")
        if self.pairs_left:
            out += (f"; {self.pairs_left} pairs left: {self.faces_dropped} footprint faces "
                    "there dropped")
        return out


def fold_pairs(c: Cartilage) -> np.ndarray:
    """(k, 2) int: face pairs of the closed surface that intersect and involve an
    articulating or rim-wall face (exact, in ``c.closed_surface``'s face ids)."""
    s = c.closed_surface
    pairs = intersecting_pairs(s.points, s.faces, exclude_shared=False,
                               only=np.arange(len(c.faces), s.n_faces))
    if len(pairs):
        pairs = pairs[confirm_pairs(s.points, s.faces, pairs)]
    return pairs


def best_directions(c: Cartilage, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The direction seen best from all the footprint faces of each vertex.

    The unit vector whose smallest cosine with the normals of the vertex's footprint faces
    is largest is the min-norm point of their convex hull, normalised, and that cosine is
    its length (zero or less: no direction is seen from all of them). The point is found by
    Frank-Wolfe iterations with exact line search.

    Parameters
    ----------
    c : Cartilage
    vertices : (k,) int
        Local ids of footprint vertices.

    Returns
    -------
    directions : (k, 3) float
        Unit vectors (the area-weighted normal where no direction is seen from all faces).
    cosines : (k,) float
        Their smallest cosine with a face normal of the vertex.
    """
    fn = c.bone.face_normals[c.footprint]
    fa = c.bone.face_areas[c.footprint]
    dirs = np.zeros((len(vertices), 3))
    cos = np.zeros(len(vertices))
    for i, v in enumerate(np.asarray(vertices, dtype=np.int64)):
        at = np.flatnonzero((c.faces == v).any(axis=1))
        n = fn[at]
        x = (n * fa[at, None]).sum(axis=0) / fa[at].sum()
        for _ in range(_ITERATIONS):
            s = n[int(np.argmin(n @ x))]  # the hull's vertex farthest against x
            d = s - x
            dd = float(d @ d)
            if dd < 1e-30:
                break
            t = float(np.clip(-(x @ d) / dd, 0.0, 1.0))
            if t <= 0.0:
                break
            x = x + t * d
        length = float(np.linalg.norm(x))
        own = (n * fa[at, None]).sum(axis=0)
        dirs[i] = x / length if length > 1e-12 else own / max(np.linalg.norm(own), 1e-300)
        cos[i] = float((n @ dirs[i]).min())
    return dirs, cos


def _worst_cosines(c: Cartilage) -> np.ndarray:
    """(p,) the smallest cosine between each vertex's extrusion direction and the normal of
    one of its footprint faces."""
    fn = c.bone.face_normals[c.footprint]
    worst = np.full(len(c.vertices), 1.0)
    for k in range(3):
        np.minimum.at(worst, c.faces[:, k], np.einsum("ij,ij->i", fn, c.normals[c.faces[:, k]]))
    return worst


def _pair_vertices(c: Cartilage, pairs: np.ndarray) -> np.ndarray:
    """(p,) bool: the base vertices of the faces of ``pairs`` (top vertex ``i + p`` is base
    vertex ``i``)."""
    p = len(c.vertices)
    sel = np.zeros(p, dtype=bool)
    sel[np.unique(c.closed_surface.faces[pairs.ravel()]) % p] = True
    return sel


def resolve_folds(c: Cartilage, *, rounds: int | None = None
                  ) -> tuple[Cartilage, FoldReport, np.ndarray]:
    """``c`` with its closed surface free of folds where turning and lowering the
    articulating surface can free it (see the module docstring).

    Parameters
    ----------
    c : Cartilage
    rounds : int, optional
        Default :data:`ROUNDS`.

    Returns
    -------
    Cartilage
        ``c`` itself when nothing crosses.
    FoldReport
    drop : (k,) int
        Bone face ids of footprint faces over which no offset is possible (empty when every
        pair was resolved): the caller builds the layer again without them.
    """
    rounds = ROUNDS if rounds is None else rounds
    none = np.zeros(0, dtype=np.int64)
    pairs = fold_pairs(c)
    if not len(pairs):
        return c, FoldReport(c.name, 0, 0, 0, 0, 0.0, float(c.thickness.min()), []), none
    s = c.closed_surface
    first = np.round(s.points[s.faces[pairs[0]]].reshape(-1, 3).mean(axis=0), 1).tolist()
    n0, p = len(pairs), len(c.vertices)
    adj = vertex_adjacency(c.faces, p)
    turned = np.zeros(p, dtype=bool)
    lowered = np.zeros(p, dtype=bool)
    unseen = np.zeros(p, dtype=bool)
    out = c
    rnd = 0
    for rnd in range(1, rounds + 1):
        sel = grow_rings(adj, _pair_vertices(out, pairs), min(rnd - 1, GROW_RINGS))
        normals = out.normals.copy()
        turn = np.flatnonzero(sel & (_worst_cosines(out) < MIN_COS))
        if len(turn):
            best, cos = best_directions(out, turn)
            normals[turn] = best
            unseen[turn[cos <= 0.0]] = True
            turned[turn] = True
        thickness = out.thickness.copy()
        if rnd > 1:
            low = sel & (thickness > MIN_THICKNESS)
            thickness[low] = np.maximum(0.5 * thickness[low], MIN_THICKNESS)
            lowered |= low
        out = replace(out, normals=normals, thickness=thickness)
        pairs = fold_pairs(out)
        if not len(pairs):
            break
    drop = none
    if len(pairs):
        sel = _pair_vertices(out, pairs)
        if (sel & unseen).any():
            sel &= unseen
        sel = grow_rings(adj, sel, DROP_RINGS)
        drop = np.asarray(c.footprint)[sel[c.faces].any(axis=1)]
    cosang = np.clip(np.einsum("ij,ij->i", c.normals[turned], out.normals[turned]), -1.0, 1.0)
    rep = FoldReport(c.name, n0, rnd, int(turned.sum()), int(lowered.sum()),
                     float(np.degrees(np.arccos(cosang)).max(initial=0.0)),
                     float(out.thickness.min()), first, len(pairs), len(drop))
    log.info("folds: %s", rep.summary())
    return out, rep, drop
