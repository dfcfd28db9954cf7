"""Time limits derived from the work and from how loaded the machine is now, not fixed seconds:
a test states what a step takes on a quiet machine and gets that many seconds times the slowdown
measured when it starts waiting (CI shares its two cores with other jobs; a step that takes 40 s
alone took 256 s beside a load average of 24)."""

from __future__ import annotations

import os
import time


def core_share(seconds: float = 0.3) -> float:
    """The share of one core a busy Python loop got over ``seconds`` of wall time (0..1]."""
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        sum(range(2000))
    wall = time.perf_counter() - t0
    return max(min((time.process_time() - c0) / wall, 1.0), 0.05)


def slowdown() -> float:
    """How many times slower than on a quiet machine work runs now: the worse of what a busy loop
    gets of a core and the runnable processes per core over the last minute (a burst that the short
    loop misses shows in the load average)."""
    per_core = os.getloadavg()[0] / (os.cpu_count() or 1)
    return min(max(1.0 / core_share(), per_core, 1.0), 40.0)


def scaled(quiet_seconds: float) -> float:
    """``quiet_seconds`` (a generous limit on a quiet machine) scaled by the slowdown now."""
    return quiet_seconds * slowdown()
