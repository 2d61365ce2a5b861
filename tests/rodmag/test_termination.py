"""A solve always ends: bounded increments, step floor, wall time, validated steps."""

import signal
import time
from contextlib import contextmanager

import numpy as np
import pytest

import rodmag as rm

from .conftest import MAT, magnetic_cantilever

#: Hard guard (s): a solve that has not returned by then is a hang.
GUARD = 30


@contextmanager
def must_return_within(seconds):
    def alarm(signum, frame):
        raise TimeoutError(f"the solve did not return within {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    t0 = time.perf_counter()
    try:
        yield lambda: time.perf_counter() - t0
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _shallow_truss(elements=16):
    """The von Mises truss of test_pathfollow (limit point near 1.32 P_ref), at 1.5 P_ref."""
    sec = rm.RectSection(width=1e-3, depth=1e-3)
    b, h = 20e-3, 1e-3
    net = rm.Network()
    n0, n1, n2 = net.add_node([-b, 0, 0]), net.add_node([0, h, 0]), net.add_node([b, 0, 0])
    net.add_rod(n0, n1, section=sec, material=MAT, elements=elements)
    net.add_rod(n1, n2, section=sec, material=MAT, elements=elements)
    for n in range(net.n_nodes):
        net.fix(n, "z", "rx", "ry")
    net.fix(n0, "x", "y")
    net.fix(n2, "x", "y")
    EA = MAT.young_modulus * sec.area
    P_ref = 2 * EA * (h / np.hypot(b, h)) ** 3 / (3 * np.sqrt(3))
    net.add_force(n1, force=[0, -1.5 * P_ref, 0])
    return net


def _assert_stopped(res):
    assert not res.converged
    assert "stopped at load factor" in res.message and "last converged state" in res.message
    assert res.load_factor < 1.0
    assert np.all(np.isfinite(res.positions))


def test_cantilever_in_an_absurd_field_ends():
    c, _ = magnetic_cantilever(1.0, 10)
    with must_return_within(GUARD) as elapsed:
        res = rm.solve(c.network, rm.UniformField([0, 1e10, 0]))
    _assert_stopped(res)
    assert "limit point" not in res.message
    assert elapsed() < 10


def test_load_controlled_snap_through_ends_at_the_limit_point():
    with must_return_within(GUARD) as elapsed:
        res = rm.solve(_shallow_truss(), steps=40)
    _assert_stopped(res)
    assert "limit point near lambda = " in res.message and "rodmag.follow_path" in res.message
    assert 0.85 < res.load_factor < 0.92  # 1.5 P_ref x lambda: just below the limit
    assert elapsed() < 10


def test_total_increments_are_bounded():
    c, _ = magnetic_cantilever(1.0, 10)
    opts = rm.SolverOptions(max_step_cuts=10**6, min_step=0.0, max_increments=40)
    with must_return_within(GUARD):
        res = rm.solve(c.network, rm.UniformField([0, 1e10, 0]), options=opts)
    _assert_stopped(res)
    assert "max_increments" in res.message and len(res.steps) == 40


def test_wall_time_is_bounded():
    c, _ = magnetic_cantilever(1.0, 10)
    opts = rm.SolverOptions(max_step_cuts=10**6, min_step=0.0, max_increments=10**6,
                            max_wall_time=0.5)
    with must_return_within(GUARD) as elapsed:
        res = rm.solve(c.network, rm.UniformField([0, 1e10, 0]), options=opts)
    _assert_stopped(res)
    assert "wall-time limit" in res.message
    assert elapsed() < 3.0


def test_steps_are_validated_before_anything_runs():
    c, field = magnetic_cantilever(1.0, 4)
    with must_return_within(GUARD) as elapsed:
        with pytest.raises(ValueError, match=r"max_increments.*about .* GB"):
            rm.solve(c.network, field, steps=10**9)
        with pytest.raises(ValueError, match="GB"):
            rm.solve(c.network, field, steps=10**9,
                     options=rm.SolverOptions(max_increments=10**12))
        for bad in (1e9, 0, -3, 2.5, True, "10"):
            with pytest.raises(ValueError, match="steps must be an integer"):
                rm.solve(c.network, field, steps=bad)
    assert elapsed() < 1.0


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(min_step=1.0), ValueError, "min_step"),
    (dict(min_step=-1e-3), ValueError, "min_step"),
    (dict(max_wall_time=0.0), ValueError, "max_wall_time"),
    (dict(max_wall_time="1"), TypeError, "max_wall_time"),
    (dict(max_increments=0), ValueError, "max_increments"),
    (dict(max_increments=2.5), ValueError, "max_increments"),
])
def test_new_options_are_validated(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        rm.SolverOptions(**kwargs)
