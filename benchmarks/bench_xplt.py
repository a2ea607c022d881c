"""Benchmark the plot-file reader: 1M tet elements x 10 states must read in <= 5 s.

Writes a synthetic plot file with FEBio 4's chunk layout (tests/_xplt_writer.py): a box of
tets, ``displacement`` per node and ``stress`` (6 floats) per element in every state, then
times :func:`cargen_fe.febio.xplt.read_xplt` on it and prints the result.

    python3 benchmarks/bench_xplt.py                # 1,053,696 tets x 10 states
    python3 benchmarks/bench_xplt.py --compressed   # zlib-compressed states
    python3 benchmarks/bench_xplt.py --summary      # also time the results summary
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from _xplt_writer import State, Var, block_tets, write_xplt  # noqa: E402

from cargen_fe.febio.xplt import read_xplt  # noqa: E402

LIMIT_S = 5.0


def make_file(path: Path, n_elements: int, n_states: int, compressed: bool) -> tuple[int, int]:
    n = max(1, math.ceil((n_elements / 6) ** (1 / 3)))
    pts, tets = block_tets(n, n, n, h=0.1)
    half = len(tets) // 2
    domains = [("femur_cart", "tet4", 1, np.arange(1, half + 1), tets[:half]),
               ("pelvis_cart", "tet4", 2, np.arange(half + 1, len(tets) + 1), tets[half:])]
    variables = [Var("displacement", "node", 3, "node"), Var("stress", "domain", 6, "item")]
    rng = np.random.default_rng(0)
    base = rng.normal(size=(len(tets), 6)).astype(np.float32)
    disp = rng.normal(scale=1e-3, size=(len(pts), 3)).astype(np.float32)
    states = []
    for k in range(n_states):
        f = np.float32((k + 1) / n_states)
        s = base * f
        states.append(State(time=(k + 1) / n_states,
                            data={"displacement": disp * f,
                                  "stress": {0: s[:half], 1: s[half:]}}))
    write_xplt(path, pts, domains, variables, states, compression=int(compressed))
    return len(tets), len(pts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, default=1_000_000)
    ap.add_argument("--states", type=int, default=10)
    ap.add_argument("--compressed", action="store_true")
    ap.add_argument("--summary", action="store_true", help="also time summarise()")
    ap.add_argument("--repeat", type=int, default=3, help="read this many times, report best")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_xplt_") as tmp:
        path = Path(tmp) / "bench.xplt"
        t0 = time.perf_counter()
        n_el, n_nodes = make_file(path, args.elements, args.states, args.compressed)
        t_write = time.perf_counter() - t0
        size = path.stat().st_size / 2**20
        print(f"wrote {path.name}: {n_el:,} tets, {n_nodes:,} nodes, {args.states} states, "
              f"{'compressed' if args.compressed else 'plain'}, {size:.0f} MiB in "
              f"{t_write:.1f} s")
        best = math.inf
        plot = None
        for _ in range(max(1, args.repeat)):
            plot = None
            t0 = time.perf_counter()
            plot = read_xplt(path)
            best = min(best, time.perf_counter() - t0)
        assert plot is not None and plot.n_states == args.states
        assert plot.mesh.n_elements == n_el
        stress = plot.element_data("stress", "pelvis_cart")
        assert stress.shape[1] == 6
        verdict = "OK" if best <= LIMIT_S else "TOO SLOW"
        print(f"read_xplt: {best:.2f} s (best of {args.repeat}; limit {LIMIT_S:.0f} s) "
              f"-> {verdict}")
        if args.summary:
            from cargen_fe.results.summary import summarise

            t0 = time.perf_counter()
            s = summarise(plot, states=[-1])
            print(f"summarise (last state, {n_el:,} elements, with neighbour jumps): "
                  f"{time.perf_counter() - t0:.2f} s; femur_cart vM max "
                  f"{s.final.domain('femur_cart').vm_max:.3g}")
    return 0 if best <= LIMIT_S else 1


if __name__ == "__main__":
    sys.exit(main())
