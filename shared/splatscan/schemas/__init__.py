"""JSON Schemas (draft 2020-12) of every JSON file SplatScan writes (docs/formats.md).

``validate(doc, kind)`` checks a parsed document against the schema of its kind and raises
``FormatError`` naming the first offending field; ``kind_of_format("splatscan-codebook/1")``
finds the kind of a document by its ``format`` field. The schemas are package data
(``<kind>.schema.json`` beside this file) and need the ``jsonschema`` package to be checked.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from splatscan.errors import FormatError, InputError, read_json

if TYPE_CHECKING:
    from jsonschema.exceptions import ValidationError
    from jsonschema.protocols import Validator

SCHEMA_DIR = Path(__file__).parent
COMMON = "common"
ID_PREFIX = "urn:splatscan:schema:"

# kind -> the "format" value its documents carry (None: the file has no format field)
KINDS: dict[str, str | None] = {
    "scan": "splatscan-scan/1",
    "masks": None,
    "gt-masks": None,
    "gt-objects": None,
    "gt-boxes": None,
    "rooms": "splatscan-rooms/1",
    "violations": "splatscan-violations/1",
    "changes-gt": "splatscan-changes-gt/1",
    "synth-summary": None,
    "depth": "splatscan-depth/1",
    "codebook": "splatscan-codebook/1",
    "detections": None,
    "metrics": "splatscan-metrics/1",
    "register": "splatscan-register/1",
    "checks": "splatscan-checks/1",
    "changes": "splatscan-changes/1",
    "change-metrics": "splatscan-change-metrics/1",
    "sam-config": "splatscan-sam-config/1",
    "paper-bench": "splatscan-paper-bench/1",
    "codebook-shard": "splatscan-codebook-shard/2",
    "manifest": "splatscan-manifest/1",
    "design-check": "splatscan-design-check/1",
    "design-deviations": "splatscan-design-deviations/1",
    "design-upload": "splatscan-design-upload/1",
    "edits": "splatscan-edits/1",
}


def schema_path(kind: str) -> Path:
    return SCHEMA_DIR / f"{kind}.schema.json"


@cache
def schema(kind: str) -> dict[str, Any]:
    """The JSON Schema of ``kind`` (one of ``KINDS``, or "common" for the shared definitions)."""
    if kind != COMMON and kind not in KINDS:
        raise InputError(f"unknown file kind {kind!r}; known kinds: {', '.join(sorted(KINDS))}")
    doc: dict[str, Any] = json.loads(schema_path(kind).read_text())
    return doc


def kind_of_format(fmt: str) -> str:
    """The kind whose documents carry ``"format": fmt``."""
    for kind, value in KINDS.items():
        if value == fmt:
            return kind
    known = sorted(v for v in KINDS.values() if v)
    raise InputError(f"no schema for format {fmt!r}; known formats: {', '.join(known)}")


@cache
def _validator(kind: str) -> Validator:
    try:
        import jsonschema
        from referencing import Registry, Resource
    except ImportError as exc:  # a dev dependency: the library itself never needs it
        raise InputError("checking files against their schemas needs the jsonschema package "
                         "(pip install jsonschema)") from exc
    resources = [(ID_PREFIX + k, Resource.from_contents(schema(k))) for k in (COMMON, *KINDS)]
    registry = Registry().with_resources(resources)
    cls = jsonschema.validators.validator_for(schema(kind))
    cls.check_schema(schema(kind))
    return cls(schema(kind), registry=registry, format_checker=cls.FORMAT_CHECKER)


def _field_of(error: ValidationError) -> str:
    """A JSON path of the error's place, e.g. ``objects[3].center``."""
    out = ""
    for part in error.absolute_path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _place(error: ValidationError) -> list[tuple[int, int, str]]:
    """Sort key: document order of the error's place (list indices as numbers)."""
    return [(0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in error.absolute_path]


def errors(doc: object, kind: str) -> list[str]:
    """Every way ``doc`` breaks the schema of ``kind``, as "field: problem" lines (empty: valid)."""
    found = sorted(_validator(kind).iter_errors(doc), key=_place)
    return [f"{_field_of(e)}: {e.message}" for e in found]


def validate(doc: object, kind: str, *, path: str | Path | None = None) -> None:
    """Raise ``FormatError`` when ``doc`` (parsed JSON) breaks the schema of ``kind``; the
    message names ``path`` (the file, when known), the first offending field and the problem."""
    validator = _validator(kind)
    from jsonschema.exceptions import best_match

    error = best_match(validator.iter_errors(doc))
    if error is None:
        return
    more = len(errors(doc, kind)) - 1
    raise FormatError(path or f"<{kind} document>", error.message, field=_field_of(error),
                      expected=f"the layout of {schema_path(kind).name} (docs/formats.md)",
                      hint=f"{more} more problem(s) in this file" if more > 0 else None)


def validate_file(path: str | Path, kind: str | None = None) -> Any:
    """Read a JSON file and validate it; ``kind`` defaults to the one its ``format`` names."""
    path = Path(path)
    doc = read_json(path)
    if kind is None:
        fmt = doc.get("format") if isinstance(doc, dict) else None
        if not isinstance(fmt, str):
            raise FormatError(path, "has no format field to tell its kind", field="format",
                              hint=f"name the kind: one of {', '.join(sorted(KINDS))}")
        kind = kind_of_format(fmt)
    validate(doc, kind, path=path)
    return doc
