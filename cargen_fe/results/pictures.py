"""PNG pictures of results: von Mises per cartilage, contact pressure, stress histograms.

Renderings use pyvista off screen when :func:`cargen_fe.render.render_backend` says OpenGL
works here, and the same pictures are drawn with matplotlib's 3-D axes otherwise.
Histograms always use matplotlib (Agg).

All pictures show the deformed shape of the chosen state, with colour bars in MPa.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path
from ..errors import ResultsError
from ..febio.xplt import PlotFile, PlotSurface
from ..render import prepare_vtk_env, render_backend
from ..surface import Surface
from ..topology import boundary_faces, drop_unused
from .contact import nodal_pressure
from .summary import is_cartilage, von_mises

__all__ = ["picture_von_mises", "picture_contact_pressure", "picture_histogram",
           "write_pictures"]

logger = logging.getLogger(__name__)

_VTK_CELL = {"tet4": 10, "hex8": 12, "penta6": 13, "pyra5": 14, "tet10": 24, "hex20": 25}


def _deformed(plot: PlotFile, state: int) -> np.ndarray:
    x = plot.mesh.nodes
    u = plot.displacement(state)
    return x + np.asarray(u, np.float64) if u is not None else x


def _domain_von_mises(plot: PlotFile, domain: str, state: int) -> np.ndarray:
    try:
        stress = plot.element_data("stress", domain, state)
    except KeyError as exc:
        raise ResultsError(f"{plot.path}: cannot draw von Mises on {domain}: {exc}") from None
    return von_mises(stress)


def _surface_pressure(plot: PlotFile, surface: PlotSurface, state: int) -> np.ndarray:
    try:
        p = plot.face_data("contact pressure", surface.name, state)
    except KeyError as exc:
        raise ResultsError(f"{plot.path}: cannot draw contact pressure on {surface.name}: "
                           f"{exc}") from None
    p = np.asarray(p, dtype=np.float64).reshape(surface.n_faces, -1)
    return p.mean(axis=1)


def _nodal_pressure(plot: PlotFile, surface: PlotSurface, pressure: np.ndarray,
                    state: int) -> np.ndarray:
    """(n_nodes,) area-weighted nodal pressure of a triangle surface (0 off the surface)."""
    if not np.all(surface.nodes_per_face == 3):
        raise ResultsError(f"{plot.path}: nodal contact pressure needs a triangle surface; "
                           f"{surface.name} has quads")
    return nodal_pressure(Surface(_deformed(plot, state), surface.faces[:, :3]), pressure)


def _title(name: str, quantity: str, plot: PlotFile, state: int) -> str:
    return f"{name}: {quantity}, t = {plot.states[state].time:g}"


# --- pyvista -----------------------------------------------------------------------------


def _pv_render(mesh, scalars: str, title: str, bar: str, path: Path, clim) -> None:
    prepare_vtk_env(os.environ)  # read when the window is made
    import pyvista

    pyvista.OFF_SCREEN = True
    p: Any = pyvista.Plotter(off_screen=True, window_size=[1200, 900])
    try:
        p.set_background("white")
        p.add_mesh(mesh, scalars=scalars, cmap="viridis", clim=clim, show_edges=True,
                   edge_color="#404040", line_width=0.3,
                   scalar_bar_args={"title": bar, "color": "black", "vertical": True,
                                    "fmt": "%.3g", "title_font_size": 18,
                                    "label_font_size": 16, "position_x": 0.85,
                                    "position_y": 0.1, "height": 0.8})
        p.add_text(title, font_size=12, color="black")
        p.view_isometric()
        p.reset_camera()
        with atomic_path(path) as tmp:
            p.screenshot(str(tmp))
    finally:
        p.close()


def _pv_domain(plot, domain, vm, state, path):
    import pyvista

    dom = plot.mesh.domain(domain)
    if dom.cell_type not in _VTK_CELL:
        raise ResultsError(f"cannot draw element type {dom.cell_type} of domain {domain}")
    x = _deformed(plot, state)
    points, conn, _ = drop_unused(x, dom.cells)
    k, c = conn.shape
    cells = np.concatenate([np.full((k, 1), c, np.int64), conn], axis=1).ravel()
    grid = pyvista.UnstructuredGrid(cells, np.full(k, _VTK_CELL[dom.cell_type], np.uint8),
                                    points)
    grid.cell_data["von Mises (MPa)"] = vm
    _pv_render(grid, "von Mises (MPa)", _title(domain, "von Mises stress", plot, state),
               "von Mises stress (MPa)", path, _clim(vm))


def _pv_surface(plot, surface, pressure, state, path, nodal=None):
    import pyvista

    x = _deformed(plot, state)
    used = surface.surface_nodes
    remap = np.full(plot.mesh.n_nodes, -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    faces = []
    for f, n in zip(surface.faces, surface.nodes_per_face, strict=True):
        faces.append(n)
        faces.extend(remap[f[:n]].tolist())
    poly = pyvista.PolyData(x[used], np.array(faces, dtype=np.int64))
    name = "contact pressure (MPa)"
    if nodal is None:
        poly.cell_data[name] = pressure
        what, clim = "contact pressure", _clim(pressure)
    else:
        poly.point_data[name] = nodal[used]
        what, clim = "contact pressure (nodal, area-weighted)", _clim(nodal[used])
    _pv_render(poly, name, _title(surface.name, what, plot, state), name, path, clim)


# --- matplotlib --------------------------------------------------------------------------


def _clim(v: np.ndarray) -> tuple[float, float]:
    lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
    if not np.isfinite(lo) or not np.isfinite(hi):
        return (0.0, 1.0)
    if hi <= lo:
        hi = lo + (abs(lo) * 1e-3 or 1.0)
    return (lo, hi)


def _mpl_polys(x: np.ndarray, faces: np.ndarray, values: np.ndarray, title: str, bar: str,
               path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    lo, hi = _clim(values)
    norm = Normalize(lo, hi)
    cmap = colormaps["viridis"]
    polys = [x[f[f >= 0]] for f in faces]
    fig = Figure(figsize=(9, 7), dpi=120)
    ax = fig.add_subplot(111, projection="3d")
    coll = Poly3DCollection(polys, facecolors=cmap(norm(values)), edgecolors="#404040",
                            linewidths=0.2)
    ax.add_collection3d(coll)
    pts = x[np.unique(faces[faces >= 0])]
    mins, maxs = pts.min(axis=0), pts.max(axis=0)
    ax.set_xlim(mins[0], maxs[0])
    ax.set_ylim(mins[1], maxs[1])
    ax.set_zlim(mins[2], maxs[2])
    ax.set_box_aspect(np.maximum(maxs - mins, 1e-9 + 1e-3 * np.ptp(pts)))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.view_init(elev=30, azim=-60)
    ax.set_title(title)
    from matplotlib.cm import ScalarMappable

    sm = ScalarMappable(norm=norm, cmap=cmap)
    sm.set_array(values)
    fig.colorbar(sm, ax=ax, shrink=0.7, label=bar)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")


def _mpl_domain(plot, domain, vm, state, path):
    dom = plot.mesh.domain(domain)
    faces, owner = boundary_faces(dom.cells, dom.cell_type, quads="keep")
    _mpl_polys(_deformed(plot, state), faces, vm[owner],
               _title(domain, "von Mises stress", plot, state), "von Mises stress (MPa)",
               path)


def _mpl_surface(plot, surface, pressure, state, path, nodal=None):
    what = "contact pressure"
    if nodal is not None:  # matplotlib colours faces only: the mean of each face's nodes
        pressure = nodal[surface.faces[:, :3]].mean(axis=1)
        what += " (nodal, area-weighted; face = mean of its nodes)"
    _mpl_polys(_deformed(plot, state), surface.faces, pressure,
               _title(surface.name, what, plot, state), "contact pressure (MPa)", path)


# --- public ------------------------------------------------------------------------------


def _backend(backend: str | None) -> str:
    b = backend or render_backend()
    if b not in ("pyvista", "matplotlib"):
        raise ValueError(f"unknown renderer {b!r}; use 'pyvista' or 'matplotlib'")
    return b


def _render(backend: str | None, path: Path, what: str, draw: Any) -> Path:
    """Run ``draw(backend)``; any failure of the rendering stack becomes a ResultsError."""
    b = _backend(backend)
    try:
        draw(b)
    except ResultsError:
        raise
    except Exception as exc:  # rendering stacks raise anything
        raise ResultsError(f"{path}: rendering {what} with {b} failed: {exc}") from exc
    return path


def picture_von_mises(plot: PlotFile, domain: str, path: str | os.PathLike[str], *,
                      state: int = -1, backend: str | None = None) -> Path:
    """Render von Mises stress on ``domain`` (deformed, state ``state``) to a PNG.

    Raises
    ------
    ResultsError
        The plot file has no stress for ``domain``, or rendering failed.
    """
    path = Path(path)
    vm = _domain_von_mises(plot, domain, state)
    return _render(backend, path, f"von Mises of {domain}",
                   lambda b: (_pv_domain if b == "pyvista" else _mpl_domain)(
                       plot, domain, vm, state, path))


def picture_contact_pressure(plot: PlotFile, surface: str, path: str | os.PathLike[str], *,
                             state: int = -1, backend: str | None = None,
                             nodal: bool = False) -> Path:
    """Render contact pressure on ``surface`` (deformed, state ``state``) to a PNG.

    ``nodal`` draws the area-weighted nodal pressure
    (:func:`~cargen_fe.results.contact.nodal_pressure`) as a continuous field instead of
    FEBio's value per face (a triangle surface only).
    """
    path = Path(path)
    surf = plot.mesh.surface(surface)
    p = _surface_pressure(plot, surf, state)
    pn = _nodal_pressure(plot, surf, p, state) if nodal else None
    return _render(backend, path, f"contact pressure of {surface}",
                   lambda b: (_pv_surface if b == "pyvista" else _mpl_surface)(
                       plot, surf, p, state, path, pn))


def picture_histogram(plot: PlotFile, domain: str, path: str | os.PathLike[str], *,
                      state: int = -1, bins: int = 50) -> Path:
    """Histogram of the element von Mises stress of ``domain`` (matplotlib, Agg)."""
    from matplotlib.figure import Figure

    path = Path(path)
    vm = _domain_von_mises(plot, domain, state)
    fig = Figure(figsize=(7, 4.5), dpi=120)
    ax = fig.add_subplot(111)
    ax.hist(vm, bins=max(5, min(bins, vm.size)), color="#3b6ea8", edgecolor="white")
    p99 = float(np.percentile(vm, 99)) if vm.size else 0.0
    ax.axvline(p99, color="#c0392b", linestyle="--", label=f"99th percentile {p99:.3g} MPa")
    ax.set_xlabel("von Mises stress (MPa)")
    ax.set_ylabel("elements")
    ax.set_title(_title(domain, "von Mises stress", plot, state))
    ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path


def write_pictures(plot: PlotFile, outdir: str | os.PathLike[str], stem: str, *,
                   surfaces: Sequence[str] | None = None, state: int = -1,
                   backend: str | None = None) -> list[Path]:
    """Write every standard picture of ``state``.

    For each cartilage domain (name contains ``cart``): ``<stem>_vonmises_<domain>.png`` and
    ``<stem>_hist_<domain>.png``; for each surface in ``surfaces`` (default: every surface
    with non-zero contact pressure): ``<stem>_pressure_<surface>.png`` (per face) and, for a
    triangle surface, ``<stem>_pressure_<surface>_nodal.png`` (area-weighted nodal values).

    Returns
    -------
    list of Path
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    if not plot.states:
        raise ResultsError(f"{plot.path}: no states to draw")
    written: list[Path] = []
    st = plot.states[state]
    stress = st.element_data.get("stress", {})
    carts = [d.name for d in plot.mesh.domains if is_cartilage(d.name) and d.name in stress]
    if not carts:
        logger.warning("%s: no cartilage domain with stress; no von Mises pictures",
                       plot.path.name)
    b = _backend(backend) if carts or surfaces or st.face_data else "matplotlib"
    for name in carts:
        written.append(picture_von_mises(plot, name, out / f"{stem}_vonmises_{name}.png",
                                         state=state, backend=b))
        written.append(picture_histogram(plot, name, out / f"{stem}_hist_{name}.png",
                                         state=state))
    pdat = st.face_data.get("contact pressure", {})
    if surfaces is None:
        surfaces = [s for s, v in pdat.items() if np.any(np.asarray(v) > 0)]
    for name in surfaces:
        if name not in pdat:
            logger.warning("%s: no contact pressure on surface %s; no picture",
                           plot.path.name, name)
            continue
        written.append(picture_contact_pressure(plot, name, out / f"{stem}_pressure_{name}.png",
                                                state=state, backend=b))
        if np.all(plot.mesh.surface(name).nodes_per_face == 3):
            written.append(picture_contact_pressure(
                plot, name, out / f"{stem}_pressure_{name}_nodal.png", state=state,
                backend=b, nodal=True))
    return written
