# ruff: noqa: T201  (a benchmark prints its table)
"""Where the resident memory of a lattice solve goes, phase by phase.

One S4-type planar re-entrant array of ``bench_lattice.build`` (n x n paper cells, 8
elements per strut, B = 0.04 T along +y, one load step, the default solver) is built and
solved once while a background thread samples the process's resident set (VmRSS of
/proc/self/status) every ``--interval`` ms. The phases are marked by wrapping the
functions that run them (network build, System build, the two assembly patterns, the
rigid-body check, the fill-reducing order, the rest of the symbolic analysis, the
supernodes, the numeric factorisations, the element and position kernels, assembly,
solves); the sample's phase is the innermost one running. Printed per phase: the calls,
the RSS when it was first entered and when it last returned, and the highest RSS sampled
while it was the innermost phase (``peak``); then the largest arrays held by the System,
its patterns and their symbolic analyses at the end (an inventory, MiB).

RSS includes numba's and numpy's allocations alike (tracemalloc misses those made inside
compiled kernels). Run one size per process: the peak is the process's.

Usage::

    python benchmarks/bench_memory.py --size 100
    python benchmarks/bench_memory.py --size 6 --interval 1
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import rodmag as rm  # noqa: E402
from rodmag import assembly, linsolve, solver, system  # noqa: E402

_STACK: list = [None]  # records of the running phases, innermost last
_CALLS: list = []  # one record per call, in the order they were entered
_LOCK = threading.Lock()


def rss_bytes() -> int:
    """Current resident set of this process, bytes (VmRSS)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


class Sampler(threading.Thread):
    """Samples VmRSS every ``interval`` s and charges it to the innermost phase."""

    def __init__(self, interval: float):
        super().__init__(daemon=True)
        self.interval = interval
        self.stop = threading.Event()
        self.peak = (0, "")

    def run(self):
        while not self.stop.is_set():
            r = rss_bytes()
            with _LOCK:
                rec = _STACK[-1]
                if rec is not None:
                    rec["peak"] = max(rec["peak"], r)
                if r > self.peak[0]:
                    self.peak = (r, " > ".join(c["name"] for c in _STACK[1:]))
            time.sleep(self.interval)


def _phase(name, fn, label=None):
    def wrapper(*a, **k):
        r = rss_bytes()
        with _LOCK:
            rec = dict(name=label(*a, **k) if label else name, depth=len(_STACK) - 1,
                       enter=r, exit=r, peak=r, time=0.0)
            _CALLS.append(rec)
            _STACK.append(rec)
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            r = rss_bytes()
            with _LOCK:
                _STACK.pop()
                rec["exit"] = r
                rec["peak"] = max(rec["peak"], r)
                rec["time"] = time.perf_counter() - t0
    return wrapper


def _pattern_label(self, edofs, row_map, col_map, local_dofs=None):
    return "pattern (free)" if local_dofs is None else "pattern (positions)"


def _instrument():
    solver.System.__init__ = _phase("System build", solver.System.__init__)
    assembly.Pattern.__init__ = _phase("pattern", assembly.Pattern.__init__, _pattern_label)
    system.System._check_rigid_body_modes = _phase(
        "rigid-body check", system.System._check_rigid_body_modes)
    system.evaluate_elements = _phase("element kernel", system.evaluate_elements)
    system.evaluate_positions = _phase("position kernel", system.evaluate_positions)
    if hasattr(system, "evaluate_planar"):  # the planar kernel of a planar model
        system.evaluate_planar = _phase("element kernel", system.evaluate_planar)
    assembly.Pattern.assemble = _phase("assembly", assembly.Pattern.assemble)
    linsolve._Symbolic.__init__ = _phase("symbolic", linsolve._Symbolic.__init__)
    linsolve._fill_reducing_order = _phase("ordering", linsolve._fill_reducing_order)
    linsolve._Symbolic.supernodes = _phase("supernodes", linsolve._Symbolic.supernodes)
    linsolve._ldl = _phase("factorisation", linsolve._ldl)
    linsolve._sn_numeric = _phase("numeric (supernodal)", linsolve._sn_numeric)
    linsolve.LDLFactor.solve = _phase("solve", linsolve.LDLFactor.solve)


def _arrays(obj, prefix, out, depth=0, seen=None):
    """(name, bytes, dtype, shape) of the numpy arrays among obj's attributes (and those of
    its tuples, lists and rodmag objects, three levels deep), each object once."""
    seen = set() if seen is None else seen
    if depth > 3 or id(obj) in seen:
        return
    seen.add(id(obj))
    items = vars(obj).items() if hasattr(obj, "__dict__") else []
    for k, v in items:
        name = f"{prefix}.{k}"
        for i, x in enumerate(v if isinstance(v, (tuple, list)) else [v]):
            nm = f"{name}[{i}]" if isinstance(v, (tuple, list)) else name
            if isinstance(x, np.ndarray):
                if id(x) not in seen:
                    seen.add(id(x))
                    out.append((nm, x.nbytes, str(x.dtype), x.shape))
            elif hasattr(x, "__dict__") and type(x).__module__.startswith("rodmag") \
                    and k not in ("network", "field"):
                _arrays(x, nm, out, depth + 1, seen)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=100)
    ap.add_argument("--solves", type=int, default=1,
                    help="solves in turn (2: as bench_profile's warm-up and timed solve)")
    ap.add_argument("--interval", type=float, default=2.0, help="sampling interval, ms")
    ap.add_argument("--inventory", type=float, default=4.0,
                    help="list held arrays of at least this many MiB")
    args = ap.parse_args(argv)
    from bench_lattice import build

    _instrument()
    sampler = Sampler(args.interval * 1e-3)
    sampler.start()
    t0 = time.perf_counter()
    base = rss_bytes()
    _, net = _phase("network build", lambda: build(args.size))()
    res = None
    for k in range(args.solves):  # later solves reuse the cached patterns and analyses
        res = None  # as bench_profile: the previous result (and its System) is dropped
        res = _phase(f"rm.solve {k + 1}", lambda: rm.solve(
            net, rm.UniformField([0.0, 0.04, 0.0]), steps=1))()
    wall = time.perf_counter() - t0
    sampler.stop.set()
    sampler.join()
    gib = 2.0**-30
    print(f"size {args.size} x {args.size}: {6 * net.n_nodes} DOFs, {net.n_elements} "
          f"elements, {res.total_iterations} iterations, converged {res.converged}; "
          f"wall {wall:.1f} s (instrumented)")
    print(f"RSS at the start {base * gib:.3f} GiB; peak sampled {sampler.peak[0] * gib:.3f} "
          f"GiB in {sampler.peak[1]}; ru_maxrss "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.3f} GiB")
    print("\nphases in the order they ran (nested ones indented; repeated calls of a phase "
          "merged: the first one's RSS in, the last one's out, the highest peak)")
    print("| phase | calls | time s | RSS in GiB | RSS out GiB | peak GiB |")
    print("|---|---|---|---|---|---|")
    merged = []
    for rec in _CALLS:
        last = merged[-1] if merged else None
        if last and last["name"] == rec["name"] and last["depth"] == rec["depth"]:
            last.update(calls=last["calls"] + 1, exit=rec["exit"],
                        peak=max(last["peak"], rec["peak"]), time=last["time"] + rec["time"])
        else:
            merged.append(dict(rec, calls=1))
    for rec in merged:
        print(f"| {'. ' * rec['depth']}{rec['name']} | {rec['calls']} | {rec['time']:.2f} | "
              f"{rec['enter'] * gib:.3f} | {rec['exit'] * gib:.3f} | {rec['peak'] * gib:.3f} |")
    out = []
    _arrays(res.system, "system", out)
    mib = 2.0**-20
    total = sum(v[1] for v in out)
    print(f"\narrays held by the last System at the end: {total * mib:.0f} MiB in all (each "
          f"array once, views counted in full)")
    print("| array | MiB | dtype | shape |")
    print("|---|---|---|---|")
    for name, nb, dt, shape in sorted(out, key=lambda v: -v[1]):
        if nb * mib >= args.inventory:
            print(f"| {name} | {nb * mib:.1f} | {dt} | {shape} |")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
