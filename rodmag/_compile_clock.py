"""Time spent compiling numba kernels inside a call, so that it is reported apart.

A kernel compiles the first time it runs on a machine (numba ``cache=True`` loads it from
the cache afterwards). :func:`rodmag.app.warmup.warm_up` compiles what a small solve needs
before anything is timed, but a larger problem also runs kernels a small one never does
(the parallel element kernels from ``system.PARALLEL_MIN_ELEMENTS`` elements, the
supernodal factorisation): their first use would otherwise be counted as solve time.
:class:`CompileClock` listens to numba's ``numba:compile`` events (numba's event API,
``numba.core.event``) for the duration of a ``with`` block, counting only the events of the
thread that opened it, so solves running in other threads do not mix.
"""

from __future__ import annotations

import functools
import threading
import time

from numba.core import event

__all__ = ["CompileClock", "compile_time_apart"]


class CompileClock(event.Listener):
    """``with CompileClock() as clock: ...``; ``clock.seconds``: wall time (s) spent in
    numba compilations started by this thread inside the block (outermost ones only: a
    kernel compiling its callees is counted once)."""

    def __init__(self):
        self.seconds = 0.0
        self._thread = threading.get_ident()
        self._depth = 0
        self._start = 0.0

    def on_start(self, ev):
        if threading.get_ident() != self._thread:
            return
        if self._depth == 0:
            self._start = time.perf_counter()
        self._depth += 1

    def on_end(self, ev):
        if threading.get_ident() != self._thread or self._depth == 0:
            return
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._start

    def __enter__(self):
        self._thread = threading.get_ident()
        event.register("numba:compile", self)
        return self

    def __exit__(self, *exc):
        event.unregister("numba:compile", self)
        return False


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
