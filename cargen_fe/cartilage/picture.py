"""A picture of generated cartilage on its bones (thickness colour map)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._atomic import atomic_path
from .generate import HipCartilage

__all__ = ["cartilage_picture"]


def _faces_vtk(faces: np.ndarray) -> np.ndarray:
    return np.hstack([np.full((len(faces), 1), 3), faces]).ravel()


def cartilage_picture(hip: HipCartilage, path: str | os.PathLike[str],
                      window: tuple[int, int] = (1400, 700)) -> Path:
    """Render the femur and pelvis (grey, the pelvis transparent) with both cartilages
    coloured by thickness, seen from two sides, to a PNG.

    Falls back to matplotlib when off-screen OpenGL is not available (see
    :func:`cargen_fe.render.render_backend`).
    """
    from ..render import render_backend

    path = Path(path)
    if render_backend() != "pyvista":
        return _matplotlib_picture(hip, path)
    import pyvista as pv

    pv.OFF_SCREEN = True
    fem, ace = hip.femoral, hip.acetabular
    centre = 0.5 * (fem.top_points.mean(axis=0) + ace.top_points.mean(axis=0))
    axis = ace.top_points.mean(axis=0) - fem.top_points.mean(axis=0)
    axis /= np.linalg.norm(axis)
    tmax = max(fem.thickness.max(), ace.thickness.max())
    p = pv.Plotter(off_screen=True, shape=(1, 2), window_size=list(window))
    for col, (title, show_pelvis, carts) in enumerate(
            [("femoral cartilage", False, [fem]), ("acetabular cartilage", True, [ace])]):
        p.subplot(0, col)
        bone = hip.femur if not show_pelvis else hip.pelvis
        p.add_mesh(pv.PolyData(np.asarray(bone.points), _faces_vtk(bone.faces)),
                   color="#d9d2c5", smooth_shading=True)
        for c in carts:
            top = pv.PolyData(np.asarray(c.top_points), _faces_vtk(c.faces))
            top.point_data["thickness (mm)"] = np.asarray(c.thickness)
            p.add_mesh(top, scalars="thickness (mm)", cmap="viridis", clim=(0, tmax),
                       smooth_shading=True, scalar_bar_args={"title": "thickness (mm)"})
        p.add_text(title, font_size=12)
        look = -axis if not show_pelvis else axis
        p.camera.focal_point = centre
        p.camera.position = centre - 180.0 * look
        up = np.cross(look, [1.0, 0, 0])
        p.camera.up = up / max(np.linalg.norm(up), 1e-9)
    with atomic_path(path) as tmp:
        p.screenshot(str(tmp))
    p.close()
    return path


def _matplotlib_picture(hip: HipCartilage, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(12, 6))
    for i, c in enumerate((hip.femoral, hip.acetabular)):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        tri = c.top_points[c.faces]
        val = c.thickness[c.faces].mean(axis=1)
        coll = Poly3DCollection(tri, array=val, cmap="viridis", edgecolor="none")
        ax.add_collection3d(coll)
        lo, hi = c.top_points.min(axis=0), c.top_points.max(axis=0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_title(f"{c.name} cartilage")
        fig.colorbar(coll, ax=ax, shrink=0.6, label="thickness (mm)")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
