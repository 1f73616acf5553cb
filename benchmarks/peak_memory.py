"""The peak memory of the running interpreter, shared by the memory measurements (imports nothing heavy,
so that a measured interpreter may import it)."""

from __future__ import annotations

import resource


def peak_rss_mb() -> float:
    """This process's own peak resident set size (MB).

    Read from ``VmHWM`` where ``/proc`` exists: Linux's ``ru_maxrss`` keeps the peak of the process that
    forked this one (a benchmark driver, a test), so it counted their memory too. Without ``/proc``
    (macOS, whose ``ru_maxrss`` is in bytes), ``ru_maxrss``.
    """
    try:
        with open("/proc/self/status") as status:
            return next(int(line.split()[1]) for line in status if line.startswith("VmHWM:")) / 1024
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
