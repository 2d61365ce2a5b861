# ruff: noqa: T201  (a benchmark prints its table)
"""Time the numeric LDL^T of the lattice tangent: simplicial, supernodal and node-blocked.

For each n x n planar S4-type array of ``bench_lattice.build`` (the tangent of the
continuum magnetic model at the reference state, B = 0.04 T along +y, free DOFs only) it
builds the symbolic analyses once, then factorises the same K ``repeats`` times with each
numeric kernel of ``rodmag.linsolve`` (``_ldl(K, kernel=...)``: the simplicial
``_ldl_numeric``, the supernodal ``_sn_numeric`` and the node-blocked
``rodmag._blockldl``), interleaved (one of each per round, so that all see the same machine
load), after one warm-up of each. Printed, as a markdown table: n, nnz(K), nnz(L) (strict
lower, no explicit zeros), the median CPU time (``time.process_time``) of one
factorisation with ``_ldl``'s own overhead and of one solve (backward-error check
included) for each kernel, each kernel's factorisation time over the simplicial one's,
the factor's memory (values and indices: for the blocked kernel its blocks, padding
included, and the per-pattern update targets and assembly map) and the process's peak RSS
at the end of the size. The load average is printed first and last: the machine is
shared, compare the ratios.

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


KERNELS = ("simplicial", "supernodal", "blocked")


def time_size(n: int, repeats: int) -> dict:
    K = tangent(n)
    sym = ls._symbolic(K).supernodes()
    blk = sym.block
    b = np.random.default_rng(0).normal(size=K.shape[0])
    times = {k: [] for k in KERNELS}
    solves = {k: [] for k in KERNELS}
    D = {}
    for r in range(repeats + 1):  # round 0 is the warm-up
        for k in KERNELS:
            f, cpu, _ = _timed(lambda k=k: ls._ldl(K, kernel=k))
            _, scpu, _ = _timed(lambda f=f: f.solve(b))
            D[k] = np.sort(f.D[blk.slot]) if k == "blocked" else np.sort(f.D)
            if r > 0:
                times[k].append(cpu)
                solves[k].append(scpu)
            f = None  # a supernodal factor hands its values to the next one
    # one order for the scalar kernels; the blocked one has its own, and the same inertia
    assert np.allclose(D["supernodal"], D["simplicial"], rtol=1e-8,
                       atol=1e-12 * np.abs(D["simplicial"]).max())
    assert np.count_nonzero(D["blocked"] < 0) == np.count_nonzero(D["simplicial"] < 0)
    mb = 2.0**-20
    med = {k: statistics.median(times[k]) for k in KERNELS}
    return dict(
        size=n, n=K.shape[0], nnz_K=K.nnz, nnz_L=sym.nnz_L,
        fact={k: med[k] for k in KERNELS},
        ratio={k: med[k] / med["simplicial"] for k in KERNELS},
        solve={k: statistics.median(solves[k]) for k in KERNELS},
        mb={"simplicial": (sym.nnz_L * 12 + sym.n * 8) * mb,
            "supernodal": (sym.nnz_Lx * 8 + sym.n * 8) * mb,
            "blocked": (blk.n_values * 8 + blk.G * blk.b * 8 + blk.Li.size * 4
                        + blk.tgt.size * 4 + blk.tptr.size * 8 + blk.amap.size * 8) * mb},
        rss=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2.0**20,
        repeats=repeats, default=sym.kernel)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[6, 25, 50])
    ap.add_argument("--repeats", type=int, default=None,
                    help="timed rounds per size (default 9 up to 25 x 25, 5 at 50, 3 above)")
    args = ap.parse_args(argv)
    print(f"load average at the start: {os.getloadavg()[0]:.2f} (2 cores)")
    print("| size | n | nnz(K) | nnz(L) | factorisation ms simplicial / supernodal / blocked "
          "| ratio to simplicial | solve ms | factor MB | peak RSS GiB | default |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        reps = args.repeats or (9 if n <= 25 else 5 if n <= 50 else 3)
        r = time_size(n, reps)

        def three(d, fmt):
            return " / ".join(fmt.format(d[k]) for k in KERNELS)
        print(f"| {r['size']} x {r['size']} | {r['n']} | {r['nnz_K']} | {r['nnz_L']} | "
              f"{three({k: 1e3 * v for k, v in r['fact'].items()}, '{:.2f}')} | "
              f"{three(r['ratio'], '{:.2f}')} | "
              f"{three({k: 1e3 * v for k, v in r['solve'].items()}, '{:.2f}')} | "
              f"{three(r['mb'], '{:.1f}')} | {r['rss']:.2f} | {r['default']} |", flush=True)
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
