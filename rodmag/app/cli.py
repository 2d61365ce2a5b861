"""Command line: ``rodmag demo``, ``solve CASE.toml``, ``validate``, ``sweep SWEEP.toml``,
``design DESIGN.toml`` (gradient design of a magnetization program,
:mod:`rodmag.app.gradient_design`), ``example NAME`` (copy a shipped case file here;
``--list``), ``--version``.

First run: ``demo``, ``cantilever`` and ``solve`` load the numba kernels before any timed
solve (:func:`rodmag.app.warmup.warm_up`): on a cold cache ``compiling kernels (first run
only)`` goes to stderr before compiling and the compile time is reported apart, so the solve
times printed never include compilation. Progress bars (tqdm, stderr, only on a terminal;
``--no-progress`` turns them off) follow ``demo`` and ``solve`` stage by stage, ``validate``
section by section (when the report accepts a progress callback) and ``sweep`` design by
design.

The application floor: it may import every floor below it (engine, lattices, validation). The
sweep engine names no evaluator; this module names the lattice design evaluator for sweep files.

Exit codes
    ==  ==========================================================================
    0   done
    1   not converged (``solve``), a failed study (``validate``), failed designs
        (``sweep``: some points 'failed'; 'invalid' ones are bad input, not failures),
        the target missed (``design``: no feasible design, or the optimiser stopped)
    2   bad input: a bad case or sweep file, a missing or unreadable path, an output
        folder refused (a file, a symlink, earlier results without ``--force``), a
        sweep store that is not one or is in use, a problem too large for the memory
    3   internal error: an unexpected exception; one line and "please report"; the
        traceback with the environment variable ``RODMAG_DEBUG=1``
    ==  ==========================================================================

Every error is one line on stderr, ``rodmag <command>: error: ...``, naming the value.
"""

from __future__ import annotations

import argparse
import inspect
import os
import sqlite3
import sys
import traceback
from pathlib import Path

import rodmag

from . import designs
from .cases import STAGES, check_output_folder, run_case
from .demo import cantilever_demo, print_table, s4_demo
from .examples import copy_example, list_examples
from .sweep import run_sweep_file
from .warmup import warm_up

__all__ = ["main", "SWEEP_EVALUATOR", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT",
           "EXIT_INTERNAL"]

#: The evaluator of sweep files that name none: the lattice design evaluator.
SWEEP_EVALUATOR = designs.evaluate

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3

_EPILOG = """exit codes:
  0  done
  1  not converged (solve), a failed study (validate), failed designs (sweep)
  2  bad input (case or sweep file, path, output folder, store, size)
  3  internal error (one line, "please report"; traceback with RODMAG_DEBUG=1)
"""


class BadInput(ValueError):
    """A refused input of the command line (exit code 2)."""


def _out_folder(path, files=()) -> Path:
    """An output folder for figures: refused when it is a file or a symlink (or a file in it
    that would be written is a symlink to outside it)."""
    return check_output_folder(path, force=True, files=files)


def _gigabytes(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of GB, got {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of GB, got {text!r}")
    return v * 1e9


def _bar(total: int, desc: str, enabled: bool):
    """A tqdm bar on stderr, shown only on a terminal (``disable=None``) and when enabled."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="stage", file=sys.stderr, leave=False,
                disable=None if enabled else True)


def _stages(bar):
    """A callback ``stage(name)``: finishes the previous stage and names the next."""
    state = {"started": False}

    def stage(name: str) -> None:
        if state["started"]:
            bar.update(1)
        state["started"] = True
        bar.set_postfix_str(name, refresh=True)

    return stage


def _cmd_demo(args) -> int:
    out = _out_folder(args.out, ("s4.png", "cantilever.png"))
    out.mkdir(parents=True, exist_ok=True)
    warm_up(planar_only=True)  # S4 and the cantilever are planar: no 3D kernel compiles
    with _bar(1 if args.cantilever else 2, "rodmag demo", not args.no_progress) as bar:
        if not args.cantilever:
            bar.set_postfix_str("S4 array", refresh=True)
            rows, png = s4_demo(out)
            bar.update(1)
            bar.clear()
            print_table(rows, ["quantity", "paper", "this model", "difference"])
            print("why the difference: the paper gives neither the strut width t nor the planar "
                  "field (0.04 T along +y is an assumption, under which no t reproduces both of "
                  "its numbers, in the rod or the continuum); B = 0.01 T with t = 0.9 mm "
                  "reproduces both, one of a family of (|B|, direction) readings that do. "
                  "README, 'The paper's studies', S4.")
            print(f"wrote {png}")
        bar.set_postfix_str("cantilever", refresh=True)
        bar.clear()
        png = cantilever_demo(out, planar=True)
        bar.update(1)
    print(f"wrote {png}")
    return 0


def _cmd_example(args) -> int:
    if args.list or args.name is None:
        if args.name is None and not args.list:
            raise BadInput("name an example (rodmag example NAME), or list them with --list")
        rows = list_examples()
        width = max(len(n) for n, _ in rows)
        for name, text in rows:
            print(f"{name.ljust(width)}  {text}")
        return 0
    path = copy_example(args.name, args.out, force=args.force)
    print(f"wrote {path}")
    kind = ("sweep" if path.name.startswith("sweep_")
            else "design" if path.name.startswith("design_") else "solve")
    print(f"run it with: rodmag {kind} {path}" + ("" if kind == "sweep" else
                                                  f" --out {path.stem}"))
    return 0


def _cmd_cantilever(args) -> int:
    if not (args.load == args.load and abs(args.load) < float("inf")):
        raise BadInput(f"--load must be a finite number, got {args.load!r}")
    if args.elements < 1 or args.elements > 100_000:
        raise BadInput(f"--elements must be between 1 and 100000, got {args.elements!r}")
    out = _out_folder(args.out, ("cantilever.png",))
    out.mkdir(parents=True, exist_ok=True)
    warm_up()
    png = cantilever_demo(out, load=args.load, elements=args.elements)
    print(f"wrote {png}")
    return 0


def _cmd_solve(args) -> int:
    case = Path(args.case)
    if case.is_dir():
        raise BadInput(f"case file {str(case)!r} is a folder, not a TOML file")
    with _bar(len(STAGES), f"rodmag solve {case.name}", not args.no_progress) as bar:
        summary = run_case(case, args.out, force=args.force, max_memory=args.max_memory,
                           progress=_stages(bar), warm=warm_up)
        bar.update(1)
    status = summary.get("status", {})
    for key in ("converged", "load_factor", "newton_iterations", "wall_time", "message"):
        if key in status:
            value = status[key]
            if key == "wall_time":  # the solve only: kernels were loaded before (warm_up)
                value = f"{value:.3g} s (solve only; compilation excluded)"
            print(f"{key}: {value}")
    if status.get("compile_time", 0.0) > 0.0:  # kernels the warm-up's small solve never ran
        print(f"compile_time: {status['compile_time']:.3g} s (kernels used for the first "
              "time on this machine, compiled during the solve and cached; not in wall_time)")
    definitions = summary.get("definitions", {})
    for key, value in summary.get("final", {}).items():
        if isinstance(value, float):  # the unit ends each definition ("..., m"; "-": none)
            unit = str(definitions.get(key, "")).rpartition(", ")[2].strip()
            print(f"{key}: {value:.6g}" + (f" {unit}" if unit and unit != "-" else ""))
    print(f"results written to {args.out}")
    return 0 if status.get("converged", True) else 1


def _cmd_validate(args) -> int:
    from validation.report import run_validation  # the studies load only for this command

    out = _out_folder(args.out, ("report.md", "report.html"))
    kwargs = {"quick": args.quick}
    accepts = inspect.signature(run_validation).parameters
    bar = None
    if "progress" in accepts and not args.no_progress:  # section by section, if offered
        bar = _bar(None, "rodmag validate", True)
        bar.unit = "section"
        kwargs["progress"] = _stages(bar)
    try:
        report = run_validation(out, **kwargs)
    finally:
        if bar is not None:
            bar.close()
    print(f"report written to {report.path}")
    for section, error in report.failures:
        print(f"rodmag validate: study failed: {section}: {error}", file=sys.stderr)
    return 0 if report.ok else 1


def _cmd_sweep(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers must be >= 1, got {args.workers!r}")
    result = run_sweep_file(args.sweep, default_evaluator=SWEEP_EVALUATOR,
                            scheduler=args.scheduler, resume=args.resume,
                            out=args.out, workers=args.workers, progress=not args.no_progress,
                            allow_any_evaluator=args.allow_any_evaluator,
                            max_memory=args.max_memory)
    print(result.summary() if hasattr(result, "summary") else result)
    if result.n_failed:
        print(f"rodmag sweep: {result.n_failed} of {result.n_points} designs failed (see the "
              f"'error' column of {result.store})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _cmd_design(args) -> int:
    from .gradient_design import run_design_file

    path = Path(args.design)
    if path.is_dir():
        raise BadInput(f"design file {str(path)!r} is a folder, not a TOML file")

    def show(rec):
        if not args.no_progress:
            print(f"evaluation {rec['evaluation']}: radial expansion "
                  f"{100 * rec['radial_expansion']:.3f} %, axial strain "
                  f"{100 * rec['axial_strain']:.3f} %, lowest eigenvalue "
                  f"{rec['lowest_eigenvalue']:.4g} N/m ({rec['time']:.1f} s)", file=sys.stderr)

    summary = run_design_file(path, args.out, force=args.force, progress=show)
    st, out = summary["status"], summary["outputs"]
    print(f"status: {st['status']} ({st['message']})")
    print(f"radial expansion: {100 * out['radial_expansion']:.3f} % (start "
          f"{100 * out['start']['radial_expansion']:.3f} %)")
    print(f"axial strain: {100 * out['axial_strain']:.3f} %")
    print(f"lowest eigenvalue: {out['lowest_eigenvalue']:.4g} N/m")
    print(f"iterations: {st['iterations']}, evaluations: {st['evaluations']}, wall time: "
          f"{st['wall_time']:.1f} s")
    print(f"results written to {args.out}")
    if st["status"] == "interrupted":
        raise KeyboardInterrupt
    return EXIT_OK if (st["feasible"] and st["status"] == "done") else EXIT_FAILED


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="rodmag", description="rodmag: magnetoelastic rod networks of ferromagnetic lattices",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"rodmag {rodmag.__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="run the main demonstration (prints a table, writes PNGs)")
    p.add_argument("--out", default="rodmag-demo", help="output folder (default: rodmag-demo)")
    p.add_argument("--cantilever", action="store_true", help="only the magnetic cantilever")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser("cantilever", help="hard-magnetic cantilever against the elastica")
    p.add_argument("--load", type=float, default=10.0, help="A M B L^2 / EI (default 10)")
    p.add_argument("--elements", type=int, default=50)
    p.add_argument("--out", default="rodmag-demo")
    p.set_defaults(func=_cmd_cantilever)
    p = sub.add_parser("solve", help="solve a case described in a TOML file")
    p.add_argument("case", help="case file (.toml)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--force", action="store_true",
                   help="overwrite the results (summary.json) of an earlier run in --out")
    p.add_argument("--max-memory", type=_gigabytes, default=None, metavar="GB",
                   help="refuse a case whose estimated memory exceeds this (default: half "
                        "of the machine's memory)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_solve)
    p = sub.add_parser("validate", help="cross-validation report: rod model vs continuum FEM")
    p.add_argument("--out", required=True, help="output folder for report.md / report.html")
    p.add_argument("--quick", action="store_true", help="coarse versions (under two minutes)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_validate)
    p = sub.add_parser("sweep", help="run a parameter sweep described in a TOML file")
    p.add_argument("sweep", help="sweep file (.toml)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:port)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep")
    p.add_argument("--out", default=None, help="SQLite store (default: from the sweep file)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--allow-any-evaluator", action="store_true",
                   help="let the sweep file name any 'module:function' evaluator (it is "
                        "imported and run: only for files you trust)")
    p.add_argument("--max-memory", type=_gigabytes, default=None, metavar="GB",
                   help="refuse a sweep whose points need more than this (default: half of "
                        "the machine's memory)")
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("design", help="gradient design of a magnetization program (TOML)")
    p.add_argument("design", help="design file (.toml)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--force", action="store_true",
                   help="overwrite the results (summary.json) of an earlier run in --out")
    p.add_argument("--no-progress", action="store_true", help="no line per evaluation")
    p.set_defaults(func=_cmd_design)
    p = sub.add_parser("example", help="copy a shipped example case into a folder (--list)")
    p.add_argument("name", nargs="?", help="example name (see --list)")
    p.add_argument("--list", action="store_true", help="list the shipped examples")
    p.add_argument("--out", default=".", help="destination folder (default: here)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=_cmd_example)
    for sp in sub.choices.values():
        sp.epilog, sp.formatter_class = _EPILOG, argparse.RawDescriptionHelpFormatter
    args = parser.parse_args(argv)
    return _run(args)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _run(args) -> int:
    """Run a command; map every exception to one line on stderr and an exit code."""
    where = f"rodmag {args.command}"
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
            PermissionError, FileExistsError, UnicodeDecodeError) as exc:
        print(f"{where}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except sqlite3.DatabaseError as exc:
        print(f"{where}: error: the sweep store: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RecursionError:
        print(f"{where}: error: the input is nested too deeply (RecursionError)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print(f"{where}: error: out of memory; make the problem smaller", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{where}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last line of defence: one line, exit 3
        if os.environ.get("RODMAG_DEBUG", "") not in ("", "0"):
            traceback.print_exc()
        print(f"{where}: internal error: {type(exc).__name__}: {_one_line(exc)} -- please "
              "report it (set RODMAG_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
