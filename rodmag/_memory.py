"""Memory estimates checked before large allocations (networks, solve histories).

A request whose estimate exceeds half the machine's physical memory is refused with a
``ValueError`` that says how much it needs, before anything is allocated.
"""

from __future__ import annotations

import os

__all__ = ["physical_memory", "check_memory", "BYTES_PER_ELEMENT", "BYTES_PER_INCREMENT"]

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
