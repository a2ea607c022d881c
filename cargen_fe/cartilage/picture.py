"""A picture of generated cartilage on its bones, coloured by thickness on a fixed scale.

The colour scale is the same for every hip - 0 to :data:`THICKNESS_SCALE` mm, labelled every
0.5 mm, thicker shown in the top colour's warning shade - so pictures of different hips (or
of two thickness models) can be compared at a glance.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path
from .generate import HipCartilage
from .model import Cartilage

__all__ = ["cartilage_picture", "THICKNESS_SCALE"]

#: Upper end of the fixed thickness colour scale (mm).
THICKNESS_SCALE = 3.0
_CMAP = "viridis"  # also spelled out where pyvista's types want a literal
_ABOVE = "#ff3b7f"
_LABELS = int(round(THICKNESS_SCALE / 0.5)) + 1


def _faces_vtk(faces: np.ndarray) -> np.ndarray:
    return np.hstack([np.full((len(faces), 1), 3), faces]).ravel()


def _caption(hip: HipCartilage, c: Cartilage) -> str:
    m = hip.femoral_measures if c is hip.femoral else hip.acetabular_measures
    p = m.thickness_percentiles
    return (f"{c.name} cartilage ({hip.params.thickness.model} model)\n"
            f"mean {m.mean_thickness:.2f} mm, 5-95 %: {p.get('p5', np.nan):.2f}-"
            f"{p.get('p95', np.nan):.2f} mm; thinner than {m.thin_thickness:g} mm "
            f"beyond {m.rim_band:g} mm of the rim: {100 * m.thin_fraction:.1f} %")


def cartilage_picture(hip: HipCartilage, path: str | os.PathLike[str],
                      window: tuple[int, int] = (1400, 700)) -> Path:
    """Render the femur and the pelvis (grey) with the cartilages coloured by thickness on a
    fixed, labelled scale (0-3 mm), each seen from the other bone, to a PNG.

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
    axis = ace.top_points.mean(axis=0) - fem.top_points.mean(axis=0)
    axis /= np.linalg.norm(axis)
    p = pv.Plotter(off_screen=True, shape=(1, 2), window_size=list(window))
    bar: Any = {"title": "thickness (mm)", "n_labels": _LABELS, "fmt": "%.1f",
                "vertical": True, "position_x": 0.82, "position_y": 0.15, "height": 0.7,
                "width": 0.06}
    for col, (c, bone, look) in enumerate(((fem, hip.femur, -axis),
                                           (ace, hip.pelvis, axis))):
        p.subplot(0, col)
        p.add_mesh(pv.PolyData(np.asarray(bone.points), _faces_vtk(bone.faces)),
                   color="#d9d2c5", smooth_shading=True)
        top = pv.PolyData(np.asarray(c.top_points), _faces_vtk(c.faces))
        top.point_data["thickness (mm)"] = np.asarray(c.thickness)
        p.add_mesh(top, scalars="thickness (mm)", cmap="viridis", clim=(0.0, THICKNESS_SCALE),
                   above_color=_ABOVE, smooth_shading=True, show_scalar_bar=col == 1,
                   scalar_bar_args=bar)
        p.add_text(_caption(hip, c), font_size=9)
        centre = c.top_points.mean(axis=0)
        p.camera.focal_point = centre
        p.camera.position = centre - 150.0 * look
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
    from matplotlib.colors import Normalize
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    cmap = plt.get_cmap(_CMAP).with_extremes(over=_ABOVE)
    norm = Normalize(0.0, THICKNESS_SCALE)
    fig = plt.figure(figsize=(12, 6))
    for i, c in enumerate((hip.femoral, hip.acetabular)):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        tri = c.top_points[c.faces]
        val = c.thickness[c.faces].mean(axis=1)
        coll = Poly3DCollection(tri, array=val, cmap=cmap, norm=norm, edgecolor="none")
        ax.add_collection3d(coll)
        lo, hi = c.top_points.min(axis=0), c.top_points.max(axis=0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_title(_caption(hip, c), fontsize=8)
        cb = fig.colorbar(coll, ax=ax, shrink=0.6, label="thickness (mm)", extend="max")
        cb.set_ticks(np.linspace(0.0, THICKNESS_SCALE, _LABELS).tolist())
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
