"""Errors a user can act on: every one names the file, the field and what was expected."""

from __future__ import annotations

from pathlib import Path


class SplatScanError(Exception):
    """Base class of the errors this library raises on purpose."""


class FormatError(SplatScanError, ValueError):
    """A file breaks FORMATS.md. Says which file, which field and what was expected."""

    def __init__(self, path: str | Path, problem: str, *, field: str | None = None,
                 expected: str | None = None, hint: str | None = None):
        self.path = str(path)
        self.field = field
        self.problem = problem
        self.expected = expected
        self.hint = hint
        parts = [f"{self.path}:"]
        if field:
            parts.append(f"field '{field}':")
        parts.append(problem)
        msg = " ".join(parts)
        if expected:
            msg += f" (expected {expected})"
        if hint:
            msg += f". {hint}"
        super().__init__(msg)


class InputError(SplatScanError, ValueError):
    """A bad argument or missing input (not a malformed file)."""
