"""Volumetric bone meshes whose footprint coincides with the cartilage base.

:func:`mesh_bone` takes a cleaned, closed bone surface and the ids of the faces under the
cartilage (the footprint), and returns a tet4 :class:`~cargen_fe.part.Part` with

* surface ``"footprint"``: exactly ``bone.faces[footprint]`` (same order) mapped to the
  Part's node ids, normals out of the bone. With TetGen (default) the footprint faces and
  their vertices are kept bit for bit, so the distance to the cartilage base is 0; with
  fTetWild the boundary faces nearest the footprint are used and their distance reported;
* node sets from the selectors given (``node_sets``: name -> ``selector(points,
  footprint_centroid)``; the joint's rules are in :mod:`cargen_fe.meshing.node_sets`).

The TetGen path: :func:`~cargen_fe.geometry.surface_repair.repair_surface` (self-intersections,
slivers, sharp creases, tiny edges, all outside the footprint) -> TetGen ``-pq1.5/10o/150Y``
in a child process -> :func:`~cargen_fe.meshing.optimize.improve_tets` (slivers TetGen left)
-> unused nodes dropped. The fTetWild path skips the repair.

When tets below the quality gate remain after the optimiser, the mesher does not stop but
refines and retries, each step taken only when fewer tets fail:

1. **refinement** (up to 5 rounds, for up to 2 % of the tets failing): the free surface
   around the failing tets is split by longest-edge bisection to triangles no larger than
   1.5 x the local wall thickness and at least halved
   (:func:`~cargen_fe.meshing.local_refine.refine_near_failures`; nothing moves, the guard
   is never split): a wall thinner than its triangles leaves only flat tets across it;
2. **fairing retries** (``retries`` times, default 3; only for a local defect: at most 50,
   or 0.1 % of the tets, up to 500, fail): the free surface around the failing tets (outside
   the guard) is flattened by harmonic fairing over 1, 2, 3 rings
   (``repair_surface(fair_vertices=...)``; near-touching sheets, dents and sharp spots, where
   finer triangles do not help), and TetGen runs again with other switches
   (``q1.4/10 o/140``, then ``q1.3/12 o/130``);
3. **cavities**: the few tets still below the gate get their cavity -- the failing tets and
   1, 2, 3 rings of tets around them -- re-meshed by TetGen with its boundary kept
   (:func:`~cargen_fe.meshing.cavity.remesh_cavities`; the surface does not change).

A mesh that passes at once is exactly what it was without these steps, so that a gate
failure means a bad input (a wall a fifth of its triangles' size thick), not an unlucky
mesh.

Examples
--------
>>> from cargen_fe.meshing.bone import mesh_bone   # doctest: +SKIP
>>> part = mesh_bone(bone, cartilage.footprint, "humerus_bone")  # doctest: +SKIP
>>> part.surfaces["footprint"].shape                            # doctest: +SKIP
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import MeshingError
from ..geometry.regions import face_rings
from ..geometry.surface_repair import RepairReport, repair_surface
from ..part import Part
from ..surface import Surface
from ..topology import boundary_faces, drop_unused, match_triangles
from .cavity import CavityReport, remesh_cavities
from .ftetwild_backend import FtetwildOptions
from .ftetwild_backend import tetrahedralize as ftetwild_tetrahedralize
from .local_refine import RefineReport, refine_near_failures
from .node_sets import footprint_centroid
from .optimize import ImproveReport, improve_tets
from .quality import QualityThresholds, failing_cells
from .tetgen_backend import TetgenOptions
from .tetgen_backend import tetrahedralize as tetgen_tetrahedralize

__all__ = ["BoneMeshResult", "mesh_bone", "mesh_bone_detailed", "NodeSelector"]

log = logging.getLogger(__name__)

#: Rounds of local surface refinement around tets below the gate (before any fairing).
REFINE_ROUNDS = 5

#: A node-set selector: (part points, footprint centroid) -> node ids.
NodeSelector = Callable[[np.ndarray, np.ndarray], np.ndarray]


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class BoneMeshResult:
    """A bone Part and what it took to make it."""

    part: Part
    backend: str
    footprint_distance: float  # mm, largest node distance footprint vs bone footprint
    seconds: Mapping[str, float]
    repair: RepairReport | None = None
    improve: ImproveReport | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    attempts: int = 1  # TetGen runs (1 + refinements and retries used)
    surface_moved: float = 0.0  # mm, largest move of a surface vertex by repair and retries
    cavities: CavityReport | None = None  # the last resort for tets below the gate
    refines: tuple[RefineReport, ...] = ()  # surface refinements around failing tets

    def summary(self) -> dict:
        out = {
            "part": self.part.name, "backend": self.backend, "nodes": self.part.n_points,
            "cells": self.part.n_cells, "footprint_faces": len(self.part.surfaces["footprint"]),
            "footprint_distance_mm": self.footprint_distance,
            "node_sets": {k: int(v.size) for k, v in self.part.node_sets.items()},
            "seconds": {k: round(v, 3) for k, v in self.seconds.items()},
            "notes": list(self.notes), "attempts": self.attempts,
            "surface_moved_mm": self.surface_moved,
        }
        if self.repair is not None:
            out["repair"] = self.repair.to_dict()
        if self.improve is not None:
            out["improve"] = self.improve.to_dict()
        if self.cavities is not None:
            out["cavities"] = self.cavities.to_dict()
        if self.refines:
            out["refinements"] = [r.to_dict() for r in self.refines]
        return out


def _q_bad(th: QualityThresholds) -> float:
    lim = [0.1]
    if th.min_scaled_jacobian is not None:
        lim.append(th.min_scaled_jacobian)
    sin_reg = np.sqrt(8.0) / 3.0
    if th.min_dihedral is not None:
        lim.append(np.sin(np.radians(th.min_dihedral)) / sin_reg)
    if th.max_dihedral is not None:
        lim.append(np.sin(np.radians(180.0 - th.max_dihedral)) / sin_reg)
    # aim a little above the gate, but never at an unreachable target (a strict gate would
    # make every tet "bad" and the optimiser crawl): TetGen meshes reach about 0.12-0.2
    return min(1.2 * max(lim), 0.25)


def _check_footprint(label: str, fp_tris: np.ndarray, tets: np.ndarray, n: int) -> None:
    """Every footprint triangle must be a boundary face, oriented out of the bone."""
    bf, _ = boundary_faces(tets, "tet4", n)
    idx, same = match_triangles(fp_tris, bf, n)
    if np.any(idx < 0):
        raise MeshingError(f"{label}: {int((idx < 0).sum())} footprint faces are not on the "
                           "mesh boundary")
    if not same.all():
        raise MeshingError(f"{label}: {int((~same).sum())} footprint faces point into the bone "
                           "(input surface orientation?)")


def _retry_options(base: TetgenOptions, attempt: int) -> TetgenOptions:
    """TetGen switches for retry ``attempt`` (1, 2, ...): other Steiner points inside."""
    if attempt == 1:
        return replace(base, min_ratio=min(base.min_ratio, 1.4),
                       opt_max_dihedral=min(base.opt_max_dihedral, 140.0))
    return replace(base, min_ratio=min(base.min_ratio, 1.3),
                   min_dihedral=max(base.min_dihedral, 12.0),
                   opt_max_dihedral=min(base.opt_max_dihedral, 130.0))


def _retry_limit(n_tets: int) -> int:
    """Most failing tets worth a retry: a local defect leaves a handful (the real hips that
    failed had 3-9); thousands mean a gate TetGen cannot reach, which fairing would not fix."""
    return max(50, min(500, n_tets // 1000))


def _refine_limit(n_tets: int) -> int:
    """Most failing tets worth a local refinement: up to 2 % of the tets (a thin flange
    leaves a few hundred of 40k)."""
    return max(500, n_tets // 50)


def _tetgen(surf: Surface, name: str, opts: TetgenOptions, timeout: float, isolate: bool,
            seconds: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    t1 = time.perf_counter()
    nodes, tets = tetgen_tetrahedralize(surf, name=name, options=opts, timeout=timeout,
                                        isolate=isolate)
    seconds["tetgen"] = seconds.get("tetgen", 0.0) + time.perf_counter() - t1
    return nodes, tets


def _improve(surf: Surface, fp_surf: np.ndarray, nodes: np.ndarray, tets: np.ndarray,
             th: QualityThresholds, seconds: dict[str, float]
             ) -> tuple[np.ndarray, np.ndarray, ImproveReport, np.ndarray]:
    t2 = time.perf_counter()
    nodes, tets, rep = improve_tets(nodes, tets, footprint=surf.faces[fp_surf],
                                    q_bad=_q_bad(th))
    seconds["improve"] = seconds.get("improve", 0.0) + time.perf_counter() - t2
    return nodes, tets, rep, failing_cells(nodes, tets, "tet4", th)


def _refine(surf: Surface, guard: np.ndarray, nodes: np.ndarray, tets: np.ndarray,
            bad: np.ndarray, seconds: dict[str, float]
            ) -> tuple[Surface, RefineReport] | None:
    t3 = time.perf_counter()
    got = refine_near_failures(surf, guard, nodes, tets, bad)
    seconds["refine"] = seconds.get("refine", 0.0) + time.perf_counter() - t3
    return got


def _tetgen_until_good(surf: Surface, fp_surf: np.ndarray, guard_surf: np.ndarray | None,
                       name: str, options: TetgenOptions, th: QualityThresholds,
                       retries: int, timeout: float, isolate: bool,
                       seconds: dict[str, float], notes: list[str],
                       cavities: list[CavityReport] | None = None,
                       refines: list[RefineReport] | None = None
                       ) -> tuple[Surface, np.ndarray, np.ndarray, np.ndarray, ImproveReport,
                                  int, float]:
    """TetGen + optimiser until no tet fails the gate.

    1. The tets below the gate after the optimiser: the surface refined around them
       (:func:`~cargen_fe.meshing.local_refine.refine_near_failures`: finer triangles where
       a wall is thinner than its triangles, nothing moved) and TetGen + optimiser again,
       taken only when fewer fail, up to :data:`REFINE_ROUNDS` times (reported in
       ``refines``).
    2. The free surface around them faired and TetGen with other switches (``retries``),
       each retry taken only when fewer fail.
    3. The tets still failing then (a handful) get their cavities re-meshed
       (:func:`~cargen_fe.meshing.cavity.remesh_cavities`, reported in ``cavities``).

    Returns the surface meshed, its footprint ids, nodes, tets, the optimiser's report, the
    number of TetGen runs and the largest surface move of the retries.
    """
    opts = options
    moved = 0.0
    attempt = 0
    refined = 0
    keep = guard_surf if guard_surf is not None else fp_surf
    nodes, tets = _tetgen(surf, name, opts, timeout, isolate, seconds)
    runs = 1
    nodes, tets, rep, bad = _improve(surf, fp_surf, nodes, tets, th, seconds)
    while len(bad) and refined < REFINE_ROUNDS and len(bad) <= _refine_limit(len(tets)):
        got = _refine(surf, keep, nodes, tets, bad, seconds)
        if got is None:
            break
        new_surf, rrep = got
        new_nodes, new_tets = _tetgen(new_surf, name, opts, timeout, isolate, seconds)
        runs += 1
        new_nodes, new_tets, new_rep, new_bad = _improve(new_surf, fp_surf, new_nodes,
                                                         new_tets, th, seconds)
        msg = (f"{name}: {len(bad)} tets below the quality gate after TetGen "
               f"{opts.switches()} and the optimiser; refinement {refined + 1}: "
               f"{rrep.summary()}; {len(new_bad)} left")
        if len(new_bad) >= len(bad):
            # finer triangles did not help (sheets that nearly touch): keep the surface as
            # it was and go on to the fairing retries
            notes.append(msg + " (not used)")
            log.info("%s", notes[-1])
            break
        refined += 1
        if refines is not None:
            refines.append(rrep)
        notes.append(msg)
        log.info("%s", msg)
        surf, nodes, tets, rep, bad = new_surf, new_nodes, new_tets, new_rep, new_bad
    best = None  # the mesh before a fairing retry, kept when the retry does not help
    while True:
        if best is not None and len(bad) >= len(best[5]):
            notes.append(f"{name}: retry {attempt} left {len(bad)} tets below the gate (not "
                         f"fewer than {len(best[5])}): not used")
            log.info("%s", notes[-1])
            surf, fp_surf, nodes, tets, rep, bad, moved = best
            attempt = retries
        if not len(bad) or attempt >= retries or len(bad) > _retry_limit(len(tets)):
            # (many failing tets: the gate is out of TetGen's reach, not a local defect)
            if len(bad) and len(bad) <= _retry_limit(len(tets)) and cavities is not None:
                # a handful left after the retries: re-mesh their cavities (surface kept)
                t3 = time.perf_counter()
                nodes, tets, crep = remesh_cavities(nodes, tets, th, name=name)
                seconds["cavities"] = time.perf_counter() - t3
                cavities.append(crep)
                msg = (f"{name}: {len(bad)} tets below the quality gate after "
                       f"{runs} TetGen run(s): {crep.summary()}")
                log.warning(msg)
                notes.append(msg)
            return surf, fp_surf, nodes, tets, rep, runs, moved
        best = (surf, fp_surf, nodes, tets, rep, bad, moved)
        attempt += 1
        # the surface vertices of the failing tets (TetGen -Y keeps the input points first)
        verts = np.unique(tets[bad])
        verts = verts[verts < surf.n_points]
        msg = (f"{name}: {len(bad)} tets below the quality gate after TetGen {opts.switches()}"
               f"; retry {attempt} of {retries}")
        if guard_surf is not None and len(verts):
            locked = np.zeros(surf.n_points, dtype=bool)
            locked[surf.faces[guard_surf].ravel()] = True
            verts = verts[~locked[verts]]
            if len(verts):
                rr = repair_surface(surf, guard_surf, fair_vertices=verts, fair_rings=attempt,
                                    name=name)
                moved = max(moved, rr.report.max_displacement)
                surf, fp_surf, guard_surf = rr.surface, rr.face_map[fp_surf], rr.protected
                msg += (f": faired {len(verts)} surface vertices and their {attempt} "
                        f"ring(s) (max move {rr.report.max_displacement:.3f} mm)")
        opts = _retry_options(options, attempt)
        msg += f", TetGen {opts.switches()}"
        log.warning(msg)
        notes.append(msg)
        nodes, tets = _tetgen(surf, name, opts, timeout, isolate, seconds)
        runs += 1
        nodes, tets, rep, bad = _improve(surf, fp_surf, nodes, tets, th, seconds)


def mesh_bone_detailed(bone: Surface, footprint: np.ndarray, name: str, role: str = "bone", *,
                       backend: str = "tetgen",
                       tetgen: TetgenOptions | None = None,
                       ftetwild: FtetwildOptions | None = None, repair: bool = True,
                       guard_rings: int = 1, timeout: float | None = None,
                       thresholds: QualityThresholds | None = None,
                       node_sets: Mapping[str, NodeSelector] | None = None,
                       isolate: bool = True, retries: int = 3) -> BoneMeshResult:
    """Like :func:`mesh_bone` but also returns the repair/optimisation reports and timings."""
    t0 = time.perf_counter()
    seconds: dict[str, float] = {}
    notes: list[str] = []
    fp = np.asarray(footprint, dtype=np.int64).ravel()
    if not len(fp):
        raise MeshingError(f"{name}: empty footprint")
    if fp.min() < 0 or fp.max() >= bone.n_faces:
        raise MeshingError(f"{name}: footprint face ids outside 0..{bone.n_faces - 1}")
    if len(np.unique(fp)) != len(fp):
        raise MeshingError(f"{name}: footprint has repeated face ids")
    if not bone.is_closed:
        raise MeshingError(f"{name}: bone surface is not closed "
                           f"({len(bone.boundary_edges)} boundary edges); clean it first")
    th = thresholds or QualityThresholds()
    fp_center = footprint_centroid(bone, fp)
    rep_repair = None
    attempts, moved = 1, 0.0
    cavities: list[CavityReport] = []
    refines: list[RefineReport] = []
    if backend == "tetgen":
        surf, fp_surf, guard_surf = bone, fp, None
        if repair:
            guard = face_rings(bone, fp, guard_rings)
            rr = repair_surface(bone, guard, name=name)
            surf, fp_surf, rep_repair = rr.surface, rr.face_map[fp], rr.report
            guard_surf = rr.protected
            moved = rep_repair.max_displacement
            seconds["repair"] = time.perf_counter() - t0
        surf, fp_surf, nodes, tets, rep_opt, attempts, moved_retry = _tetgen_until_good(
            surf, fp_surf, guard_surf, name, tetgen or TetgenOptions(), th, retries,
            timeout or 300.0, isolate, seconds, notes, cavities, refines)
        moved = max(moved, moved_retry)
        locked = surf.faces[fp_surf]
    elif backend == "ftetwild":
        t1 = time.perf_counter()
        nodes, tets = ftetwild_tetrahedralize(bone, name=name, options=ftetwild,
                                              timeout=timeout or 1800.0, isolate=isolate)
        seconds["ftetwild"] = time.perf_counter() - t1
        locked = None
        t2 = time.perf_counter()
        nodes, tets, rep_opt = improve_tets(nodes, tets, footprint=locked, q_bad=_q_bad(th))
        seconds["improve"] = time.perf_counter() - t2
    else:
        raise MeshingError(f"{name}: unknown backend {backend!r} (tetgen or ftetwild)")
    nodes, tets, remap = drop_unused(nodes, tets)
    if backend == "tetgen":
        fp_tris = remap[locked]
        if np.any(fp_tris < 0):
            raise MeshingError(f"{name}: footprint vertices were dropped from the mesh")
        _check_footprint(name, fp_tris, tets, len(nodes))
        dist = float(np.max(np.linalg.norm(nodes[fp_tris] - bone.points[bone.faces[fp]],
                                           axis=2)))
    else:
        fp_tris, dist = _nearest_footprint(bone, fp, nodes, tets)
        notes.append("fTetWild rebuilt the surface: footprint is the boundary faces nearest "
                     f"the bone footprint (max node distance {dist:.3g} mm)")
    sets: dict[str, np.ndarray] = {}
    for k, sel in (node_sets or {}).items():
        sets[k] = np.asarray(sel(nodes, fp_center), dtype=np.int64)
    for k, v in sets.items():
        if not len(v):
            raise MeshingError(f"{name}: node set {k!r} is empty")
    part = Part(name, role, nodes, tets, "tet4", {"footprint": fp_tris}, sets)
    seconds["total"] = time.perf_counter() - t0
    if dist > 1e-3:
        log.warning("%s: footprint is %.3g mm from the cartilage base", name, dist)
    log.info("%s: %d nodes, %d tets, footprint %d faces (distance %.3g mm), %s", name,
             part.n_points, part.n_cells, len(fp_tris), dist,
             ", ".join(f"{k} {v.size} nodes" for k, v in sets.items()) or "no node sets")
    return BoneMeshResult(part, backend, dist, seconds, rep_repair, rep_opt, tuple(notes),
                          attempts, moved, cavities[-1] if cavities else None, tuple(refines))


def _nearest_footprint(bone: Surface, fp: np.ndarray, nodes: np.ndarray,
                       tets: np.ndarray) -> tuple[np.ndarray, float]:
    """Boundary faces whose nearest bone face is a footprint face, and their distance."""
    import igl

    bf, _ = boundary_faces(tets, "tet4", len(nodes))
    cen = nodes[bf].mean(axis=1)
    _, idx, _ = igl.point_mesh_squared_distance(cen, bone.points, bone.faces)
    in_fp = np.zeros(bone.n_faces, dtype=bool)
    in_fp[fp] = True
    sel = bf[in_fp[np.asarray(idx, dtype=np.int64)]]
    if not len(sel):
        raise MeshingError(f"{bone.name}: no boundary face of the fTetWild mesh lies on the "
                           "footprint")
    sub, _ = bone.submesh(fp)
    vid = np.unique(sel)
    d2, _, _ = igl.point_mesh_squared_distance(nodes[vid], sub.points, sub.faces)
    return sel, float(np.sqrt(np.max(d2)))


def mesh_bone(bone: Surface, footprint: np.ndarray, name: str, role: str = "bone", *,
              backend: str = "tetgen",
              tetgen: TetgenOptions | None = None, ftetwild: FtetwildOptions | None = None,
              repair: bool = True, guard_rings: int = 1, timeout: float | None = None,
              thresholds: QualityThresholds | None = None,
              node_sets: Mapping[str, NodeSelector] | None = None,
              isolate: bool = True, retries: int = 3) -> Part:
    """Tetrahedral mesh of a bone with its cartilage footprint as a named surface.

    Parameters
    ----------
    bone : Surface
        Cleaned, closed, outward-oriented bone surface (mm).
    footprint : (f,) int
        Ids into ``bone.faces`` covered by the cartilage.
    name : str
        Part name (``<bone>_bone``).
    role : str
        Material role.
    backend : {"tetgen", "ftetwild"}
    tetgen, ftetwild : options, optional
    repair : bool
        Repair the surface outside the footprint before TetGen (needed for the shared hip).
    guard_rings : int
        Rings of faces around the footprint the repair leaves alone too, so the bone next to
        the cartilage rim (0.1 mm thin) keeps its shape exactly.
    timeout : float, optional
        Mesher time limit in s (default 300 for TetGen, 1800 for fTetWild).
    thresholds : QualityThresholds, optional
        The gate the optimiser aims at (it works on tets below 1.2 x the gate).
    node_sets : mapping of str to callable, optional
        Node sets: ``selector(points, footprint_centroid) -> ids`` (see
        :mod:`cargen_fe.meshing.node_sets`).
    isolate : bool
        Run the mesher in a child process (time limit, crash safety).
    retries : int
        TetGen retries (with surface fairing around the failing tets and other switches)
        while tets fail the quality gate ``thresholds`` (see the module docstring).

    Returns
    -------
    Part
        tet4, surfaces ``{"footprint"}``, the node sets asked for.

    Raises
    ------
    MeshingError
        Bad footprint, open surface, mesher failure or timeout, footprint not kept.
    """
    return mesh_bone_detailed(bone, footprint, name, role, backend=backend, tetgen=tetgen,
                              ftetwild=ftetwild, repair=repair, guard_rings=guard_rings,
                              timeout=timeout, thresholds=thresholds, node_sets=node_sets,
                              isolate=isolate, retries=retries).part
