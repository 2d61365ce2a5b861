"""Command line: ``rodmag demo``, ``solve CASE.toml``, ``validate``, ``sweep SWEEP.toml``.

The application floor: it may import every floor below it (engine, lattices, validation). The
sweep engine names no evaluator; this module names the lattice design evaluator for sweep files.

Exit codes: 0 done, 1 not converged (or a failed study in ``validate``), 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import rodmag

from . import designs
from .cases import run_case
from .demo import cantilever_demo, print_table, s4_demo
from .sweep import run_sweep_file

__all__ = ["main", "SWEEP_EVALUATOR"]

#: The evaluator of sweep files that name none: the lattice design evaluator.
SWEEP_EVALUATOR = designs.evaluate


def _cmd_demo(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if not args.cantilever:
        rows, png = s4_demo(out)
        print_table(rows, ["quantity", "paper", "this model", "difference"])
        print(f"wrote {png}")
    png = cantilever_demo(out)
    print(f"wrote {png}")
    return 0


def _cmd_cantilever(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    png = cantilever_demo(out, load=args.load, elements=args.elements)
    print(f"wrote {png}")
    return 0


def _cmd_solve(args) -> int:
    summary = run_case(args.case, args.out)
    status = summary.get("status", {})
    for key in ("converged", "load_factor", "newton_iterations", "wall_time", "message"):
        if key in status:
            print(f"{key}: {status[key]}")
    for key, value in summary.get("final", {}).items():
        if isinstance(value, float):
            print(f"{key}: {value:.6g}")
    print(f"results written to {args.out}")
    return 0 if status.get("converged", True) else 1


def _cmd_validate(args) -> int:
    from validation.report import run_validation  # the studies load only for this command

    report = run_validation(Path(args.out), quick=args.quick)
    print(f"report written to {report.path}")
    for section, error in report.failures:
        print(f"rodmag validate: study failed: {section}: {error}", file=sys.stderr)
    return 0 if report.ok else 1


def _cmd_sweep(args) -> int:
    result = run_sweep_file(args.sweep, default_evaluator=SWEEP_EVALUATOR,
                            scheduler=args.scheduler, resume=args.resume,
                            out=args.out, workers=args.workers, progress=not args.no_progress)
    print(result.summary() if hasattr(result, "summary") else result)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="rodmag", description="rodmag: magnetoelastic rod networks of ferromagnetic lattices")
    parser.add_argument("--version", action="version", version=f"rodmag {rodmag.__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="run the main demonstration (prints a table, writes PNGs)")
    p.add_argument("--out", default="rodmag-demo", help="output folder (default: rodmag-demo)")
    p.add_argument("--cantilever", action="store_true", help="only the magnetic cantilever")
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser("cantilever", help="hard-magnetic cantilever against the elastica")
    p.add_argument("--load", type=float, default=10.0, help="A M B L^2 / EI (default 10)")
    p.add_argument("--elements", type=int, default=50)
    p.add_argument("--out", default="rodmag-demo")
    p.set_defaults(func=_cmd_cantilever)
    p = sub.add_parser("solve", help="solve a case described in a TOML file")
    p.add_argument("case", help="case file (.toml)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_cmd_solve)
    p = sub.add_parser("validate", help="cross-validation report: rod model vs continuum FEM")
    p.add_argument("--out", required=True, help="output folder for report.md / report.html")
    p.add_argument("--quick", action="store_true", help="coarse versions (under two minutes)")
    p.set_defaults(func=_cmd_validate)
    p = sub.add_parser("sweep", help="run a parameter sweep described in a TOML file")
    p.add_argument("sweep", help="sweep file (.toml)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:port)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep")
    p.add_argument("--out", default=None, help="SQLite store (default: from the sweep file)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"rodmag {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
