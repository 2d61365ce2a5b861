"""Command line: ``rodmag demo``, ``solve CASE.toml``, ``validate``, ``sweep SWEEP.toml``.

The entry module is the one place in ``rodmag`` that may import ``lattices`` and
``validation`` (DESIGN.md "Layout"); it does so inside the command functions.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _print_table(rows, headers, out=sys.stdout):
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(headers)]
    line = "  ".join(str(h).ljust(w) for h, w in zip(headers, widths))
    print(line, file=out)
    print("  ".join("-" * w for w in widths), file=out)
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)), file=out)


def cantilever_demo(out_dir: Path, load: float = 10.0, elements: int = 50) -> Path:
    """Hard-magnetic cantilever against the elastica; prints a table, writes a PNG and VTU."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    import rodmag as rm
    from validation.elastica import magnetic_elastica

    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    L, B = 15e-3, 0.01
    sec = rm.Section(area=1e-2, I2=1e-12, I3=1e-12, J=2e-12)  # inextensible limit
    M = load * mat.young_modulus * sec.I3 / (sec.area * B * L**2)
    ref = magnetic_elastica(load)
    rows = []
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    s = np.linspace(0, 1, 400)
    th = ref.theta(s)
    xs = np.concatenate([[0], np.cumsum(np.cos(th[1:]) * np.diff(s))])
    ys = np.concatenate([[0], np.cumsum(np.sin(th[1:]) * np.diff(s))])
    ax.plot(xs * L * 1e3, ys * L * 1e3, "k-", lw=4, alpha=0.25, label="elastica (scipy)")
    for model, style in (("continuum", "C0o-"), ("rotation", "C1.--")):
        c = rm.cantilever(L, sec, mat, elements=elements, magnetization=[M, 0, 0])
        res = rm.solve(c.network, rm.UniformField([0, B, 0]), magnetic_model=model)
        tip = res.position(c.tip)
        err = np.linalg.norm(tip[:2] / L - ref.tip)
        rows.append((model, f"{tip[0] * 1e3:.4f}", f"{tip[1] * 1e3:.4f}",
                     f"{ref.tip[0] * L * 1e3:.4f}", f"{ref.tip[1] * L * 1e3:.4f}",
                     f"{err:.1e}", res.total_iterations, f"{res.wall_time * 1e3:.1f}"))
        p = res.positions[c.network.rods[0].nodes]
        ax.plot(p[:, 0] * 1e3, p[:, 1] * 1e3, style, ms=3, label=f"rod, {model} model")
        res.write_vtu(out_dir / f"cantilever_{model}.vtu")
    ax.plot([0, L * 1e3], [0, 0], "k:", label="undeformed")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"hard-magnetic cantilever, A M B L^2 / EI = {load:g}")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    png = out_dir / "cantilever.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    print(f"Hard-magnetic cantilever, L = 15 mm, {elements} elements, B = {B} T along y, "
          f"normalised load {load:g}")
    _print_table(rows, ["model", "tip x (mm)", "tip y (mm)", "elastica x", "elastica y",
                        "error / L", "Newton its", "time (ms)"])
    return png


def _cmd_demo(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        from validation.cases import demo as lattice_demo
    except ImportError:
        lattice_demo = None
    if lattice_demo is not None and not args.cantilever:
        rows, png = lattice_demo(out)
        _print_table(rows, ["quantity", "paper", "this model", "difference"])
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
    from validation.cases import run_case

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
    from validation.report import run_validation

    path = run_validation(Path(args.out), quick=args.quick)
    print(f"report written to {path}")
    return 0


def _cmd_sweep(args) -> int:
    from .sweep import run_sweep_file

    result = run_sweep_file(args.sweep, scheduler=args.scheduler, resume=args.resume,
                            out=args.out, workers=args.workers, progress=not args.no_progress)
    print(result.summary() if hasattr(result, "summary") else result)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="rodmag", description="rodmag: magnetoelastic rod networks of ferromagnetic lattices")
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
