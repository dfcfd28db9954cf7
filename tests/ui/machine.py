"""How much of a core this machine gives a process right now, for time budgets that are stated
for a quiet machine: a page that paints in 1 s with a core to itself takes 3 s when it gets a
third of one (CI shares its cores with other jobs)."""

from __future__ import annotations

import os

from tests.timing import core_share

__all__ = ["core_share", "scaled_budget_ms"]


def scaled_budget_ms(quiet_ms: float, shares: list[float]) -> float:
    """``quiet_ms`` (the budget on a machine with a core free) times the worse of the slowdowns
    measured: one over the smallest core share of ``shares``, and the runnable processes per core
    over the last minute now (a burst between the share's short samples shows there)."""
    per_core = os.getloadavg()[0] / (os.cpu_count() or 1)
    return quiet_ms * max(1.0 / min(shares + [1.0]), per_core, 1.0)
