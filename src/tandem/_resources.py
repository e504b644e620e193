"""What this machine can hold: a run's memory is estimated before it starts, and a run
that would not fit in the free memory is refused, saying how much it would need."""

from __future__ import annotations

import os

__all__ = ["MEMORY_FRACTION", "available_memory", "fits_in_memory"]

MEMORY_FRACTION = 0.5
"""The share of the available memory that one run's logs may take."""


def available_memory() -> int:
    """Bytes of memory available to new allocations (Linux ``MemAvailable``; else the
    physical memory's free pages)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError):  # pragma: no cover - no way to know: do not refuse
        return 1 << 62


def fits_in_memory(needed_bytes: float) -> str | None:
    """None when ``needed_bytes`` fit in :data:`MEMORY_FRACTION` of the available
    memory, else a sentence saying how much is needed and how much there is."""
    budget = MEMORY_FRACTION * available_memory()
    if needed_bytes <= budget:
        return None
    return (
        f"the run's logs would need about {_size(needed_bytes)}, more than "
        f"{MEMORY_FRACTION:.0%} of this machine's {_size(available_memory())} of free memory"
    )


def _size(count: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if count >= scale:
            return f"{count / scale:.3g} {unit}"
    return f"{count:.0f} B"
