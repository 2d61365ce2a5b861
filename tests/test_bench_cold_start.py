"""The cold-start benchmark's own plumbing (not its timings): its compile-event listener runs
in a fresh interpreter and logs a numba compile with the process's role, and the script reads
the logs and the warm-up's message back."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bench():
    spec = importlib.util.spec_from_file_location(
        "bench_cold_start", ROOT / "benchmarks" / "bench_cold_start.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_listener_logs_a_compile_and_the_script_reads_it(tmp_path):
    bench = _bench()
    site, log = tmp_path / "site", tmp_path / "log"
    site.mkdir()
    log.mkdir()
    (site / "sitecustomize.py").write_text(bench._LISTENER)
    env = dict(os.environ, RODMAG_COMPILE_LOG=str(log), PYTHONPATH=str(site),
               NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    code = ("import numba\n@numba.njit\ndef twice(x):\n    return 2 * x\n"
            "assert twice(3) == 6\n")
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 0 and "sitecustomize" not in run.stderr, run.stderr
    (role, seconds, kernels), = bench.read_compile_logs(log)
    assert role == "process" and kernels == 1 and seconds > 0.0
    assert "twice" in next(log.glob("*.txt")).read_text()


def test_the_printed_compile_time_is_read():
    bench = _bench()
    text = ("compiling kernels (first run only) ...\nkernels compiled in 13.4 s (not included "
            "in the solve times; cached in '/tmp/x')\n")
    assert bench.compiled_seconds(text) == 13.4
    assert bench.compiled_seconds("a warm run prints nothing\n") is None
