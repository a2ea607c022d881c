"""Pictures off screen: which renderer works here, and the plots every stage shares.

Renderings use pyvista off screen. Whether OpenGL works is probed once per process in a
child process (a broken OpenGL stack can abort the interpreter rather than raise); without
a display, VTK is pointed at EGL (``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``; Mesa's
``libegl-mesa0`` and ``libgl1-mesa-dri`` give software EGL). When pyvista cannot render,
callers draw with matplotlib's 3-D axes instead. ``CARGEN_RENDERER=pyvista`` or
``=matplotlib`` forces one. Histograms always use matplotlib (Agg).
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from collections.abc import MutableMapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_path

__all__ = ["RENDERER_ENV", "render_backend", "prepare_vtk_env", "image_variance",
           "quality_histograms"]

logger = logging.getLogger(__name__)

#: Environment variable forcing the renderer: ``pyvista`` or ``matplotlib``.
RENDERER_ENV = "CARGEN_RENDERER"
_BACKEND: str | None = None
_PROBE = """
import pyvista
pyvista.OFF_SCREEN = True
p = pyvista.Plotter(off_screen=True, window_size=(64, 64))
p.add_mesh(pyvista.Sphere())
img = p.screenshot(return_img=True)
p.close()
assert img.std() > 0, "blank image"
print("ok")
"""


def prepare_vtk_env(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """Point VTK at EGL when there is no display (Linux); returns ``env``."""
    if not env.get("DISPLAY") and not env.get("WAYLAND_DISPLAY") and sys.platform.startswith(
            "linux"):
        env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    return env


def render_backend() -> str:
    """``"pyvista"`` when off-screen OpenGL rendering works here, else ``"matplotlib"``.

    The answer is cached for the process; ``CARGEN_RENDERER`` overrides it.
    """
    global _BACKEND
    forced = os.environ.get(RENDERER_ENV, "").strip().lower()
    if forced in ("pyvista", "matplotlib"):
        if forced == "pyvista":
            prepare_vtk_env(os.environ)
        return forced
    if _BACKEND is not None:
        return _BACKEND
    env = dict(prepare_vtk_env(dict(os.environ)))
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              timeout=120, check=False)
        ok = proc.returncode == 0 and b"ok" in proc.stdout
        why = proc.stderr.decode("utf-8", errors="replace").strip().splitlines()[-1:] if not ok \
            else []
    except (OSError, subprocess.SubprocessError) as exc:
        ok, why = False, [str(exc)]
    if ok:
        prepare_vtk_env(os.environ)
        _BACKEND = "pyvista"
    else:
        logger.warning("pyvista cannot render off screen here (%s); drawing pictures with "
                       "matplotlib instead. For OpenGL renderings install Mesa EGL "
                       "(apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri) or run under "
                       "xvfb-run.", why[0] if why else "no OpenGL")
        _BACKEND = "matplotlib"
    return _BACKEND


def image_variance(path: str | os.PathLike[str]) -> float:
    """Pixel variance of a PNG (0 for a blank picture)."""
    import matplotlib.image as mpimg

    img = mpimg.imread(str(path))
    return float(np.var(img[..., :3] if img.ndim == 3 else img))



def quality_histograms(directory: str | os.PathLike[str], report: Any,
                       metrics: Sequence[str] = ("min_dihedral", "max_dihedral",
                                                 "scaled_jacobian", "radius_ratio",
                                                 "aspect_ratio", "edge_ratio"),
                       bins: int = 60) -> list[Path]:
    """One histogram PNG per element-quality metric of one part: ``DIR/PART_METRIC.png``.

    Parameters
    ----------
    directory : path-like
    report : QualityReport
        Of :func:`cargen_fe.meshing.quality.quality_report` (its ``values`` per metric, the
        gates' limits, the part name, cell type and count are drawn).
    metrics : sequence of str
    bins : int

    The gate limit, when the metric is gated, is drawn as a red line.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("histograms need matplotlib: pip install matplotlib") from exc
    out = []
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    limits = {g.metric: g.limit for g in report.gates}
    fig, ax = plt.subplots(figsize=(5.0, 3.2), dpi=100)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.15, top=0.9)
    try:
        for m in metrics:
            ax.clear()
            v = np.asarray(report.values.get(m, np.zeros(0)), dtype=np.float64)
            v = v[np.isfinite(v)]
            if len(v):
                if m in ("aspect_ratio", "edge_ratio") and v.max() > 20:
                    edges = np.logspace(0, np.log10(max(v.max(), 1.0 + 1e-9)), bins)
                    ax.set_xscale("log")
                else:
                    ax.set_xscale("linear")
                    edges = bins  # type: ignore[assignment]
                counts, e = np.histogram(v, bins=edges)
                ax.stairs(counts, e, fill=True, color="#4477aa")
                ax.set_yscale("log")
            if m in limits:
                ax.axvline(limits[m], color="red", lw=1.2, label=f"limit {limits[m]:g}")
                ax.legend(loc="best", fontsize=8)
            ax.set_title(f"{report.part}: {m} ({report.n_cells} {report.cell_type})",
                         fontsize=9)
            ax.set_xlabel(m + (" (deg)" if "dihedral" in m else ""))
            ax.set_ylabel("elements")
            target = d / f"{report.part}_{m}.png"
            with atomic_path(target) as tmp:
                fig.savefig(tmp, format="png")
            out.append(target)
    finally:
        plt.close(fig)
    return out
