# ruff: noqa: T201  (a benchmark prints its table)
"""Where the time of a lattice solve goes: element kernel, assembly, factorisation, solve,
the rest (Python), before/after the LDL^T path, interleaved in one run.

Each size is the S4-type planar re-entrant array of ``bench_lattice`` (n x n paper cells,
8 elements per strut, B = 0.04 T, one load step). Variants, run in turn within every
repeat so the load of the shared machine hits them alike:

* ``superlu``  -- ``linsolve.set_backend("superlu")`` (the engine before the LDL^T path)
* ``ldl``      -- the default: LDL^T with the symbolic analysis reused
* ``ldl-norelax`` -- the default without the position relaxation (``relax_positions=False``)

``element kernel`` is the full element kernel (12 x 12 tangents), ``position kernel`` the
positions-only kernel of the relaxation (``rodmag.element.evaluate_positions``; 0 for an
engine without it).

Times are medians over the repeats (after one warm-up solve per variant) in ms of CPU
time (``time.process_time``, all threads: on the shared, loaded machine wall times swing
by 3x; ``wall ms`` is given beside); ``system build`` is the
``System`` constructed inside ``rm.solve`` (DOF maps, checks, assembly patterns),
and ``python/other`` the rest. The ``ratio`` column is the variant's total over the first
variant's total of the same size; ``peak RSS`` is the process's peak so far (run one size
per process to read it per size).

Usage::

    python benchmarks/bench_profile.py                # 6, 50
    python benchmarks/bench_profile.py --sizes 6 50 100 --repeats 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import rodmag as rm  # noqa: E402
from rodmag import assembly, linsolve, solver, system  # noqa: E402

_T = defaultdict(float)
_N = defaultdict(int)


_CLOCK = time.process_time  # CPU time: the shared machine's load inflates wall times


def _timed(name, fn):
    def wrapper(*a, **k):
        t0 = _CLOCK()
        try:
            return fn(*a, **k)
        finally:
            _T[name] += _CLOCK() - t0
            _N[name] += 1
    return wrapper


class _TimedFactor:
    def __init__(self, f):
        self._f = f

    def solve(self, b):
        t0 = _CLOCK()
        try:
            return self._f.solve(b)
        finally:
            _T["solve"] += _CLOCK() - t0
            _N["solve"] += 1

    def __getattr__(self, name):
        return getattr(self._f, name)


def _instrument():
    solver.System.__init__ = _timed("system build", solver.System.__init__)
    system.evaluate_elements = _timed("element kernel", system.evaluate_elements)
    if hasattr(system, "evaluate_planar"):  # the planar kernel of a planar model
        system.evaluate_planar = _timed("element kernel", system.evaluate_planar)
    if hasattr(system, "evaluate_positions"):  # the positions-only kernel of the relaxation
        system.evaluate_positions = _timed("position kernel", system.evaluate_positions)
    if hasattr(system, "evaluate_planar_positions"):  # ... and its planar form
        system.evaluate_planar_positions = _timed("position kernel",
                                                  system.evaluate_planar_positions)
    assembly.Pattern.assemble = _timed("assembly", assembly.Pattern.assemble)
    system.scatter_vector = _timed("assembly", system.scatter_vector)
    solver.scatter_vector = _timed("assembly", solver.scatter_vector)
    fac = _timed("factorisation", linsolve.factorize)
    solver.factorize = lambda *a, **k: _TimedFactor(fac(*a, **k))


VARIANTS = {
    "superlu": ("superlu", True),
    "ldl": ("auto", True),
    "ldl-norelax": ("auto", False),
}
DEFAULT_VARIANTS = ("superlu", "ldl")
PARTS = ("system build", "element kernel", "position kernel", "assembly", "factorisation",
         "solve")


def run(n, variant, net, field):
    backend, relax = VARIANTS[variant]
    linsolve.set_backend(backend)
    opts = rm.SolverOptions(relax_positions=relax)
    _T.clear()
    _N.clear()
    t0, c0 = time.perf_counter(), time.process_time()
    res = rm.solve(net, field, steps=1, options=opts)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    row = {p: _T[p] for p in PARTS}
    row["total"] = total
    row["cpu"] = cpu
    row["python/other"] = cpu - sum(row[p] for p in PARTS)
    row["factorisations"] = _N["factorisation"]
    row["iterations"] = res.total_iterations
    row["converged"] = res.converged
    return row


def _peak_rss_gib() -> float:
    """Peak resident memory of this process so far, GiB (run one size per process to
    read it per size)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[6, 50])
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS),
                    choices=list(VARIANTS))
    args = ap.parse_args(argv)
    from bench_lattice import build

    _instrument()
    field = rm.UniformField([0.0, 0.04, 0.0])
    print("| size | variant | DOFs | its | factorisations | system build | element kernel | "
          "position kernel | assembly | factorisation | solve | python/other | wall ms | "
          "CPU ms | ratio | peak RSS GiB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        repeats = args.repeats or (7 if n <= 12 else 3 if n <= 50 else 1)
        _, net = build(n)
        rows = defaultdict(list)
        for v in args.variants:  # warm-up (compilation, symbolic analysis of the pattern)
            run(n, v, net, field)
        for _ in range(repeats):
            for v in args.variants:
                rows[v].append(run(n, v, net, field))
        base = statistics.median(r["cpu"] for r in rows[args.variants[0]])
        for v in args.variants:
            med = {k: statistics.median(r[k] for r in rows[v])
                   for k in (*PARTS, "python/other", "total", "cpu")}
            r0 = rows[v][0]
            print(f"| {n} x {n} | {v} | {6 * net.n_nodes} | {r0['iterations']} | "
                  f"{r0['factorisations']} | "
                  + " | ".join(f"{1e3 * med[p]:.1f}" for p in (*PARTS, "python/other"))
                  + f" | {1e3 * med['total']:.1f} | {1e3 * med['cpu']:.1f} | "
                  f"{med['cpu'] / base:.2f} | "
                  f"{_peak_rss_gib():.2f} |")
        sys.stdout.flush()
    linsolve.set_backend("auto")


if __name__ == "__main__":
    main()
