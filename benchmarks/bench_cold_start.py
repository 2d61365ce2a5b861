# ruff: noqa: T201  (a benchmark prints its table)
"""The cold start: a first ``rodmag demo`` (or a full warm-up) on an empty numba cache.

Each round runs, in a fresh process with ``NUMBA_CACHE_DIR`` set to an emptied temporary
folder, ``python -m rodmag.app.cli demo --no-progress`` (``--full``: ``warm_up()`` instead,
what ``rodmag cantilever`` and ``solve`` compile), then once more on the cache it left (the
warm run). It prints one row per run: the wall time, the user CPU time of the process and its
compile worker, and the ``kernels compiled in X s`` the run printed; then the medians.

``--log-compiles`` also logs numba's compile events in every process (the command's and its
compile worker's): a ``sitecustomize`` module written to a temporary folder put first on
PYTHONPATH registers a ``numba:compile`` listener and, at exit, writes each process's
top-level compiles (start, seconds, function). The table then shows the seconds each process
(the command's, "process", and its compile worker, "worker") spent compiling and how many
kernels it compiled. The logging adds its own cost (numba is imported at interpreter
start), so compare such rows with each other only.

The machine is shared and changes speed by phases: compare codes in alternating runs (two
installs, this script run from each in turn), not against numbers taken at another time.

Usage::

    python benchmarks/bench_cold_start.py                 # 3 rounds of the demo
    python benchmarks/bench_cold_start.py --rounds 5 --log-compiles
    python benchmarks/bench_cold_start.py --full
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the sitecustomize of ``--log-compiles`` (written into a temporary folder on PYTHONPATH)
_LISTENER = '''
import atexit, os, sys, time
_T0 = time.perf_counter()
_rows, _stack = [], []
try:
    from numba.core import event

    class _Listener(event.Listener):
        def on_start(self, ev):
            _stack.append((ev.data["dispatcher"].py_func.__qualname__, time.perf_counter()))

        def on_end(self, ev):
            name, t0 = _stack.pop()
            if not _stack:  # top level: a kernel with the helpers it compiled
                _rows.append((t0 - _T0, time.perf_counter() - t0, name))

    event.register("numba:compile", _Listener())
except Exception:  # noqa: BLE001 - no numba in this interpreter: nothing to log
    pass


def _dump():
    if _rows:
        with open(os.path.join(os.environ["RODMAG_COMPILE_LOG"], f"{os.getpid()}.txt"),
                  "w") as f:
            worker = "rodmag.app.warmup" in " ".join(sys.argv) or sys.argv[0].endswith(
                os.path.join("app", "warmup.py"))
            f.write("worker\\n" if worker else "process\\n")
            for start, seconds, name in _rows:
                f.write(f"{start:.3f} {seconds:.3f} {name}\\n")


atexit.register(_dump)
'''

_COMPILED = re.compile(r"kernels compiled in ([0-9.]+) s")


def compiled_seconds(stderr: str) -> float | None:
    """The X of the ``kernels compiled in X s`` a run printed, or None (a warm run)."""
    m = _COMPILED.search(stderr)
    return float(m.group(1)) if m else None


def read_compile_logs(folder: Path) -> list[tuple[str, float, int]]:
    """(role, seconds compiling, kernels) per process from the listener's files: the role is
    ``process`` (the command's own) or ``worker`` (a compile worker), the process first."""
    out = []
    for f in sorted(Path(folder).glob("*.txt")):
        role, *lines = f.read_text().splitlines()
        rows = [line.split() for line in lines if line.strip()]
        out.append((role, sum(float(r[1]) for r in rows), len(rows)))
    return sorted(out, key=lambda r: (r[0] != "process", -r[1]))


def _command(full: bool, out: Path) -> list[str]:
    if full:
        return [sys.executable, "-c", "from rodmag.app.warmup import warm_up; warm_up()"]
    return [sys.executable, "-m", "rodmag.app.cli", "demo", "--out", str(out), "--no-progress"]


def _environment(cache: Path, log: Path | None) -> dict:
    """The runs' environment: the cache folder, PYTHONPATH entries made absolute (the runs
    start in an empty folder of their own), and the listener's folder first with ``log``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    paths = [os.path.abspath(p) for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    if log is not None:
        env["RODMAG_COMPILE_LOG"] = str(log)
        paths.insert(0, str(log / "site"))
    if paths:
        env["PYTHONPATH"] = os.pathsep.join(paths)
    return env


def run_once(cache: Path, out: Path, work: Path, *, full: bool, log: Path | None,
             timeout: float = 1800.0) -> dict:
    """One run of the command, in the empty folder ``work`` (so that no folder where the
    script was started is imported), on the cache folder ``cache``: wall s, user CPU s (the
    process and its children), compiled s, and the compile logs when ``log`` is given.
    Raises RuntimeError when the run fails or exceeds ``timeout`` s (its whole process
    group, the compile worker included, is then stopped)."""
    env = _environment(cache, log)
    if log is not None:
        for f in log.glob("*.txt"):
            f.unlink()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(_command(full, out), env=env, cwd=work, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        _, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise RuntimeError(f"the run took more than {timeout:g} s and was stopped") from None
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"the run failed (exit {proc.returncode}):\n{stderr[-2000:]}")
    row = {"wall": wall, "user": after.ru_utime - before.ru_utime,
           "compiled": compiled_seconds(stderr)}
    if log is not None:
        row["parts"] = read_compile_logs(log)
    return row


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="cold runs (default 3)")
    ap.add_argument("--full", action="store_true",
                    help="warm_up() (the 3D kernels too) instead of the demo")
    ap.add_argument("--log-compiles", action="store_true",
                    help="log numba's compile events per process")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error(f"--rounds must be at least 1, got {args.rounds}")
    what = "warm_up()" if args.full else "rodmag demo"
    rows = []
    with tempfile.TemporaryDirectory(prefix="rodmag-cold-") as tmp:
        tmp = Path(tmp)
        work = tmp / "work"
        work.mkdir()
        log = None
        if args.log_compiles:
            log = tmp / "log"
            (log / "site").mkdir(parents=True)
            (log / "site" / "sitecustomize.py").write_text(_LISTENER)
        where = subprocess.run([sys.executable, "-c", "import rodmag; print(rodmag.__file__)"],
                               env=_environment(tmp, None), cwd=work, capture_output=True,
                               text=True, check=True).stdout.strip()
        print(f"{what}, rodmag from {Path(where).parent}, {os.cpu_count()} cores, "
              f"load average {os.getloadavg()[0]:.2f}\n")
        for k in range(args.rounds):
            cache = tmp / f"cache{k}"
            cache.mkdir()
            try:
                cold = run_once(cache, tmp / "out", work, full=args.full, log=log)
                warm = run_once(cache, tmp / "out", work, full=args.full, log=None)
            except RuntimeError as e:  # keep the rounds done so far
                print(f"round {k + 1}: {e}", file=sys.stderr)
                break
            rows.append((cold, warm))
    if not rows:
        raise SystemExit("no round completed")
    head = "| run | cold wall s | user CPU s | kernels compiled in s | warm wall s |"
    if args.log_compiles:
        head += " compiling per process s (kernels) |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for k, (cold, warm) in enumerate(rows, 1):
        line = (f"| {k} | {cold['wall']:.1f} | {cold['user']:.1f} | "
                f"{cold['compiled'] if cold['compiled'] is not None else '-'} | "
                f"{warm['wall']:.1f} |")
        if args.log_compiles:
            parts = ", ".join(f"{role} {s:.1f} ({n})" for role, s, n in cold["parts"])
            line += f" {parts or 'no compile events logged'} |"
        print(line)
    med = statistics.median
    compiled = [c["compiled"] for c, _ in rows if c["compiled"] is not None]
    print(f"\nmedian: cold {med(c['wall'] for c, _ in rows):.1f} s, "
          f"compiled {med(compiled) if compiled else float('nan'):.1f} s, "
          f"warm {med(w['wall'] for _, w in rows):.1f} s; cold within 20 s in "
          f"{sum(c['wall'] <= 20.0 for c, _ in rows)} of {len(rows)}")


if __name__ == "__main__":
    main()
