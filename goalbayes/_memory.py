"""The machine's memory, probed one way for the whole package (bytes; shown in GiB).

The simulator (:mod:`goalbayes.sim.simulator`), the mixture fit
(:mod:`goalbayes.dimension.resources`) and the run budget (:mod:`goalbayes.workflow.budget`)
refuse work that would not fit by this one probe, and say sizes with :func:`gib`.
"""

from __future__ import annotations

import os

__all__ = ["available_memory", "gib"]

#: What :func:`available_memory` answers where the system says nothing (not POSIX).
FALLBACK_BYTES = 8 << 30


def available_memory() -> int:
    """Bytes of memory available to a new allocation now: Linux's ``MemAvailable``, else the
    free physical pages, else :data:`FALLBACK_BYTES`."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return FALLBACK_BYTES


def gib(n: float) -> str:
    """``n`` bytes in GiB (2**30 bytes), three significant digits: ``"1.5 GiB"``."""
    return f"{n / 2**30:.3g} GiB"
