"""Compile time kept apart from solve times (rodmag._compile_clock): numba compilations
inside a call are timed, once per outermost compile, in the calling thread only."""

import threading
import time

import numba as nb
import numpy as np
import pytest

import rodmag as rm
from rodmag import solver
from rodmag._compile_clock import CompileClock


def _fresh_kernels():
    """An uncompiled numba function calling another: compiled at its first call."""
    @nb.njit(cache=False)
    def inner(x):
        return np.sin(x) + 1.0

    @nb.njit(cache=False)
    def outer(x):
        s = 0.0
        for v in x:
            s += inner(v)
        return s

    return outer


def test_a_compile_inside_the_block_is_timed_once():
    outer = _fresh_kernels()
    t0 = time.perf_counter()
    with CompileClock() as clock:
        outer(np.arange(3.0))  # compiles outer and, nested in it, inner
    elapsed = time.perf_counter() - t0
    assert 0.0 < clock.seconds <= elapsed  # nested compiles are not counted twice
    with CompileClock() as again:
        outer(np.arange(3.0))  # compiled: nothing to count
    assert again.seconds == 0.0


def test_compiles_outside_the_block_or_in_other_threads_are_not_counted():
    outer = _fresh_kernels()
    with CompileClock() as clock:
        t = threading.Thread(target=outer, args=(np.arange(3.0),))
        t.start()
        t.join()
    assert clock.seconds == 0.0
    outer2 = _fresh_kernels()
    with CompileClock() as clock:
        pass
    outer2(np.arange(3.0))
    assert clock.seconds == 0.0


def test_solve_reports_compile_time_apart_from_wall_time(monkeypatch):
    """A solve during which a kernel compiles: the compile moves from wall_time to
    compile_time (their sum is the elapsed time), and the summary says so."""
    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=1e-6, I2=1e-13, I3=1e-13, J=2e-13)
    c = rm.cantilever(1e-2, sec, mat, elements=4, magnetization=[1e5, 0, 0])
    field = rm.UniformField([0.0, 0.01, 0.0])
    rm.solve(c.network, field)  # compiles whatever the cache lacks
    warm = rm.solve(c.network, field)
    assert warm.compile_time == 0.0
    outer = _fresh_kernels()
    factorize = solver.factorize

    def compiling_factorize(K, *a, **k):
        outer(np.arange(3.0))  # the first call compiles
        return factorize(K, *a, **k)

    monkeypatch.setattr(solver, "factorize", compiling_factorize)
    t0 = time.perf_counter()
    res = rm.solve(c.network, field)
    elapsed = time.perf_counter() - t0
    assert res.converged and res.compile_time > 0.0
    assert res.wall_time + res.compile_time == pytest.approx(elapsed, abs=0.05)
    assert res.wall_time < elapsed - 0.9 * res.compile_time
    assert "compiling kernels" in str(res)
    np.testing.assert_array_equal(res.positions, warm.positions)
