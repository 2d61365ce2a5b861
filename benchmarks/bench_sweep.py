"""Sweep throughput: 6 x 6 magnetic arrays per second, serial, local pool and Dask.

Run: ``python benchmarks/bench_sweep.py`` (1000 designs per run; ``--quick``: 40).

Each design is the paper's S4 array (:func:`rodmag.app.designs.evaluate`): the magnetic cell
(h = 6 mm, l = 4 mm, alpha = 60 deg, depth 1 mm) tiled 6 x 6, the paper's magnetization,
B = 0.04 T along +y, rollers left and bottom, continuum magnetic model, 4 elements per strut
(912 elements, 852 nodes), strut width t spread evenly over 0.8 to 1.2 mm (every design
distinct). Rows:

* ``serial``: ``workers=1``, in this process, numba threads limited to 1 (the baseline of the
  parallel efficiency) and left at numba's default (all cores);
* ``pool``: ``workers=k`` local processes, one numba thread each;
* ``dask``: a ``LocalCluster`` of k single-threaded worker processes (started before the clock).

Wall time covers the whole :func:`rodmag.app.sweep.sweep` call (pool start-up and per-worker
warm-up included; the serial rows are warmed before the clock). Parallel efficiency =
rate / (k x serial rate with one thread). "steady /s" counts designs per second between the
first and the last completion, without start-up.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from rodmag.app import designs
from rodmag.app.sweep import Parameter, SweepSpec, sweep

FIXED = {"family": "reentrant", "h": 6e-3, "l": 4e-3, "alpha_deg": 60.0, "depth": 1e-3,
         "nx": 6, "ny": 6, "magnetization": "paper", "field": 0.04, "model": "continuum"}


def _spec(n: int, elements: int) -> SweepSpec:
    return SweepSpec((Parameter("t", low=0.8e-3, high=1.2e-3, num=n),),
                     fixed={**FIXED, "elements_per_strut": elements})


def _run(label, spec, folder, **kw):
    store = Path(folder) / f"{label.replace(' ', '_')}.sqlite"
    t0 = time.perf_counter()
    res = sweep(designs.evaluate, spec, store=store, progress=False, **kw)
    wall = time.perf_counter() - t0
    df = res.to_dataframe()
    done = np.sort(df["finished_at"].to_numpy())
    steady = (len(done) - 1) / (done[-1] - done[0]) if len(done) > 1 else float("nan")
    return {"run": label, "designs": res.n_points, "ok": res.n_ok, "wall": wall,
            "rate": res.n_points / wall, "steady": steady,
            "iterations": float(df["iterations"].mean()),
            "solve": float(df["solve_time"].mean())}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="40 designs per run")
    ap.add_argument("--designs", type=int, default=None, help="designs per run (default 1000)")
    ap.add_argument("--elements", type=int, default=4, help="elements per strut (default 4)")
    ap.add_argument("--workers", type=int, default=2, help="parallel workers (default 2)")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args(argv)
    n = args.designs or (40 if args.quick else 1000)
    k = args.workers
    spec = _spec(n, args.elements)
    import numba

    load0 = os.getloadavg()[0]
    designs.warm_up()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        default_threads = numba.get_num_threads()
        numba.set_num_threads(1)
        rows.append({**_run("serial, 1 thread", spec, folder, workers=1), "workers": 1})
        numba.set_num_threads(default_threads)
        rows.append({**_run(f"serial, {default_threads} threads", spec, folder, workers=1),
                     "workers": 1})
        rows.append({**_run("pool", spec, folder, workers=k), "workers": k})
        if not args.no_dask:
            from dask.distributed import Client, LocalCluster

            t0 = time.perf_counter()
            with LocalCluster(n_workers=k, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                startup = time.perf_counter() - t0
                rows.append({**_run("dask LocalCluster", spec, folder, client=client),
                             "workers": k, "note": f"cluster start {startup:.1f} s"})
    base = rows[0]["rate"]
    print(f"Sweep throughput: {n} designs per run, 6 x 6 paper magnetic array, "
          f"{args.elements} elements per strut, B = 0.04 T; {os.cpu_count()} cores, load "
          f"average {load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end (other "
          "processes on the machine distort the parallel rows)")
    head = ("run", "designs", "ok", "workers", "wall (s)", "designs/s", "steady /s",
            "efficiency", "Newton its", "solve (ms)", "note")
    table = [(r["run"], r["designs"], r["ok"], r["workers"], f"{r['wall']:.2f}",
              f"{r['rate']:.2f}", f"{r['steady']:.2f}",
              f"{100 * r['rate'] / (r['workers'] * base):.0f} %", f"{r['iterations']:.1f}",
              f"{1e3 * r['solve']:.0f}", r.get("note", "")) for r in rows]
    widths = [max(len(str(h)), *(len(str(t[i])) for t in table)) for i, h in enumerate(head)]
    print("  ".join(str(h).ljust(w) for h, w in zip(head, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for t in table:
        print("  ".join(str(c).ljust(w) for c, w in zip(t, widths, strict=True)))
    best = max(r["rate"] for r in rows)
    print(f"target: >= 3.33 designs/s (1000 in 5 min); best {best:.2f} designs/s -> "
          f"1000 designs in {1000 / best:.0f} s")


if __name__ == "__main__":
    main()
