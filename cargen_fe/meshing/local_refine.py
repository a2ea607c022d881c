"""A finer bone surface where TetGen left tets below the quality gate.

TetGen with ``-Y`` keeps the bone's surface triangles, and its Steiner points go inside: a
wall thinner than its triangles (a flange or cortical shell a third of an edge thick)
leaves only flat tets across it, which no flip or interior vertex move can lift, and neither
can a fold of the surface into a crevice narrower than an edge. :func:`refine_near_failures`
splits the surface's edges around the failing tets (every face within two of their longest
edges) by longest-edge bisection (:func:`~cargen_fe.geometry.refine.split_long_edges`): to
at most :data:`WALL_RATIO` times the local wall thickness, and to at most
:data:`EDGE_FRACTION` of the local edge length (at least one bisection), never below
:data:`FLOOR` of the bone's median edge. The surface does not move (midpoints lie on their
edges), the guard (the footprint and a ring) is never split, and the ids of the input's
faces and vertices are kept, so the footprint is found as before. TetGen then runs again on
the finer surface.

:func:`~cargen_fe.meshing.bone.mesh_bone` takes a refinement only when fewer tets fail; what
it does on thin walls is measured in the docs (explanation/meshing).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.refine import split_long_edges
from ..geometry.sizing import local_edge_length, wall_thickness
from ..records import Record
from ..surface import Surface

__all__ = ["RefineReport", "refine_near_failures", "thin_wall_tets", "WALL_RATIO",
           "EDGE_FRACTION", "FLOOR", "THIN"]

log = logging.getLogger(__name__)

#: Edges near failing tets at most this multiple of the local wall thickness.
WALL_RATIO = 1.5
#: ... and at most this fraction of the local edge length (one bisection at least).
EDGE_FRACTION = 0.6
#: ... but never shorter than this fraction of the bone's median edge.
FLOOR = 0.1
#: Faces within this many of the failing tets' longest edges are refined.
REACH = 2.0
#: A tet is across a thin wall when one of its surface vertices lies on a wall thinner than
#: this fraction of the tet's longest edge.
THIN = 0.5


@dataclass(frozen=True)
class RefineReport(Record):
    """What :func:`refine_near_failures` did (lengths in mm)."""

    failing_tets: int
    faces_in_reach: int
    splits: int
    faces_before: int
    faces_after: int
    thinnest_wall: float
    shortest_target: float

    def summary(self) -> str:
        return (f"{self.splits} surface edges split near {self.failing_tets} tets below the "
                f"gate ({self.faces_before} -> {self.faces_after} faces; walls down to "
                f"{self.thinnest_wall:.2f} mm, edges to {self.shortest_target:.2f} mm)")


def _longest_edges(x: np.ndarray) -> np.ndarray:
    """(t,) float: the longest edge of tets given as corner coordinates (t, 4, 3)."""
    return np.linalg.norm(x[:, [0, 0, 0, 1, 1, 2]] - x[:, [1, 2, 3, 2, 3, 3]],
                          axis=2).max(axis=1)


def thin_wall_tets(surface: Surface, nodes: np.ndarray, tets: np.ndarray, bad: np.ndarray
                   ) -> np.ndarray:
    """(k,) int: those of the tets ``bad`` that lie across a wall thinner than their edges
    (a surface vertex of theirs on a wall thinner than :data:`THIN` of their longest edge).

    The surface's vertices are the mesh's first nodes (TetGen ``-Y``). These are the tets no
    optimiser lifts (how many on real and phantom bones: the docs, explanation/meshing).
    """
    bad = np.asarray(bad, dtype=np.int64)
    if not len(bad):
        return bad
    t = tets[bad]
    on = t < surface.n_points
    verts = np.unique(t[on])
    if not len(verts):
        return bad[:0]
    thick = np.full(surface.n_points, np.inf)
    thick[verts] = wall_thickness(surface, vertices=verts)
    wall = np.where(on, thick[np.minimum(t, surface.n_points - 1)], np.inf).min(axis=1)
    return bad[wall < THIN * _longest_edges(nodes[t])]


def refine_near_failures(surface: Surface, guard: np.ndarray | None, nodes: np.ndarray,
                         tets: np.ndarray, bad: np.ndarray
                         ) -> tuple[Surface, RefineReport] | None:
    """The surface with its edges split around the tets ``bad`` (see the module docstring).

    Parameters
    ----------
    surface : Surface
        The closed surface TetGen meshed (its vertices are the mesh's first nodes).
    guard : (g,) int, optional
        Faces never split (the footprint and a ring).
    nodes : (k, 3) float
    tets : (t, 4) int
    bad : (b,) int
        The tets below the gate.

    Returns
    -------
    (Surface, RefineReport) or None
        None when no edge there could be split (all guarded, or already fine enough).
    """
    if not len(bad):
        return None
    x = nodes[tets[bad]]
    centres = x.mean(axis=1)
    longest = _longest_edges(x)
    d, i = cKDTree(centres).query(surface.face_centroids)
    near = d <= REACH * longest[np.minimum(i, len(bad) - 1)]
    if guard is not None and len(guard):
        near[np.asarray(guard, dtype=np.int64)] = False
    if not near.any():
        return None
    verts = np.unique(surface.faces[near])
    thick = wall_thickness(surface, vertices=verts)
    floor = FLOOR * float(np.median(surface.edge_lengths))
    size = np.full(surface.n_points, np.inf)
    size[verts] = np.maximum(np.minimum(WALL_RATIO * thick, EDGE_FRACTION * local_edge_length(
        surface)[verts]), floor)
    r = split_long_edges(surface, size, near)
    if not r.splits:
        return None
    rep = RefineReport(len(bad), int(near.sum()), r.splits, surface.n_faces,
                       r.surface.n_faces, float(thick.min()), float(size[verts].min()))
    log.info("%s: %s", surface.name, rep.summary())
    return r.surface, rep
