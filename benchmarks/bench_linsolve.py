# ruff: noqa: T201  (a benchmark prints its table)
"""Time the numeric LDL^T of the lattice tangent: simplicial against supernodal.

For each n x n planar S4-type array of ``bench_lattice.build`` (the tangent of the
continuum magnetic model at the reference state, B = 0.04 T along +y, free DOFs only) it
builds the symbolic analysis once, then factorises the same K ``repeats`` times with the
simplicial kernel (``_ldl_numeric``) and the supernodal one (``_sn_numeric``),
interleaved (one of each per round, so that both see the same machine load), after one
warm-up of each. Printed: n, nnz(K), nnz(L) (strict lower, no explicit zeros), the
supernodal values stored (the lower trapezoid of each supernode: D and the explicit
zeros of relaxed amalgamation included), the supernodes, the median CPU
(``time.process_time``) and wall times of one factorisation, their ratio, one solve, the
factor's memory (values and indices of each kernel) and the process's peak RSS at the
end of the size. The load average is printed first and last: the machine is shared,
compare the ratios.

Usage::

    python benchmarks/bench_linsolve.py                 # 6, 25, 50
    python benchmarks/bench_linsolve.py --sizes 100 --repeats 3   # ~30 s build, ~3 GiB
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))

from bench_lattice import build  # noqa: E402

import rodmag as rm  # noqa: E402
from rodmag import linsolve as ls  # noqa: E402
from rodmag.system import System  # noqa: E402


def tangent(n: int):
    _, net = build(n)
    s = System(net, rm.UniformField([0.0, 0.04, 0.0]), "continuum", ())
    _, K, _, _ = s.evaluate(s.initial_state(), 1.0)
    return K


def _timed(fn):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - t0


def time_size(n: int, repeats: int) -> dict:
    K = tangent(n)
    sym, t_sym, _ = _timed(lambda: ls._symbolic(K).supernodes())
    b = np.random.default_rng(0).normal(size=K.shape[0])
    times = {False: [], True: []}
    solves = {False: [], True: []}
    D = {}
    for r in range(repeats + 1):  # round 0 is the warm-up
        for sn in (False, True):
            f, cpu, wall = _timed(lambda sn=sn: ls._ldl(K, supernodal=sn))
            _, scpu, _ = _timed(lambda f=f: f.solve(b))
            D[sn] = f.D
            if r > 0:
                times[sn].append((cpu, wall))
                solves[sn].append(scpu)
            f = None  # a supernodal factor hands its values to the next one
    assert np.allclose(D[True], D[False], rtol=1e-8, atol=1e-12 * np.abs(D[False]).max())
    med = {sn: np.median(np.array(times[sn]), axis=0) for sn in times}
    mb = 2.0**-20
    return dict(
        size=n, n=K.shape[0], nnz_K=K.nnz, nnz_L=sym.nnz_L, nnz_Lx=sym.nnz_Lx,
        supernodes=sym.n_super, symbolic=t_sym,
        simp_cpu=med[False][0], simp_wall=med[False][1],
        sn_cpu=med[True][0], sn_wall=med[True][1],
        ratio=med[False][0] / med[True][0],
        simp_solve=statistics.median(solves[False]), sn_solve=statistics.median(solves[True]),
        simp_mb=(sym.nnz_L * 12 + sym.n * 8) * mb, sn_mb=(sym.nnz_Lx * 8 + sym.n * 8) * mb,
        rss=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2.0**20,
        repeats=repeats, default="supernodal" if sym.supernodal else "simplicial")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[6, 25, 50])
    ap.add_argument("--repeats", type=int, default=None,
                    help="timed rounds per size (default 9 up to 25 x 25, 5 at 50, 3 above)")
    args = ap.parse_args(argv)
    print(f"load average at the start: {os.getloadavg()[0]:.2f} (2 cores)")
    print("size        n    nnz(K)    nnz(L)  stored(sn)  supern. | simplicial ms   "
          "supernodal ms   ratio | solve ms simp/sn | factor MB simp/sn | peak RSS GiB | "
          "default")
    print("                                                          |  cpu    wall    "
          "cpu    wall     cpu  |                  |                   |              |")
    for n in args.sizes:
        reps = args.repeats or (9 if n <= 25 else 5 if n <= 50 else 3)
        r = time_size(n, reps)
        print(f"{r['size']:>3}x{r['size']:<3} {r['n']:>8} {r['nnz_K']:>9} {r['nnz_L']:>9} "
              f"{r['nnz_Lx']:>11} {r['supernodes']:>8} | {1e3 * r['simp_cpu']:6.1f} "
              f"{1e3 * r['simp_wall']:6.1f}  {1e3 * r['sn_cpu']:6.1f} {1e3 * r['sn_wall']:6.1f}"
              f"  {r['ratio']:5.2f}x | {1e3 * r['simp_solve']:6.1f} {1e3 * r['sn_solve']:6.1f}"
              f"     | {r['simp_mb']:7.1f} {r['sn_mb']:7.1f}   | {r['rss']:8.2f}     | "
              f"{r['default']}", flush=True)
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
