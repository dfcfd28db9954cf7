"""How many examples each property runs (the profiles are in conftest.py)."""

import os


def examples(n: int) -> int:
    """``n`` examples in CI; ten times as many with ``SPLATSCAN_HYPOTHESIS=explore``."""
    return n * 10 if os.environ.get("SPLATSCAN_HYPOTHESIS") == "explore" else n
