"""Sizes are checked before allocating: absurd requests are refused with an estimate."""

import signal

import pytest

import rodmag as rm
from rodmag._memory import BYTES_PER_ELEMENT, check_memory, physical_memory

from .conftest import LENGTH, MAT, magnetic_cantilever

SEC = rm.RectSection(width=1e-3, depth=1e-3)


@pytest.fixture
def guard():
    """Fail instead of swapping or hanging if something allocates after all."""
    def alarm(signum, frame):
        raise TimeoutError("the size check did not refuse the request up front")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def test_a_rod_of_a_billion_elements_is_refused_with_an_estimate(guard):
    net = rm.Network()
    a, b = net.add_node([0, 0, 0]), net.add_node([LENGTH, 0, 0])
    n = 10**9
    if n * BYTES_PER_ELEMENT <= 0.5 * physical_memory():  # pragma: no cover - huge machine
        pytest.skip("this machine could hold it")
    with pytest.raises(ValueError, match=r"1000000002 elements .* needs about [0-9.e+]+ GB"):
        net.add_rod(a, b, section=SEC, material=MAT, elements=n)
    assert net.n_elements == 0 and net.n_nodes == 2  # nothing was added
    net.add_rod(a, b, section=SEC, material=MAT, elements=4)  # an ordinary one still works


def test_a_billion_steps_are_refused_with_an_estimate(guard):
    c, field = magnetic_cantilever(1.0, 4)
    with pytest.raises(ValueError, match=r"steps=1000000000 .* about [0-9.e+]+ GB"):
        rm.solve(c.network, field, steps=10**9)
    with pytest.raises(ValueError, match="steps must be an integer"):
        rm.solve(c.network, field, steps=1e9)


def test_check_memory_message():
    check_memory(1e6, "a small thing")
    with pytest.raises(ValueError, match=r"a big thing needs about 1e\+06 GB"):
        check_memory(1e15, "a big thing")
