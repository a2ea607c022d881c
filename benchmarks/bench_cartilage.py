"""Per-stage times of cartilage generation on the shared hip (and on it upsampled 4x).

Run: python benchmarks/bench_cartilage.py [--upsample]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HIP = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cargen-hip"


def run(femur_path: Path, pelvis_path: Path, label: str) -> float:
    from cargen_fe.cartilage.generate import generate_hip_cartilage
    from cargen_fe.io import read_surface

    t0 = time.perf_counter()
    femur, _ = read_surface(femur_path)
    pelvis, _ = read_surface(pelvis_path)
    t_read = time.perf_counter() - t0
    hip = generate_hip_cartilage(femur, pelvis)
    total = time.perf_counter() - t0
    print(f"== {label}: femur {femur.n_faces} faces, pelvis {pelvis.n_faces} faces")
    print(f"  {'read and clean':<28}{t_read:8.3f} s")
    for k, v in hip.timings.items():
        print(f"  {k:<28}{v:8.3f} s")
    print(f"  {'TOTAL (wall)':<28}{total:8.3f} s")
    print(hip.table())
    return total


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--upsample", action="store_true",
                    help="also run on the bones upsampled 4x (loop subdivision)")
    a = ap.parse_args()
    if not HIP.is_dir():
        print(f"shared hip not found at {HIP}")
        return 1
    base = run(HIP / "lfemur.stl", HIP / "lpelvis.stl", "shared hip")
    if a.upsample:
        import tempfile

        import igl

        from cargen_fe.io import read_surface, write_surface
        from cargen_fe.surface import Surface

        with tempfile.TemporaryDirectory() as d:
            paths = []
            for name in ("lfemur", "lpelvis"):
                s, _ = read_surface(HIP / f"{name}.stl")
                v, f = igl.upsample(s.points, s.faces, 1)
                paths.append(write_surface(Path(d) / f"{name}4.ply", Surface(v, f)))
            big = run(paths[0], paths[1], "shared hip upsampled 4x")
        print(f"4x triangles: {big / base:.2f}x time (n log n would be about 4.5x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
