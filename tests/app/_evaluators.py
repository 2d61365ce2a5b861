"""Evaluators of the sweep robustness tests, in a module that imports nothing heavy (every
worker process, and every pool made again after a worker died, imports it)."""

import os
import time


def killer(p):
    """x == 7 leaves with os._exit, x == 13 segfaults, x == 17 raises; the rest return."""
    x = p["x"]
    if x == 7:
        os._exit(3)
    if x == 13:
        import ctypes

        ctypes.string_at(0)  # SIGSEGV
    if x == 17:
        raise RuntimeError("seventeen")
    time.sleep(0.02)
    return {"y": 2 * x}


def double(p):
    """y = 2 x; x == 3 does not converge."""
    return {"y": 2 * p["x"], "converged": p["x"] != 3}


def sleepy(p):
    time.sleep(p["sleep"])
    return {"y": 1.0}
