"""First-run honesty: say when numba compiles, and keep compilation out of the solve times.

The engine's kernels are numba functions with ``cache=True``: the first run on a machine (or
after an upgrade that changes a kernel's source file) compiles them, which takes tens of
seconds; later runs load them from the cache in well under a second. :func:`warm_up` solves
a tiny magnetic cantilever before the real work so that no reported solve time includes
compilation, and, when :func:`kernel_cache_state` finds the cache cold, first prints
``compiling kernels (first run only)`` to stderr. After warming it reports the time spent,
apart from the solve times, whenever it was noticeable.

How "cold" is decided (simple and checkable): every cached numba dispatcher of the engine
modules has an index file in numba's cache folder (``<module>.<function>-<line>.py311.nbi``,
beside the source in ``__pycache__`` or under ``NUMBA_CACHE_DIR``). The cache is *cold* when
no engine kernel has an index, or when an index is older than its source file (numba would
recompile it). Kernels a plain solve never uses have no index and are not counted.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ENGINE_MODULES", "CacheState", "kernel_cache_state", "warm_up",
           "NOTICE_SECONDS"]

#: The engine modules always inspected; every other loaded ``rodmag.*`` engine module
#: (not ``rodmag.app``) is inspected too, so a new kernel module is never missed.
ENGINE_MODULES = ("rodmag.so3", "rodmag._linalg", "rodmag.element", "rodmag.assembly",
                  "rodmag.system", "rodmag.linsolve")


def _engine_modules() -> list[str]:
    import rodmag  # noqa: F401 - loads the engine modules

    loaded = [m for m in list(sys.modules) if m.startswith("rodmag.")
              and not m.startswith("rodmag.app")]
    return sorted(set(ENGINE_MODULES) | set(loaded))

#: A warm-up longer than this (s) is reported on stderr even when the cache looked warm.
NOTICE_SECONDS = 1.0


@dataclass(frozen=True)
class CacheState:
    """What the numba cache holds for the engine kernels.

    kernels : number of cached (``cache=True``) dispatchers found.
    indexed : how many of them have an up-to-date index file.
    stale : how many have an index older than their source file.
    folder : the cache folder (of the first kernel), or None.
    jit_disabled : ``NUMBA_DISABLE_JIT`` is set: nothing compiles.
    """

    kernels: int
    indexed: int
    stale: int
    folder: Path | None
    jit_disabled: bool = False

    @property
    def cold(self) -> bool:
        """True when a solve now would compile (see the module docstring)."""
        if self.jit_disabled or self.kernels == 0:
            return False
        return self.indexed == 0 or self.stale > 0


def _dispatchers():
    import importlib

    from numba.core.registry import CPUDispatcher

    for name in _engine_modules():
        try:
            mod = importlib.import_module(name)
        except ImportError:  # pragma: no cover - a module the engine no longer has
            continue
        for obj in vars(mod).values():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == name and obj._cache:
                yield mod, obj


def kernel_cache_state() -> CacheState:
    """Inspect numba's cache for the engine kernels (no compilation; see the docstring)."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return CacheState(0, 0, 0, None, jit_disabled=True)
    kernels = indexed = stale = 0
    folder = None
    for mod, disp in _dispatchers():
        kernels += 1
        try:
            index = Path(disp._cache._cache_file._index_path)  # numba's own locator
        except AttributeError:  # pragma: no cover - a numba without this layout
            continue
        folder = folder or index.parent
        if not index.exists():
            continue
        if index.stat().st_mtime < Path(mod.__file__).stat().st_mtime:
            stale += 1
        else:
            indexed += 1
    return CacheState(kernels, indexed, stale, folder)


def _tiny_solve() -> None:
    """A 4-element magnetic cantilever in 3D and a planar one: the kernels of a solve."""
    import rodmag as rm

    mat = rm.Material(shear_modulus=3e5, bulk_modulus=3e8)
    sec = rm.Section(area=1e-6, I2=1e-13, I3=1e-13, J=2e-13)
    c = rm.cantilever(1e-2, sec, mat, elements=4, magnetization=[1e5, 0, 0])
    rm.solve(c.network, rm.UniformField([0.0, 0.01, 0.0]))


def warm_up(stream=None, *, quiet: bool = False) -> float:
    """Load (or compile) the engine kernels before any timed solve; returns the seconds spent.

    When the cache is cold, ``compiling kernels (first run only) ...`` is printed to
    ``stream`` (default stderr) *before* compiling, then ``kernels compiled in X s (not
    included in the solve times)``. A warm cache prints nothing unless loading took longer
    than :data:`NOTICE_SECONDS`. If the cache is still cold after compiling (its folder is
    not writable), the message says every run will compile. ``quiet`` prints nothing.
    """
    stream = sys.stderr if stream is None else stream
    state = kernel_cache_state()
    say = (lambda text: None) if quiet else (lambda text: print(text, file=stream, flush=True))
    if state.cold:
        say("compiling kernels (first run only) ...")
    t0 = time.perf_counter()
    _tiny_solve()
    spent = time.perf_counter() - t0
    if state.cold:
        after = kernel_cache_state()
        if after.cold:
            say(f"kernels compiled in {spent:.1f} s (not included in the solve times); the "
                f"numba cache {str(after.folder)!r} could not be written, so every run "
                "compiles (set NUMBA_CACHE_DIR to a writable folder)")
        else:
            say(f"kernels compiled in {spent:.1f} s (not included in the solve times; cached "
                f"in {str(after.folder)!r})")
    elif spent > NOTICE_SECONDS:
        say(f"kernels loaded in {spent:.1f} s (not included in the solve times)")
    return spent
