"""The smooth rim against the rim of whole bone triangles: areas, contact, rim smoothness,
triangle and wedge quality, time (the numbers of docs/explanation/smooth-rim.md).

Run: python benchmarks/bench_rim.py [--mesh] [--full] [--markdown]

For the shared hip, and z001 left and right when ``CARGEN_DEV_DATA`` names the development
data (the folder with ``z001_{l,r}_{femur,pelvis}.stl``, or its ``z001`` subfolder; never
committed), on the bones graded as ``cargen-fe run`` grades them
(:func:`~cargen_fe.bones.adapt.adapt_bones` with the default ``BoneMeshParams``), the
cartilage is generated with ``rim.smooth = false`` and ``true``. Per cartilage: coverage
area, mean thickness, the rim (length, loops, sharp re-entrant corners, zigzag, 95th
percentile of the turning angle), the smallest angle of the footprint's triangles, the
smallest scaled Jacobian and dihedral angle of its 3-layer wedges
(:func:`~cargen_fe.meshing.layered.layered_cartilage`); per hip: contact area, the time of
the smooth-rim step and of the whole generation.

* ``--mesh``: also the mesh stage (TetGen on the bones, footprints kept): the bones' tets'
  smallest scaled Jacobian and dihedral angle and whether every part passes the gate;
* ``--full``: also the bones as segmented (not graded);
* ``--markdown``: the tables as Markdown (for docs/explanation/smooth-rim.md).
* ``--sizes``: instead, the contact area, mean thicknesses and wedges of both rims with the bones
  graded to other joint edge lengths (``bone_mesh.joint_size`` 0.8-2 mm);
* ``--bands``: instead, the same with rim bands (``thickness.rim_width``) of 2-4 mm;
* ``--turns N``: instead, the same on the default graded bones as read and after N rigid
  rotations of the whole hip (random axes, 20 degrees rms, about the first bone's
  centroid; seed 1): the answer of a model should not depend on how the scanner held the
  subject, so what varies between turns is the noise of the triangles' placement.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

HIP = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cargen-hip"


def _hips() -> dict[str, tuple[Path, Path]]:
    hips = {"shared": (HIP / "lfemur.stl", HIP / "lpelvis.stl")}
    dev = os.environ.get("CARGEN_DEV_DATA")
    if dev:
        z = Path(dev) / "z001" if (Path(dev) / "z001").is_dir() else Path(dev)
        for side in ("l", "r"):
            if (z / f"z001_{side}_femur.stl").exists():
                hips[f"z001 {side}"] = (z / f"z001_{side}_femur.stl",
                                        z / f"z001_{side}_pelvis.stl")
    return hips


def _cartilage_row(c, hip) -> dict:
    from cargen_fe.geometry.rim import rim_smoothness
    from cargen_fe.geometry.triangles import triangle_angles
    from cargen_fe.meshing.layered import layered_cartilage
    from cargen_fe.meshing.quality import quality_report

    m = hip.head_measures if c is hip.head else hip.socket_measures
    mask = np.zeros(c.bone.n_faces, dtype=bool)
    mask[c.footprint] = True
    r = rim_smoothness(c.bone, mask)
    q = quality_report(layered_cartilage(c.base_points, c.top_points, c.faces, 3))
    return {"coverage": m.coverage_area, "mean": m.mean_thickness, "loops": r.loops,
            "rim length": r.length, "re-entrant": r.reentrant, "zigzag": r.zigzag_per_cm,
            "turning p95": r.turning_p95,
            "min angle": float(triangle_angles(c.base_points, c.faces).min()),
            "wedge sj": q.metrics["scaled_jacobian"].min,
            "wedge dihedral": q.metrics["min_dihedral"].min, "wedges pass": q.passed}


def _mesh(hip) -> dict:
    from cargen_fe.meshing.joint import mesh_joint

    t0 = time.perf_counter()
    mesh = mesh_joint(hip)
    out = {"mesh s": time.perf_counter() - t0, "passed": mesh.passed}
    for p, r in zip(mesh.parts, mesh.reports, strict=True):
        if p.name.endswith("_bone"):
            out[f"{p.name} sj"] = r.metrics["scaled_jacobian"].min
            out[f"{p.name} dihedral"] = r.metrics["min_dihedral"].min
            out[f"{p.name} tets"] = p.n_cells
    return out


def run(mesh: bool, full: bool) -> list[dict]:
    from cargen_fe.bones.adapt import adapt_bones
    from cargen_fe.bones.params import BoneMeshParams
    from cargen_fe.bones.read import JointBones
    from cargen_fe.cartilage.generate import generate_cartilage
    from cargen_fe.cartilage.params import CartilageParams
    from cargen_fe.config import override
    from cargen_fe.io import read_surface

    rows = []
    for name, (fp, pp) in _hips().items():
        femur, pelvis = read_surface(fp)[0], read_surface(pp)[0]
        graded = adapt_bones(JointBones({"femur": femur, "pelvis": pelvis}), BoneMeshParams(),
                             [("femur", "pelvis")])
        variants = [(f"{name}, graded", graded["femur"], graded["pelvis"])]
        if full:
            variants.append((f"{name}, as segmented", femur, pelvis))
        for label, fe, pe in variants:
            for smooth in (False, True):
                t0 = time.perf_counter()
                hip = generate_cartilage(fe, pe, override(CartilageParams(),
                                                          {"rim.smooth": smooth}))
                dt = time.perf_counter() - t0
                row = {"hip": label, "rim": "smooth" if smooth else "triangles", "s": dt,
                       "rim s": sum(v for k, v in hip.timings.items() if "smooth rim" in k),
                       "contact": hip.contact_area,
                       "femoral": _cartilage_row(hip.head, hip),
                       "acetabular": _cartilage_row(hip.socket, hip)}
                if smooth:
                    row["moved"] = sum(c.info["rim"]["moved_vertices"]
                                       for c in (hip.head, hip.socket))
                    row["added"] = sum(c.info["rim"]["added_vertices"]
                                       for c in (hip.head, hip.socket))
                    row["max move"] = max(c.info["rim"]["max_move"]
                                          for c in (hip.head, hip.socket))
                if mesh:
                    row.update(_mesh(hip))
                rows.append(row)
                print(f"  {label}, rim {row['rim']}: {dt:.1f} s", file=sys.stderr, flush=True)
    return rows


SIZES = (0.8, 1.0, 1.2, 1.6, 2.0)
BANDS = (2.0, 2.5, 3.0, 3.5, 4.0)


def _cases(kind: str, turns: int) -> list[tuple[str, np.ndarray, float, float]]:
    """(label, rotation, joint edge length, rim band) per variant of ``kind``."""
    from scipy.spatial.transform import Rotation

    from cargen_fe.bones.params import BoneMeshParams
    from cargen_fe.cartilage.params import ThicknessParams

    js, band = BoneMeshParams().joint_size, ThicknessParams().rim_width
    if kind == "sizes":
        return [(f"joint_size {x:g} mm", np.eye(3), x, band) for x in SIZES]
    if kind == "bands":
        return [(f"rim_width {x:g} mm", np.eye(3), js, x) for x in BANDS]
    rng = np.random.default_rng(1)
    cases = [("as read", np.eye(3), js, band)]
    for k in range(1, turns + 1):
        vec = rng.normal(size=3) * np.deg2rad(20.0) / np.sqrt(3.0)
        cases.append((f"turn {k} ({np.rad2deg(np.linalg.norm(vec)):.0f} deg)",
                      Rotation.from_rotvec(vec).as_matrix(), js, band))
    return cases


def run_variants(kind: str, turns: int = 0) -> list[dict]:
    """Contact area, coverages, mean thicknesses and the wedges' smallest scaled Jacobian of
    both rims per joint edge length (``kind="sizes"``), per rim band (``"bands"``) or per
    rigid rotation of the hip (``"turns"``)."""
    import dataclasses

    from cargen_fe.bones.adapt import adapt_bones
    from cargen_fe.bones.params import BoneMeshParams
    from cargen_fe.bones.read import JointBones
    from cargen_fe.cartilage.generate import generate_cartilage
    from cargen_fe.cartilage.params import CartilageParams
    from cargen_fe.config import override
    from cargen_fe.io import read_surface

    rows = []
    for name, (fp, pp) in _hips().items():
        femur, pelvis = read_surface(fp)[0], read_surface(pp)[0]
        centre = femur.points.mean(axis=0)
        graded = None
        for label, rot, js, band in _cases(kind, turns):
            if graded is None or kind != "bands":
                fe, pe = (dataclasses.replace(b, points=(b.points - centre) @ rot.T + centre)
                          for b in (femur, pelvis))
                mesh = BoneMeshParams(joint_size=js,
                                      far_size=max(BoneMeshParams().far_size, js))
                graded = adapt_bones(JointBones({"femur": fe, "pelvis": pe}), mesh,
                                     [("femur", "pelvis")])
            row: dict = {"hip": name, "case": label}
            for smooth in (False, True):
                hip = generate_cartilage(graded["femur"], graded["pelvis"],
                                         override(CartilageParams(),
                                                  {"rim.smooth": smooth,
                                                   "thickness.rim_width": band}))
                rims = [_cartilage_row(c, hip) for c in (hip.head, hip.socket)]
                row["smooth" if smooth else "triangles"] = {
                    "contact": hip.contact_area,
                    "coverage": tuple(r["coverage"] for r in rims),
                    "mean": tuple(r["mean"] for r in rims),
                    "wedge sj": tuple(r["wedge sj"] for r in rims)}
            rows.append(row)
            print(f"  {name}, {label}", file=sys.stderr, flush=True)
    return rows


def variant_table(rows: list[dict], markdown: bool) -> str:
    head = ["hip", "variant", "contact: triangles / smooth (mm^2)", "smooth against triangles",
            "coverage fem / ace, smooth (mm^2)", "mean thickness fem / ace: triangles",
            "smooth (mm)", "wedge min scaled Jacobian fem / ace: triangles", "smooth"]
    lines = []
    for r in rows:
        t, s = r["triangles"], r["smooth"]
        lines.append([r["hip"], r["case"], f"{t['contact']:.0f} / {s['contact']:.0f}",
                      _pct(t["contact"], s["contact"]),
                      f"{s['coverage'][0]:.0f} / {s['coverage'][1]:.0f}",
                      f"{t['mean'][0]:.3f} / {t['mean'][1]:.3f}",
                      f"{s['mean'][0]:.3f} / {s['mean'][1]:.3f}",
                      f"{t['wedge sj'][0]:.3f} / {t['wedge sj'][1]:.3f}",
                      f"{s['wedge sj'][0]:.3f} / {s['wedge sj'][1]:.3f}"])
    return _table(head, lines, markdown)


def _pct(a: float, b: float) -> str:
    return f"{100.0 * (b / a - 1.0):+.2f} %"


def tables(rows: list[dict], markdown: bool) -> str:
    head = ["hip", "rim", "coverage fem / ace (mm^2)", "contact (mm^2)",
            "mean thickness fem / ace (mm)", "rim length fem / ace (mm)",
            "sharp re-entrant corners fem / ace", "zigzag fem / ace (deg/cm)",
            "turning p95 fem / ace (deg)", "min triangle angle fem / ace (deg)",
            "wedge min scaled Jacobian fem / ace", "time (s): rim / all"]
    lines = []
    base: dict | None = None
    for r in rows:
        f, a = r["femoral"], r["acetabular"]
        if r["rim"] == "triangles":
            base = r
        rel = ""
        if r["rim"] == "smooth" and base is not None and base["hip"] == r["hip"]:
            rel = (f" ({_pct(base['femoral']['coverage'], f['coverage'])} / "
                   f"{_pct(base['acetabular']['coverage'], a['coverage'])})")
        crel = (f" ({_pct(base['contact'], r['contact'])})"
                if rel and base is not None else "")
        lines.append([r["hip"], r["rim"], f"{f['coverage']:.0f} / {a['coverage']:.0f}{rel}",
                      f"{r['contact']:.0f}{crel}", f"{f['mean']:.3f} / {a['mean']:.3f}",
                      f"{f['rim length']:.0f} / {a['rim length']:.0f}",
                      f"{f['re-entrant']} / {a['re-entrant']}",
                      f"{f['zigzag']:.0f} / {a['zigzag']:.0f}",
                      f"{f['turning p95']:.1f} / {a['turning p95']:.1f}",
                      f"{f['min angle']:.1f} / {a['min angle']:.1f}",
                      f"{f['wedge sj']:.3f} / {a['wedge sj']:.3f}",
                      f"{r['rim s']:.2f} / {r['s']:.1f}"])
    out = [_table(head, lines, markdown)]
    cut = [r for r in rows if r["rim"] == "smooth"]
    if cut:
        out.append(_table(["hip", "vertices moved onto the rim", "vertices added",
                           "largest move (mm)"],
                          [[r["hip"], str(r["moved"]), str(r["added"]), f"{r['max move']:.2f}"]
                           for r in cut], markdown))
    meshed = [r for r in rows if "passed" in r]
    if meshed:
        out.append(_table(
            ["hip", "rim", "gate", "femur tets: min scaled Jacobian / dihedral",
             "pelvis tets: min scaled Jacobian / dihedral", "mesh stage (s)"],
            [[r["hip"], r["rim"], "pass" if r["passed"] else "FAIL",
              f"{r['femur_bone sj']:.3f} / {r['femur_bone dihedral']:.1f}",
              f"{r['pelvis_bone sj']:.3f} / {r['pelvis_bone dihedral']:.1f}",
              f"{r['mesh s']:.1f}"] for r in meshed], markdown))
    return "\n\n".join(out)


def _table(head: list[str], lines: list[list[str]], markdown: bool) -> str:
    if markdown:
        return "\n".join(["| " + " | ".join(head) + " |",
                          "|" + "---|" * len(head)] + ["| " + " | ".join(x) + " |"
                                                       for x in lines])
    w = [max(len(h), *(len(x[i]) for x in lines)) for i, h in enumerate(head)]
    return "\n".join(["  ".join(h.ljust(w[i]) for i, h in enumerate(head))]
                     + ["  ".join(x[i].ljust(w[i]) for i in range(len(head))) for x in lines])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", action="store_true", help="also mesh the bones (TetGen)")
    ap.add_argument("--full", action="store_true", help="also the bones as segmented")
    ap.add_argument("--markdown", action="store_true", help="Markdown tables")
    ap.add_argument("--sizes", action="store_true",
                    help="both rims at joint edge lengths 0.8-2 mm")
    ap.add_argument("--bands", action="store_true",
                    help="both rims with rim bands (thickness.rim_width) of 2-4 mm")
    ap.add_argument("--turns", type=int, default=0, metavar="N",
                    help="both rims after N rigid rotations of the hip")
    a = ap.parse_args()
    if not HIP.is_dir():
        print(f"shared hip not found at {HIP}")
        return 1
    kind = "sizes" if a.sizes else "bands" if a.bands else "turns" if a.turns else ""
    if kind:
        print(variant_table(run_variants(kind, a.turns), a.markdown))
        return 0
    print(tables(run(a.mesh, a.full), a.markdown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
