"""Errors a user can act on: every one names the file, the field and what was expected."""

from __future__ import annotations

from pathlib import Path
from typing import Any


class SplatScanError(Exception):
    """Base class of the errors this library raises on purpose."""


class FormatError(SplatScanError, ValueError):
    """A file breaks docs/formats.md. Says which file, which field and what was expected."""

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


def read_json(path: str | Path, *, missing_hint: str | None = None) -> Any:
    """A JSON document, or a FormatError naming the file (not found, with ``missing_hint``; not
    UTF-8 JSON)."""
    import json

    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise FormatError(path, "file not found", hint=missing_hint) from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(path, f"not valid JSON ({exc})") from exc


def read_format_json(path: str | Path, fmt: str, *, missing_hint: str | None = None) -> dict[str, Any]:
    """A JSON document whose ``format`` must be ``fmt``: read, or refused naming the file (not
    found, with ``missing_hint``; not JSON; another format)."""
    path = Path(path)
    doc = read_json(path, missing_hint=missing_hint)
    if not isinstance(doc, dict) or doc.get("format") != fmt:
        raise FormatError(path, f"format is {doc.get('format') if isinstance(doc, dict) else doc!r}",
                          field="format", expected=f"'{fmt}'")
    return doc
