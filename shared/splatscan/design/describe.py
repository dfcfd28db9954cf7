"""What a design model holds for a scan, read the way the check reads it (the upload's validation).

``describe_design(path, classes, max_bytes=...)`` reads the file with ``reader.read_design`` and
the default class table (refusing what the check refuses: too large, not IFC STEP, broken,
another schema) and says what the check will compare: the elements per scan class, those of
classes the scan's detector does not look for, the storeys, and what it ignored. A model with
no element of any asset class is refused: the check would compare nothing."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from splatscan.design.keys import DESCRIPTION_FORMAT
from splatscan.design.mapping import default_rules
from splatscan.design.reader import read_design
from splatscan.errors import FormatError
from splatscan.hashing import file_sha256


def describe_design(path: str | Path, classes: list[str], *, max_bytes: int, filename: str | None = None) -> dict:
    """The description (``DESCRIPTION_FORMAT``) of the design model at ``path`` for a scan of ``classes``."""
    path = Path(path)
    model = read_design(path, default_rules(), classes, max_bytes=max_bytes)
    if not model.elements:
        ignored = ", ".join(f"{k} {v}" for k, v in sorted(model.ignored.items())) or "no IfcElement at all"
        raise FormatError(path, f"holds no door, window, extinguisher, alarm, sign, luminaire or other asset element "
                                f"the check compares (it has: {ignored})",
                          hint="export the model with its doors, windows and MEP terminals, or name their types as "
                               "docs/design-check.md's class table does")
    known = set(classes)
    checked = Counter(e.scan_class for e in model.elements if e.scan_class in known)
    other = Counter(e.scan_class for e in model.elements if e.scan_class not in known)
    return {"format": DESCRIPTION_FORMAT, "filename": filename or path.name, "bytes": path.stat().st_size,
            "sha256": file_sha256(path), "schema": model.schema, "elements": len(model.elements),
            "checked_by_class": dict(sorted(checked.items())),
            "not_checked_by_class": {str(k): v for k, v in sorted(other.items(), key=lambda kv: str(kv[0]))},
            "storeys": [{"global_id": s.global_id, "name": s.name, "elevation": round(s.elevation, 4)}
                        for s in model.storeys],
            "ignored_by_ifc_class": dict(sorted(model.ignored.items()))}
