"""How much memory a check may take: the budget and the measured costs of the methods."""

from __future__ import annotations

import os

# measured peak of the explicit concrete check (build + solve): bytes per environment edge, and a
# fixed part (docs/semantics.md, "What the check covers")
BYTES_PER_EDGE = 18
BASE_BYTES = 300 * 2**20
MAX_BUDGET = 8 * 2**30


def available_memory() -> int:
    """MemAvailable of /proc/meminfo, else total physical memory."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def memory_budget(gib: float | None = None) -> int:
    """Bytes the explicit concrete game may take: ``gib`` GiB when given, else half of the
    available memory, at most :data:`MAX_BUDGET`."""
    if gib is not None:
        return int(gib * 2**30)
    return min(MAX_BUDGET, available_memory() // 2)
