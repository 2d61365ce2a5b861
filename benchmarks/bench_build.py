# ruff: noqa: T201  (a benchmark prints its table)
"""Building a lattice's rod problem: geometry, network, supports, and a sweep design.

For each n x n array of the paper's magnetic cell (t = 1 mm, 8 elements per strut, default
joints, the paper's magnetization) it times, as medians of CPU time (``time.process_time``)
over repeats after one warm-up:

* ``tile``: the cell and ``lattices.tile`` (the geometry);
* ``network``: ``lattices.build_network`` (nodes, ribs as rods with their joint zones);
* ``problem``: ``lattices.planar_problem`` (network, in-plane constraints, rollers);
* ``element arrays``: ``Network.element_arrays`` of a fresh network (what ``System`` reads);

and, with ``--design``, one sweep design's build (``rodmag.app.designs.build_design``, the
6 x 6 array at the design default of 8 elements per strut) and its whole evaluation.

Usage::

    python benchmarks/bench_build.py                  # 6, 25, 50
    python benchmarks/bench_build.py --sizes 6 100 --design
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import lattices as lt
import rodmag as rm
from rodmag.app import designs

MATERIAL = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
DESIGN = {"family": "reentrant", "h": 6e-3, "l": 4e-3, "alpha_deg": 60.0, "depth": 1e-3,
          "nx": 6, "ny": 6, "magnetization": "paper", "field": 0.04, "model": "continuum",
          "elements_per_strut": 8, "t": 1e-3}


def _median_cpu(fn, repeats: int) -> float:
    fn()  # warm-up (numba kernels, caches)
    times = []
    for _ in range(repeats):
        c0 = time.process_time()
        fn()
        times.append(time.process_time() - c0)
    return statistics.median(times)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[6, 25, 50])
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--design", action="store_true", help="also time a sweep design")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f}; CPU ms, medians")
    print("| array | nodes | elements | tile | network | problem | element arrays |")
    print("|---|---|---|---|---|---|---|")
    for n in args.sizes:
        repeats = args.repeats or (21 if n <= 12 else 5 if n <= 50 else 2)
        def tile(n=n):
            return lt.tile(lt.paper_magnetic_cell(t=1e-3), n, n)

        geo = tile()

        def network(geo=geo):
            return lt.build_network(geo, MATERIAL, elements_per_strut=8,
                                    magnetization=lt.paper_pattern())

        def problem(geo=geo):
            return lt.planar_problem(geo, MATERIAL, elements_per_strut=8,
                                     magnetization=lt.paper_pattern())

        net, _ = network()

        def arrays(geo=geo):
            fresh, _ = network()
            c0 = time.process_time()
            fresh.element_arrays()
            return time.process_time() - c0

        arrays()
        t_arrays = statistics.median(arrays() for _ in range(repeats))
        row = [_median_cpu(f, repeats) for f in (tile, network, problem)]
        print(f"| {n} x {n} | {net.n_nodes} | {net.n_elements} | "
              + " | ".join(f"{1e3 * t:.1f}" for t in (*row, t_arrays)) + " |")
    if args.design:
        t_build = _median_cpu(lambda: designs.build_design(DESIGN), 21)
        t_eval = _median_cpu(lambda: designs.evaluate(DESIGN), 21)
        print()
        print("| sweep design (6 x 6, 8 elements per strut) | CPU ms |")
        print("|---|---|")
        print(f"| build_design | {1e3 * t_build:.1f} |")
        print(f"| evaluate (build, solve, measure) | {1e3 * t_eval:.1f} |")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
