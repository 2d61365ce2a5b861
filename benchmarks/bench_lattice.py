# ruff: noqa: T201  (a benchmark prints its table)
"""Time the rod solver on square planar re-entrant arrays under the S4 magnetic load.

For each n x n array (the paper's magnetic cell, t = 1 mm, 8 elements per strut, the paper's
magnetization, symmetry rollers left and bottom, B = 0.04 T along +y in one load step, the
continuum magnetic model) it prints: struts, elements, DOFs, Newton iterations, the median
total solve time (build excluded) over repeats after one warm-up solve, and the exponent
p of time ~ struts^p fitted (least squares in log-log) over the sizes run.

Targets (issue 3): 6 x 6 (S4) < 0.5 s, 100 x 100 < 60 s, p <= 1.2.

A second table times wrapped cylinders (issue 4): S6 (6 x 6 magnetic cell, B = 0.04 T along
the axis, bottom ring clamped), S3 (10 x 10 half-scale cell, 20 % axial strain in 3
increments) and the 10 x 10 and 30 x 30 magnetic cylinders. Targets: S6 < 1 s, S3 < 2 s.

Usage::

    python benchmarks/bench_lattice.py            # 6, 12, 25, 50, 100
    python benchmarks/bench_lattice.py --quick    # 6, 12, 25
    python benchmarks/bench_lattice.py --sizes 6 12 --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

import lattices as lt
import rodmag as rm
from validation.planar import paper_material, planar_network

SIZES = (6, 12, 25, 50, 100)
QUICK_SIZES = (6, 12, 25)


def _repeats(n: int, requested: int | None) -> int:
    if requested is not None:
        return requested
    return 5 if n <= 12 else 3 if n <= 25 else 1


def build(n: int, t: float = 1.0e-3, elements_per_strut: int = 8):
    geo = lt.tile(lt.paper_magnetic_cell(t=t), n, n)
    net, sets = planar_network(geo, paper_material(), elements_per_strut=elements_per_strut,
                               magnetization=lt.paper_pattern())
    return geo, net


def _timed_solve(net, model: str):
    t0 = time.perf_counter()
    res = rm.solve(net, rm.UniformField([0.0, 0.04, 0.0]), steps=1, magnetic_model=model)
    return time.perf_counter() - t0, res


def time_size(n: int, repeats: int, *, t: float, elements_per_strut: int, model: str):
    geo, net = build(n, t, elements_per_strut)
    times, res = [], None
    for k in range(repeats + 1):  # the first solve is the warm-up
        dt, res = _timed_solve(net, model)
        if k > 0:
            times.append(dt)
    return dict(n=n, struts=geo.n_ribs, elements=net.n_elements, dofs=6 * net.n_nodes,
                free_dofs=int(res.system.free.size), iterations=res.total_iterations,
                converged=res.converged, time=statistics.median(times), repeats=repeats,
                network=net)


def interleaved_exponent(small: dict, large: dict, rounds: int, model: str) -> list:
    """The exponent between two sizes from solves seconds apart: in each round one solve of
    each (warm networks of :func:`time_size`), the order alternating, and p =
    log(t_large / t_small) / log(struts_large / struts_small). The machine's speed drifts
    (here it alternates between phases about 1.45x apart, minutes long): two sizes timed
    minutes apart can put the drift into p, two solves in a row rarely do. Returns
    [(t_small, t_large, p)] per round."""
    out = []
    for k in range(rounds):
        pair = (small, large) if k % 2 == 0 else (large, small)
        t = {id(r): _timed_solve(r["network"], model)[0] for r in pair}
        ts, tl = t[id(small)], t[id(large)]
        out.append((ts, tl, float(np.log(tl / ts) / np.log(large["struts"] / small["struts"]))))
    return out


def time_cylinder(name, cell, n_around, n_along, *, field=None, strain=None, steps=1,
                  elements_per_strut=8, repeats=3, model="continuum", joint_model=None):
    from lattices import build_cylinder_network, cylinder

    geom = cylinder(cell, n_around, n_along)
    pattern = lt.paper_pattern() if field is not None else None
    net, sets = build_cylinder_network(geom, paper_material(), elements_per_strut, pattern,
                                       joint_model=joint_model)
    for k in sets["bottom_ring"]:
        net.fix(int(k))
    if strain is not None:
        for k in sets["top_ring"]:
            net.prescribe(int(k), "z", strain * geom.length)
    fld = None if field is None else rm.UniformField([0.0, 0.0, field])
    times, res = [], None
    for k in range(repeats + 1):
        t0 = time.perf_counter()
        res = rm.solve(net, fld, steps=steps, magnetic_model=model)
        if k > 0:
            times.append(time.perf_counter() - t0)
    return dict(name=name, struts=geom.n_ribs, elements=net.n_elements, dofs=6 * net.n_nodes,
                iterations=res.total_iterations, steps=steps, converged=res.converged,
                time=statistics.median(times), repeats=repeats)


def cylinder_table(quick: bool, elements_per_strut: int, model: str) -> None:
    mag = lt.paper_magnetic_cell(t=1.0e-3)
    mech = lt.paper_mechanical_cell(t=0.3e-3)
    cases = [("S6 6x6 B", mag, 6, 6, dict(field=0.04, steps=1)),
             # the S3 study's plain network: with rigid joint pieces the compressed
             # cylinder passes limit points near 4 % strain (README, S3), and the load-
             # controlled solve then takes ~1000-2400 iterations and 90-120 s
             ("S3 10x10 20%", mech, 10, 10, dict(strain=0.2, steps=3, joint_model="plain")),
             ("10x10 B", mag, 10, 10, dict(field=0.04, steps=1))]
    if not quick:
        cases.append(("30x30 B", mag, 30, 30, dict(field=0.04, steps=1)))
    head = (f"{'cylinder':>14} {'struts':>7} {'elements':>9} {'DOFs':>9} {'steps':>5} "
            f"{'Newton':>6} {'conv':>5} {'time (s)':>9}")
    print(f"\nwrapped cylinders, {elements_per_strut} elements/strut, {model} model "
          "(targets: S6 < 1 s, S3 < 2 s)")
    print(head)
    print("-" * len(head))
    for name, cell, na, nl, kw in cases:
        r = time_cylinder(name, cell, na, nl, elements_per_strut=elements_per_strut,
                          repeats=1 if "30x30" in name else 3, model=model, **kw)
        print(f"{name:>14} {r['struts']:>7} {r['elements']:>9} {r['dofs']:>9} {r['steps']:>5} "
              f"{r['iterations']:>6} {str(r['converged']):>5} {r['time']:>9.3f}", flush=True)


def fitted_exponent(struts, times) -> float:
    if len(struts) < 2:
        return float("nan")
    p, _ = np.polyfit(np.log(struts), np.log(times), 1)
    return float(p)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"only sizes {QUICK_SIZES}")
    ap.add_argument("--sizes", type=int, nargs="+", help="array sizes n (n x n cells)")
    ap.add_argument("--repeats", type=int, default=None, help="timed repeats per size")
    ap.add_argument("--t", type=float, default=1.0e-3, help="strut width, m")
    ap.add_argument("--elements", type=int, default=8, help="elements per strut")
    ap.add_argument("--model", default="continuum", choices=("continuum", "rotation"))
    ap.add_argument("--no-cylinders", action="store_true", help="skip the cylinder table")
    ap.add_argument("--rounds", type=int, default=3,
                    help="interleaved rounds of the two largest sizes for their exponent "
                         "(0: none)")
    args = ap.parse_args(argv)
    sizes = args.sizes or (QUICK_SIZES if args.quick else SIZES)
    head = (f"{'array':>9} {'struts':>7} {'elements':>9} {'DOFs':>9} {'free':>9} "
            f"{'Newton':>6} {'conv':>5} {'time (s)':>9} {'repeats':>7}")
    print(f"S4 load (B = 0.04 T), t = {args.t * 1e3:g} mm, {args.elements} elements/strut, "
          f"{args.model} model")
    print(head)
    print("-" * len(head))
    rows = []
    for n in sizes:
        r = time_size(n, _repeats(n, args.repeats), t=args.t,
                      elements_per_strut=args.elements, model=args.model)
        rows.append(r)
        if len(rows) > 2:  # only the two last sizes' networks are kept (interleaved rounds)
            rows[-3].pop("network", None)
        print(f"{n:>4} x {n:<3} {r['struts']:>7} {r['elements']:>9} {r['dofs']:>9} "
              f"{r['free_dofs']:>9} {r['iterations']:>6} {str(r['converged']):>5} "
              f"{r['time']:>9.3f} {r['repeats']:>7}", flush=True)
    p = fitted_exponent([r["struts"] for r in rows], [r["time"] for r in rows])
    print("-" * len(head))
    print(f"fitted exponent of time vs struts: p = {p:.2f} (target <= 1.2)")
    if len(rows) >= 3:
        tail = fitted_exponent([r["struts"] for r in rows[-2:]], [r["time"] for r in rows[-2:]])
        print(f"exponent between the two largest sizes: {tail:.2f} (fixed costs hide it in p)")
    pair = sorted(rows[-2:], key=lambda r: r["struts"])
    if args.rounds > 0 and len(pair) == 2 and pair[0]["struts"] < pair[1]["struts"]:
        small, large = pair
        names = [f"{r['n']} x {r['n']}" for r in (small, large)]
        print(f"interleaved: {names[0]} and {names[1]} solved in turn, the order alternating")
        print(f"{'round':>5} {names[0] + ' (s)':>14} {names[1] + ' (s)':>16} {'p':>6}")
        got = interleaved_exponent(small, large, args.rounds, args.model)
        for k, (ts, tl, pk) in enumerate(got):
            print(f"{k + 1:>5} {ts:>14.3f} {tl:>16.3f} {pk:>6.2f}")
        ps = [g[2] for g in got]
        print(f"exponent between the two largest sizes, interleaved: median p = "
              f"{statistics.median(ps):.2f} (range {min(ps):.2f}-{max(ps):.2f}; target <= 1.1)")
    by_n = {r["n"]: r for r in rows}
    if 6 in by_n:
        print(f"S4 (6 x 6): {by_n[6]['time']:.3f} s (target < 0.5 s)")
    if 100 in by_n:
        print(f"100 x 100: {by_n[100]['time']:.1f} s (target < 60 s)")
    if not args.no_cylinders:
        cylinder_table(args.quick, args.elements, args.model)
    return 0


if __name__ == "__main__":
    sys.exit(main())
