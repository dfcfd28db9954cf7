"""How much of a core this machine gives a process right now, for time budgets that are stated
for a quiet machine: a page that paints in 1 s with a core to itself takes 3 s when it gets a
third of one (CI shares its cores with other jobs)."""

from __future__ import annotations

import time


def core_share(seconds: float = 0.3) -> float:
    """The share of one core a busy Python loop got over ``seconds`` of wall time (0..1]."""
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        sum(range(2000))
    wall = time.perf_counter() - t0
    return max(min((time.process_time() - c0) / wall, 1.0), 0.05)


def scaled_budget_ms(quiet_ms: float, shares: list[float]) -> float:
    """``quiet_ms`` (the budget on a machine with a core free) over the worst share measured."""
    return quiet_ms / min(shares + [1.0])
