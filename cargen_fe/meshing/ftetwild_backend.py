"""Tetrahedralise any triangle soup with fTetWild (PyPI ``pytetwild``).

When to use it
--------------
fTetWild is robust where TetGen refuses: self-intersections, slivers, small holes,
non-manifold input. It returns well-shaped tets without any repair step. The price:

* it **rebuilds the surface** inside an envelope of ``epsilon`` x the bounding-box diagonal
  (about 0.1 mm on a bone at the default), so a bone's footprint no longer coincides
  with the cartilage base: :func:`cargen_fe.meshing.bone.mesh_bone` then picks the boundary
  faces closest to the footprint and reports their distance, and FEBio's tied contact must
  bridge that gap (its search radius must exceed it);
* it is **slow**: minutes per real bone, more on a busy machine (measured in
  ``docs/explanation/meshing.md``). Give it a generous ``timeout``.

Every tet fTetWild returns has a negative signed volume by the right-hand rule; they are
reoriented here. Prefer TetGen (:mod:`cargen_fe.meshing.tetgen_backend`) whenever the
repair succeeds.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..records import Record
from ..surface import Surface
from ..topology import drop_unused
from ._child import as_mesh, tetrahedralize_in_child

__all__ = ["FtetwildOptions", "tetrahedralize"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FtetwildOptions(Record):
    """fTetWild settings.

    Parameters
    ----------
    edge_length_fac : float
        Target edge length as a fraction of the bounding-box diagonal (default 0.05).
    edge_length_abs : float or None
        Absolute target edge length in mm (overrides ``edge_length_fac``).
    epsilon : float
        Envelope size relative to the bounding-box diagonal (surface deviation).
    optimize : bool
        Run fTetWild's quality optimisation.
    num_threads : int
        0 = all cores.
    """

    edge_length_fac: float = 0.05
    edge_length_abs: float | None = None
    epsilon: float = 1e-3
    optimize: bool = True
    num_threads: int = 0


def _run_ftetwild(points: np.ndarray, faces: np.ndarray, opts: dict) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    import pytetwild

    kw = dict(edge_length_fac=opts["edge_length_fac"], epsilon=opts["epsilon"],
              optimize=opts["optimize"], num_threads=opts["num_threads"], quiet=True)
    if opts["edge_length_abs"]:
        kw["edge_length_abs"] = opts["edge_length_abs"]
    # writable C-contiguous copies: the binding rejects read-only arrays
    nodes, tets = pytetwild.tetrahedralize(np.array(points, dtype=np.float64, order="C"),
                                           np.array(faces, dtype=np.int32, order="C"), **kw)
    return as_mesh(nodes, tets)


def tetrahedralize(surface: Surface, *, name: str | None = None,
                   options: FtetwildOptions | None = None, timeout: float = 1800.0,
                   isolate: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Mesh the inside of a surface with fTetWild in a child process.

    Parameters
    ----------
    surface : Surface
    name : str, optional
        Part name for messages.
    options : FtetwildOptions, optional
    timeout : float
        Seconds; a hang becomes a :class:`~cargen_fe.errors.MeshingError`.
    isolate : bool
        Run in a child process (default).

    Returns
    -------
    nodes : (n, 3) float
    tets : (k, 4) int
        Positively oriented, unused nodes removed.

    Raises
    ------
    MeshingError
        On timeout, crash, error or an empty result.
    """
    label = name or surface.name
    opts = options or FtetwildOptions()
    nodes, tets, flipped = tetrahedralize_in_child(
        _run_ftetwild, surface.points, surface.faces, opts.to_dict(), label=label,
        tool="fTetWild", timeout=timeout, isolate=isolate)
    nodes, tets, _ = drop_unused(nodes, tets)
    log.info("%s: fTetWild: %d nodes, %d tets (%d reoriented)", label, len(nodes), len(tets),
             flipped)
    return nodes, tets
