"""A picture of a gap layer: the primary bone with the layer on it, coloured by thickness,
seen from the secondary bone's side (which is left out so the layer shows)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._atomic import atomic_path
from .gap import GapCartilage

__all__ = ["gap_picture"]


def gap_picture(gc: GapCartilage, path: str | os.PathLike[str],
                window: tuple[int, int] = (900, 800)) -> Path:
    """Render the layer (its top, coloured by thickness on a labelled 0..max scale) on the
    primary bone, looking from the secondary, to a PNG; matplotlib when off-screen OpenGL
    is not available (see :func:`cargen_fe.render.render_backend`)."""
    from ..render import render_backend

    path = Path(path)
    tmax = float(gc.thickness.max())
    centre = gc.top_points.mean(axis=0)
    look = gc.base_points.mean(axis=0) - centre  # from the secondary toward the primary
    look /= max(float(np.linalg.norm(look)), 1e-9)
    title = (f"{gc.joint} cartilage: {gc.base_surface.area:.0f} mm^2, thickness "
             f"{gc.thickness.min():.1f}-{tmax:.1f} mm")
    if render_backend() == "pyvista":
        import pyvista as pv

        def poly(points: np.ndarray, faces: np.ndarray) -> pv.PolyData:
            cells = np.hstack([np.full((len(faces), 1), 3), faces]).ravel()
            return pv.PolyData(np.asarray(points), cells)

        pv.OFF_SCREEN = True
        pl = pv.Plotter(off_screen=True, window_size=list(window))
        pl.add_mesh(poly(gc.primary.points, gc.primary.faces), color="#d9d2c5",
                    smooth_shading=True)
        top = poly(gc.top_points, gc.faces)
        top.point_data["thickness (mm)"] = np.asarray(gc.thickness)
        pl.add_mesh(top, scalars="thickness (mm)", cmap="viridis", clim=(0.0, tmax),
                    smooth_shading=True, scalar_bar_args={"title": "thickness (mm)"})
        pl.add_text(title, font_size=11)
        extent = float(np.ptp(gc.top_points, axis=0).max())
        pl.camera.focal_point = centre
        pl.camera.position = centre - max(3.0 * extent, 60.0) * look
        up = np.cross(look, [1.0, 0.0, 0.0])
        if np.linalg.norm(up) < 1e-6:
            up = np.cross(look, [0.0, 1.0, 0.0])
        pl.camera.up = up / np.linalg.norm(up)
        with atomic_path(path) as tmp:
            pl.screenshot(str(tmp))
        pl.close()
        return path
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(window[0] / 100, window[1] / 100))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    shade = Poly3DCollection(gc.top_points[gc.faces], array=gc.thickness[gc.faces].mean(axis=1),
                             cmap="viridis", edgecolor="none")
    shade.set_clim(0.0, tmax)
    ax.add_collection3d(shade)
    lo, hi = gc.top_points.min(axis=0), gc.top_points.max(axis=0)
    for setter, a, b in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lo, hi, strict=True):
        setter(a, b)
    elev = float(np.degrees(np.arcsin(np.clip(-look[2], -1.0, 1.0))))
    ax.view_init(elev=elev, azim=float(np.degrees(np.arctan2(-look[1], -look[0]))))
    ax.set_title(title)
    fig.colorbar(shade, ax=ax, shrink=0.6, label="thickness (mm)")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
