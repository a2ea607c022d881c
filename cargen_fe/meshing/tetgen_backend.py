"""Tetrahedralise a closed surface with TetGen (PyPI ``tetgen``), surface kept exactly.

When to use which backend
-------------------------
**TetGen** (this module, the default for bones) is fast (2-5 s per shared-hip bone) and with
``preserve_surface=True`` (switch ``Y``) keeps every input triangle and vertex bit for bit,
so the bone's footprint coincides exactly with the cartilage base (distance 0) and tied
contact is exact. It needs a clean input: no self-intersections (run
:func:`cargen_fe.geometry.surface_repair.repair_surface` first) and no sliver triangles; its quality
switch bounds the radius-edge ratio but leaves slivers, so the result goes through
:func:`cargen_fe.meshing.optimize.improve_tets` (done by :func:`cargen_fe.meshing.bone.mesh_bone`).

**fTetWild** (:mod:`cargen_fe.meshing.ftetwild_backend`) accepts anything (self-intersecting,
non-manifold, with holes) and returns well-shaped tets, but it rebuilds the surface (within
an envelope of ``epsilon`` x the bounding-box diagonal), so the footprint no longer
coincides with the cartilage base, and it is slow here (110-160 s per bone on an idle
2-core machine, over 1,000 s when busy). Use it when the repair fails or for bones from
other segmentations that TetGen refuses.

Sizes grow away from the surface by TetGen's own grading (the radius-edge bound does not
force small interior tets); ``max_volume`` caps the largest tet if wanted.

Examples
--------
>>> from cargen_fe.meshing.tetgen_backend import tetrahedralize
>>> import numpy as np
>>> from cargen_fe.surface import Surface
>>> p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.]])
>>> f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
>>> nodes, tets = tetrahedralize(Surface(p, f), name="tet", timeout=60)
>>> bool((nodes[:4] == p).all()), tets.shape[1]
(True, 4)
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import MeshingError
from ..records import Record
from ..surface import Surface
from ._child import as_mesh, tetrahedralize_in_child

__all__ = ["TetgenOptions", "tetrahedralize"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TetgenOptions(Record):
    """TetGen settings (see the TetGen manual for the switches).

    Parameters
    ----------
    min_ratio : float
        Radius-edge ratio bound (switch ``q``), > 1; smaller gives better but more tets.
    min_dihedral : float
        Dihedral bound in degrees passed with ``q`` (TetGen treats it as a target).
    opt_max_dihedral : float
        Target of TetGen's own optimisation for the largest dihedral angle (switch ``o/``;
        TetGen's default 177; the docs' explanation/meshing measures 150).
    max_volume : float or None
        Largest tet volume in mm^3 (switch ``a``), None for no limit.
    preserve_surface : bool
        Switch ``Y``: no Steiner points on the boundary, input triangles kept exactly.
    steiner_left : int
        Limit on Steiner points (-1 unlimited).
    """

    min_ratio: float = 1.5
    min_dihedral: float = 10.0
    opt_max_dihedral: float = 150.0
    max_volume: float | None = None
    preserve_surface: bool = True
    steiner_left: int = 1_000_000


    def switches(self) -> str:
        """The equivalent command-line switches (for logs)."""
        s = f"pq{self.min_ratio:g}/{self.min_dihedral:g}o/{self.opt_max_dihedral:g}"
        if self.max_volume:
            s += f"a{self.max_volume:g}"
        if self.preserve_surface:
            s += "Y"
        return s


def _run_tetgen(points: np.ndarray, faces: np.ndarray, opts: dict) -> tuple[np.ndarray, np.ndarray]:
    import tetgen

    tg = tetgen.TetGen(np.array(points, dtype=np.float64), np.array(faces, dtype=np.int32))
    kw = dict(plc=True, quality=True, nobisect=opts["preserve_surface"],
              minratio=opts["min_ratio"], mindihedral=opts["min_dihedral"],
              optmaxdihedral=opts["opt_max_dihedral"], steinerleft=opts["steiner_left"],
              quiet=False, verbose=0)
    if opts["max_volume"]:  # switch a: the wrapper ignores maxvolume without fixedvolume
        kw.update(fixedvolume=True, maxvolume=opts["max_volume"])
    out = tg.tetrahedralize(**kw)
    return as_mesh(out[0], out[1])


def tetrahedralize(surface: Surface, *, name: str | None = None,
                   options: TetgenOptions | None = None, timeout: float = 300.0,
                   isolate: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Mesh the inside of a closed surface with TetGen in a child process.

    Parameters
    ----------
    surface : Surface
        Closed, outward-oriented, free of self-intersections.
    name : str, optional
        Part name for messages (defaults to ``surface.name``).
    options : TetgenOptions, optional
    timeout : float
        Seconds; a hang becomes a :class:`~cargen_fe.errors.MeshingError`.
    isolate : bool
        Run in a child process (default). False runs in-process (debugging).

    Returns
    -------
    nodes : (n, 3) float
        With ``preserve_surface`` the first ``surface.n_points`` rows are exactly
        ``surface.points``.
    tets : (k, 4) int
        Positively oriented (``(b-a)·((c-a)×(d-a)) > 0``).

    Raises
    ------
    MeshingError
        On timeout, crash, TetGen error (for example "input surface mesh contain
        self-intersections"), an empty result, or moved input points.
    """
    label = name or surface.name
    opts = options or TetgenOptions()
    if not surface.is_closed:
        n_open = len(surface.boundary_edges)
        raise MeshingError(f"{label}: TetGen needs a closed surface; {n_open} boundary edges")
    nodes, tets, flipped = tetrahedralize_in_child(
        _run_tetgen, surface.points, surface.faces, opts.to_dict(), label=label,
        tool="TetGen", timeout=timeout, isolate=isolate)
    if flipped:
        log.debug("%s: TetGen: reoriented %d tets", label, flipped)
    if opts.preserve_surface:
        n = surface.n_points
        if len(nodes) < n or not np.array_equal(nodes[:n], surface.points):
            raise MeshingError(f"{label}: TetGen moved or dropped input vertices despite -Y "
                               "(duplicate vertices in the input?)")
    log.info("%s: TetGen %s: %d nodes, %d tets", label, opts.switches(), len(nodes), len(tets))
    return nodes, tets
