"""Time spent compiling numba kernels inside a call, so that it is reported apart.

A kernel compiles the first time it runs on a machine (numba ``cache=True`` loads it from
the cache afterwards). :func:`rodmag.app.warmup.warm_up` compiles what a small solve needs
before anything is timed, but a larger problem also runs kernels a small one never does
(the parallel element kernels from ``system.PARALLEL_MIN_ELEMENTS`` elements, the
supernodal factorisation): their first use would otherwise be counted as solve time.

One listener of numba's ``numba:compile`` events (numba's event API, ``numba.core.event``)
is registered once, at import, and hands each event to the :class:`CompileClock` blocks open
in the thread that compiles (a thread-local stack): solves in other threads do not mix, and
no listener is added or removed per solve (numba's listener list has no lock). Time spent
waiting for numba's compiler lock while another thread compiles is not a compile event of
this thread and is not counted.
"""

from __future__ import annotations

import functools
import threading
import time

from numba.core import event

__all__ = ["CompileClock", "compile_time_apart"]

_OPEN = threading.local()  # .clocks: the CompileClock blocks open in this thread


class CompileClock:
    """``with CompileClock() as clock: ...``; ``clock.seconds``: wall time (s) spent in
    numba compilations made by this thread inside the block (outermost ones only: a kernel
    compiling its callees is counted once)."""

    def __init__(self):
        self.seconds = 0.0
        self._depth = 0
        self._start = 0.0

    def _started(self, now: float) -> None:
        if self._depth == 0:
            self._start = now
        self._depth += 1

    def _ended(self, now: float) -> None:
        if self._depth == 0:  # began before the block was opened
            return
        self._depth -= 1
        if self._depth == 0:
            self.seconds += now - self._start

    def __enter__(self):
        clocks = getattr(_OPEN, "clocks", None)
        if clocks is None:
            clocks = _OPEN.clocks = []
        clocks.append(self)
        return self

    def __exit__(self, *exc):
        _OPEN.clocks.remove(self)
        return False


class _Forward(event.Listener):
    """The one registered listener: compile events to this thread's open clocks."""

    def on_start(self, ev):
        now = time.perf_counter()
        for clock in getattr(_OPEN, "clocks", ()):
            clock._started(now)

    def on_end(self, ev):
        now = time.perf_counter()
        for clock in getattr(_OPEN, "clocks", ()):
            clock._ended(now)


event.register("numba:compile", _Forward())


def compile_time_apart(solver):
    """Decorate a solver whose result has ``wall_time`` and ``compile_time`` (s): the time
    numba spent compiling during the call moves from ``wall_time`` to ``compile_time``."""

    @functools.wraps(solver)
    def timed(*args, **kwargs):
        with CompileClock() as clock:
            result = solver(*args, **kwargs)
        if clock.seconds > 0.0:
            result.compile_time = clock.seconds
            result.wall_time = max(result.wall_time - clock.seconds, 0.0)
        return result

    return timed
