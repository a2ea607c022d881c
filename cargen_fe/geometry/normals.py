"""Smoothed vertex normals for extrusion."""

from __future__ import annotations

import numpy as np

from ..surface import Surface

__all__ = ["smooth_vertex_normals"]


def smooth_vertex_normals(surface: Surface, radius: float = 2.0) -> np.ndarray:
    """Area-weighted vertex normals averaged over about ``radius`` mm along the surface.

    Segmented bones are bumpy at the scale of their triangles; averaging the normals over a
    few mm keeps an extruded layer from folding over itself.

    Returns
    -------
    normals : (n, 3) float
        Unit vectors.
    """
    n = surface.vertex_normals * surface.vertex_areas[:, None]
    adj = surface.vertex_adjacency.copy()
    adj.data[:] = 1.0
    # neighbour averaging diffuses: k rounds reach about sqrt(k) edges
    iterations = int(min(64, max(1, round((radius / max(surface.mean_edge_length, 1e-9)) ** 2))))
    for _ in range(iterations):
        n = n + adj @ n
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return n
