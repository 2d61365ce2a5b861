"""Core engine benchmarks: accuracy/speed of the magnetic cantilever, and scaling with size.

Run: ``python benchmarks/bench_core.py`` (``--quick`` for fewer sizes and repeats).
Prints two tables; times are medians of repeated runs after a numba warm-up.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import rodmag as rm
from rodmag.assembly import scatter_vector
from rodmag.linsolve import factorize
from validation.elastica import magnetic_elastica

MAT = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
L = 15e-3
B = 0.01


def _cantilever(load, elements, model_area=1e-2):
    sec = rm.Section(area=model_area, I2=1e-12, I3=1e-12, J=2e-12)
    M = load * MAT.young_modulus * sec.I3 / (sec.area * B * L**2)
    return rm.cantilever(L, sec, MAT, elements=elements, magnetization=[M, 0, 0])


def _median_time(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def cantilever_table(loads, sizes, repeats):
    rows = []
    for load in loads:
        ref = magnetic_elastica(load)
        for n in sizes:
            row = [f"{load:g}", n]
            for model in ("continuum", "rotation"):
                c = _cantilever(load, n)
                field = rm.UniformField([0, B, 0])
                rm.solve(c.network, field, magnetic_model=model)  # warm-up
                t, res = _median_time(
                    lambda c=c, field=field, model=model: rm.solve(c.network, field,
                                                                   magnetic_model=model),
                    repeats)
                err = np.linalg.norm(res.position(c.tip)[:2] / L - ref.tip)
                row += [f"{err:.2e}", res.total_iterations, f"{t * 1e3:.1f}"]
            rows.append(row)
    return rows


def scaling_table(sizes, repeats):
    rows = []
    for n in sizes:
        c = _cantilever(3.0, n)
        S = rm.System(c.network, rm.UniformField([0, B, 0]))
        st = S.apply(S.initial_state(), 1e-4 * np.random.default_rng(0).normal(size=S.n_dofs))
        S.evaluate(st, 1.0)  # warm-up

        def assemble():
            fe, ke, _ = S.element_terms(st, 1.0)
            r = scatter_vector(S.edofs, fe, S.n_dofs)
            return r, S.pattern.assemble(ke)

        t_asm, (r, K) = _median_time(assemble, repeats)

        def factor_solve():
            return factorize(K).solve(r[S.free])

        t_lin, _ = _median_time(factor_solve, repeats)
        rows.append([n, S.free.size, f"{t_asm * 1e3:.1f}", f"{t_lin * 1e3:.1f}",
                     f"{(t_asm + t_lin) * 1e3:.1f}", f"{(t_asm + t_lin) / n * 1e6:.2f}"])
    return rows


def _print(rows, headers):
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(headers)]
    print("| " + " | ".join(str(h).ljust(w) for h, w in zip(headers, widths)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print("| " + " | ".join(str(c).ljust(w) for c, w in zip(r, widths)) + " |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    sizes = [25, 50] if args.quick else [25, 50, 100, 200]
    repeats = 3 if args.quick else 7
    print("Table 1: hard-magnetic cantilever from rest in one solve call (tip error / L against "
          "the elastica; time = whole rm.solve call, median)")
    _print(cantilever_table([1.0, 3.0, 10.0], sizes, repeats),
           ["load", "elements", "err (continuum)", "its", "ms", "err (rotation)", "its", "ms"])
    print()
    print("Table 2: one Newton iteration of a straight magnetic rod (median): element "
          "evaluation + assembly, factorise + solve")
    big = [100, 1000, 10000] if args.quick else [100, 1000, 10000, 100000]
    _print(scaling_table(big, repeats if not args.quick else 2),
           ["elements", "free DOFs", "assembly ms", "factor+solve ms", "iteration ms",
            "us / element"])


if __name__ == "__main__":
    main()
