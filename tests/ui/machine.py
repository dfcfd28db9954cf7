"""How much of a core this machine gives a process right now, for time budgets that are stated
for a quiet machine: a page that paints in 1 s with a core to itself takes 3 s when it gets a
third of one (CI shares its cores with other jobs)."""

from __future__ import annotations

from tests.timing import core_share

__all__ = ["core_share", "scaled_budget_ms"]


def scaled_budget_ms(quiet_ms: float, shares: list[float]) -> float:
    """``quiet_ms`` (the budget on a machine with a core free) over the worst share measured."""
    return quiet_ms / min(shares + [1.0])
