"""The README's thickness-model figure (docs/thickness_model.png) from the shared hip.

Top: the cartilage thickness of the paper's blend and of the taper model on the fixed colour
scale of ``--picture`` (0-3 mm), the femoral cartilage seen from the acetabulum and from
below (the part of the head the acetabulum does not cover), the acetabular cartilage seen
from the femur. Bottom: thickness against the distance from the cartilage rim (median
and 10-90 % band per 0.5 mm bin), with the 3 mm rim band and the 0.3 mm thin line.

Run: python benchmarks/fig_thickness_model.py [OUT.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HIP = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cargen-hip"
OUT = Path(__file__).resolve().parents[1] / "docs" / "thickness_model.png"


def _view(c, bone, look: np.ndarray, size=(620, 560)) -> np.ndarray:
    import pyvista as pv

    from cargen_fe.cartilage.picture import THICKNESS_SCALE

    def vtk(f):
        return np.hstack([np.full((len(f), 1), 3), f]).ravel()

    pv.OFF_SCREEN = True
    p = pv.Plotter(off_screen=True, window_size=list(size))
    p.add_mesh(pv.PolyData(np.asarray(bone.points), vtk(bone.faces)), color="#d9d2c5",
               smooth_shading=True)
    top = pv.PolyData(np.asarray(c.top_points), vtk(c.faces))
    top.point_data["t"] = np.asarray(c.thickness)
    p.add_mesh(top, scalars="t", cmap="viridis", clim=(0.0, THICKNESS_SCALE),
               smooth_shading=True, show_scalar_bar=False)
    centre = c.top_points.mean(axis=0)
    look = look / np.linalg.norm(look)
    p.camera.focal_point = centre
    p.camera.position = centre - 105.0 * look
    up = np.cross(look, [1.0, 0, 0])
    p.camera.up = up / np.linalg.norm(up)
    img = p.screenshot(return_img=True)
    p.close()
    return img


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cargen_fe.cartilage.generate import generate_hip_cartilage
    from cargen_fe.cartilage.params import HipParams
    from cargen_fe.cartilage.picture import THICKNESS_SCALE
    from cargen_fe.geometry.regions import rim_distance
    from cargen_fe.io import read_surface

    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    if not HIP.is_dir():
        print(f"shared hip not found at {HIP}")
        return 1
    femur, pelvis = read_surface(HIP / "lfemur.stl")[0], read_surface(HIP / "lpelvis.stl")[0]
    hips = {"paper": generate_hip_cartilage(femur, pelvis, HipParams.paper()),
            "taper": generate_hip_cartilage(femur, pelvis)}
    names = {"paper": 'paper\'s blend (thickness.model = "paper")',
             "taper": "taper model (default)"}
    fig = plt.figure(figsize=(13, 11.5))
    gs = fig.add_gridspec(3, 3, height_ratios=[1, 1, 0.95])
    for row, (key, hip) in enumerate(hips.items()):
        axis = hip.acetabular.top_points.mean(0) - hip.femoral.top_points.mean(0)
        axis /= np.linalg.norm(axis)
        below = np.cross(axis, [0.0, 0.0, 1.0])
        below = 0.35 * below / np.linalg.norm(below) + 0.35 * axis + np.array([0, 0, 0.85])
        views = [(hip.femoral, hip.femur, -axis, "femoral, seen from the acetabulum"),
                 (hip.femoral, hip.femur, below, "femoral, from below (uncovered head)"),
                 (hip.acetabular, hip.pelvis, axis, "acetabular, seen from the femur")]
        for col, (c, bone, look, title) in enumerate(views):
            ax = fig.add_subplot(gs[row, col])
            ax.imshow(_view(c, bone, look))
            ax.set_axis_off()
            m = hip.femoral_measures if c is hip.femoral else hip.acetabular_measures
            ax.set_title(f"{names[key]}\n{title}\nthin beyond 3 mm of the rim: "
                         f"{100 * m.thin_fraction:.1f} %, mean {m.mean_top_distance:.2f} mm",
                         fontsize=8.5)
    sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0.0, THICKNESS_SCALE))
    cax = fig.add_axes((0.93, 0.42, 0.012, 0.5))
    cb = fig.colorbar(sm, cax=cax)
    cb.set_label("thickness (mm)")
    cb.set_ticks(np.linspace(0.0, THICKNESS_SCALE, 7).tolist())
    bins = np.arange(0.0, 20.5, 0.5)
    mid = 0.5 * (bins[1:] + bins[:-1])
    for k, which in enumerate(("femoral", "acetabular")):
        ax = fig.add_subplot(gs[2, 0:2] if k == 0 else gs[2, 2])
        for key, hip in hips.items():
            c = getattr(hip, which)
            mask = np.zeros(c.bone.n_faces, dtype=bool)
            mask[c.footprint] = True
            d = rim_distance(c.bone, mask, c.vertices, 40.0)
            idx = np.digitize(d, bins) - 1
            stats = np.full((len(mid), 3), np.nan)
            for i in range(len(mid)):
                t = c.thickness[idx == i]
                if len(t) > 5:
                    stats[i] = np.percentile(t, [10, 50, 90])
            (line,) = ax.plot(mid, stats[:, 1], lw=2, label=f"{key}: median")
            ax.fill_between(mid, stats[:, 0], stats[:, 2], color=line.get_color(), alpha=0.2,
                            label=f"{key}: 10-90 %")
        ax.axvspan(0, hip.params.thickness.rim_width, color="0.88", zorder=0,
                   label="rim band (3 mm)")
        ax.axhline(0.3, color="r", lw=0.8, ls="--", label="0.3 mm")
        ax.set_xlim(0, 20 if k == 0 else 12)
        ax.set_ylim(0, 2.5)
        ax.set_xlabel("distance from the cartilage rim (mm)")
        ax.set_ylabel("thickness (mm)")
        ax.set_title(f"{which} cartilage, shared hip")
        ax.legend(fontsize=7, loc="lower right")
    fig.subplots_adjust(left=0.05, right=0.91, top=0.95, bottom=0.05, wspace=0.22,
                        hspace=0.32)
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
