"""Memory estimates checked before large allocations (networks, solve histories), and the
release of freed heap memory before the largest one of a solve.

A request whose estimate exceeds half the machine's physical memory is refused with a
``ValueError`` that says how much it needs, before anything is allocated.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import sys

__all__ = ["physical_memory", "check_memory", "release_freed_memory", "BYTES_PER_ELEMENT",
           "BYTES_PER_INCREMENT"]

#: Bytes per element of a network and its compiled System (Python lists of the network,
#: element arrays, the 12 x 12 tangent buffer, assembly pattern and CSR data), rounded up.
BYTES_PER_ELEMENT = 8_000
#: Bytes per load increment of a solve (its StepRecord and residual history), rounded up.
BYTES_PER_INCREMENT = 1_000


def physical_memory() -> int:
    """Physical memory of the machine, bytes (16 GiB if the OS does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - non-POSIX
        return 16 * 2**30


def check_memory(n_bytes: float, what: str) -> None:
    """Raise ValueError if ``what`` would need more than half the physical memory."""
    limit = 0.5 * physical_memory()
    if n_bytes > limit:
        raise ValueError(
            f"{what} needs about {n_bytes / 1e9:.3g} GB, more than half the machine's "
            f"{physical_memory() / 1e9:.3g} GB of memory; reduce it")


@functools.lru_cache(maxsize=1)
def _malloc_trim():
    """glibc's ``malloc_trim`` (ctypes), or None on another C library or platform."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):  # pragma: no cover - musl and others
        return None
    trim.argtypes = [ctypes.c_size_t]
    trim.restype = ctypes.c_int
    return trim


def release_freed_memory() -> bool:
    """Hand the C heap's free pages back to the operating system (glibc ``malloc_trim(0)``).

    numpy arrays below glibc's mmap threshold (which rises to 32 MiB once an array that
    large has been freed) live in the heap, and the pages of those freed between Newton
    iterations stay resident: before the factor of a 100 x 100 lattice tangent (185 MiB)
    is allocated, 0.08-0.16 GiB of them are free but counted in the resident set. The
    call takes 1-3 ms there. Changes no allocator setting; returns True if it ran."""
    trim = _malloc_trim()
    if trim is None:
        return False
    trim(0)
    return True
