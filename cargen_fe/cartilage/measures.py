"""Measures of generated cartilage: coverage, thickness, volume, contact area, gap."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.distance import SurfaceDistance
from ..records import Record
from .model import Cartilage

__all__ = ["CartilageMeasures", "cartilage_measures", "contact_area", "format_table"]


@dataclass(frozen=True)
class CartilageMeasures(Record):
    """Per-cartilage measures (mm, mm^2, mm^3).

    ``mean_thickness`` is area-weighted over the footprint (independent of the mesh);
    ``mean_thickness_vertex`` is the plain mean over footprint vertices, the research
    code's definition.
    """

    name: str
    coverage_area: float
    mean_thickness: float
    mean_thickness_vertex: float
    max_thickness: float
    volume: float
    n_faces: int
    n_vertices: int
    rim_loops: int


def _loops(c: Cartilage) -> int:
    e = c.rim_edges
    if len(e) == 0:
        return 0
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    n = len(c.vertices)
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    ncomp, lab = connected_components(g, directed=False)
    return len(np.unique(lab[np.unique(e)]))


def cartilage_measures(c: Cartilage) -> CartilageMeasures:
    """Coverage area, thickness and volume of one cartilage."""
    base = c.base_surface
    va = base.vertex_areas
    return CartilageMeasures(
        name=c.name,
        coverage_area=float(base.area),
        mean_thickness=float((c.thickness * va).sum() / va.sum()),
        mean_thickness_vertex=float(c.thickness.mean()),
        max_thickness=float(c.thickness.max()),
        volume=float(c.closed_surface.volume),
        n_faces=int(len(c.footprint)),
        n_vertices=int(len(c.vertices)),
        rim_loops=_loops(c),
    )


def contact_area(a: Cartilage, b: Cartilage, tolerance: float = 0.1) -> float:
    """Area (mm^2) of ``a``'s articulating faces whose centroid lies within ``tolerance`` of
    ``b``'s articulating surface."""
    top_a = a.top_surface
    d, _, _ = SurfaceDistance(b.top_surface)(top_a.face_centroids)
    return float(top_a.face_areas[d <= tolerance].sum())


def format_table(rows: list[CartilageMeasures], contact: float, min_gap: float) -> str:
    """A short readable table of the measures."""
    head = f"{'cartilage':<12}{'area mm^2':>11}{'mean mm':>9}{'max mm':>8}{'volume mm^3':>13}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r.name:<12}{r.coverage_area:>11.0f}{r.mean_thickness:>9.2f}"
                     f"{r.max_thickness:>8.2f}{r.volume:>13.0f}")
    lines.append(f"contact area {contact:.0f} mm^2; minimum bone-to-bone distance "
                 f"{min_gap:.2f} mm")
    return "\n".join(lines)
