"""Progress reporting shared by every stage: the CLI shows it as bars, the workers write it
to the database. A stage calls ``progress(fraction, message)`` with fraction in [0, 1]."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol


class ProgressFn(Protocol):
    def __call__(self, fraction: float, message: str = "") -> None: ...


def no_progress(fraction: float, message: str = "") -> None:
    """The default callback: report nothing."""


def scaled(progress: ProgressFn, start: float, end: float) -> ProgressFn:
    """A callback mapping [0, 1] onto [start, end] of ``progress`` (sub-steps of a stage)."""

    def inner(fraction: float, message: str = "") -> None:
        progress(start + (end - start) * min(max(fraction, 0.0), 1.0), message)

    return inner


Callback = Callable[[float, str], None]
