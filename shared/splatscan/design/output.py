"""OUT/design_check.json (format ``splatscan-design-check/1``) and OUT/design_check.csv.

Both are written atomically; ``read_design_check`` is the one reader (evaluation, API)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from splatscan.errors import FormatError, read_format_json

FORMAT = "splatscan-design-check/1"
JSON_NAME, CSV_NAME, BCF_NAME = "design_check.json", "design_check.csv", "design_check.bcf"
CSV_COLUMNS = ("kind", "global_id", "ifc_class", "class", "status", "asset_id", "asset_class", "distance_m",
               "seen_views", "storey", "space", "x", "y", "z", "box_source")


def _atomic(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def write_json(out: Path, doc: dict) -> Path:
    return _atomic(Path(out) / JSON_NAME, json.dumps(doc, indent=1))


def write_csv(out: Path, doc: dict) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for e in doc["elements"]:
        x, y, z = e["center"]
        w.writerow(["element", e["global_id"], e["ifc_class"], e["class"], e["status"], e.get("asset_id", ""),
                    e.get("asset_class", ""), e.get("distance_m", ""), e.get("seen_views", ""), e.get("storey") or "",
                    e.get("space") or "", x, y, z, e["box_source"]])
    for a in doc["assets"]:
        x, y, z = a["center"]
        w.writerow(["asset", "", "", a["class"], a["status"], a["asset_id"], a["class"], "", "", a.get("storey") or "",
                    a.get("room") or "", x, y, z, ""])
    return _atomic(Path(out) / CSV_NAME, buf.getvalue())


def read_design_check(path: str | Path) -> dict:
    """A design_check.json (or the folder holding it), checked for the fields readers use."""
    path = Path(path)
    if path.is_dir():
        path = path / JSON_NAME
    doc = read_format_json(path, FORMAT, missing_hint="run `splatscan design-check SCAN RESULT --design MODEL.ifc`")
    for key in ("alignment", "elements", "assets"):
        if key not in doc:
            raise FormatError(path, f"has no '{key}'", field=key, expected="the layout of docs/design-check.md")
    for i, e in enumerate(doc["elements"]):
        if not isinstance(e, dict) or not {"global_id", "ifc_class", "status"} <= set(e):
            raise FormatError(path, "lacks global_id, ifc_class or status", field=f"elements[{i}]")
    for i, a in enumerate(doc["assets"]):
        if not isinstance(a, dict) or not {"asset_id", "status"} <= set(a):
            raise FormatError(path, "lacks asset_id or status", field=f"assets[{i}]")
    return doc
