"""The register as the inventory CSV (``splatscan.inventory``) plus where each asset is.

Columns: ``inventory.CSV_COLUMNS`` as ``inventory.asset_row`` fills them from codebook.json
(the scan's world frame), then ``REGISTER_COLUMNS``: storey, room ("unassigned" for none),
the centre in the building frame (x_b, y_b, z_b), the oriented box (length, width, height,
yaw) and the IFC GlobalId. Lengths are in metres to the millimetre, the yaw in degrees to 0.01.
One row per register asset, in register order.

A re-scan's export (a comparison applies: ``changes`` from ``compare.ids.carry_forward_changes``)
appends ``CHANGE_COLUMNS`` at the end: the change class, the baseline's asset id (empty for
added), and for a moved asset the displacement's length and vector (building frame, metres;
empty otherwise). Without a comparison the columns are not written at all, so a plain export is
the file it always was."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from splatscan.errors import FormatError
from splatscan.inventory import CSV_COLUMNS, asset_row, mm, read_inventory
from splatscan.register.exports.changes import AssetChange, Changes
from splatscan.register.model import UNASSIGNED, Register

REGISTER_COLUMNS = ["storey", "room", "x_b", "y_b", "z_b", "obox_length", "obox_width", "obox_height",
                    "obox_yaw_deg", "global_id"]
COLUMNS = CSV_COLUMNS + REGISTER_COLUMNS
CHANGE_COLUMNS = ["change", "baseline_asset_id", "displacement_m", "displacement_dx", "displacement_dy",
                  "displacement_dz"]


def change_values(c: AssetChange | None) -> dict[str, Any]:
    """The ``CHANGE_COLUMNS`` of one asset's ``AssetChange`` (None: the comparison does not name it)."""
    d = c.displacement_m if c is not None else None
    return {"change": c.change if c is not None else None,
            "baseline_asset_id": c.baseline_asset_id if c is not None else None,
            "displacement_m": mm(c.distance_m) if c is not None and c.distance_m is not None else None,
            **{f"displacement_d{k}": (mm(d[i]) if d is not None else None) for i, k in enumerate("xyz")}}


def register_rows(register: Register, result_dir: str | Path,
                  changes: Changes | None = None) -> list[dict[str, Any]]:
    records = {r.object_id: r for r in read_inventory(result_dir)}
    rows: list[dict[str, Any]] = []
    for a in register.assets:
        rec = records.get(a.id)
        if rec is None:
            raise FormatError(Path(result_dir) / "codebook.json", f"has no object {a.id} of the register",
                              field="objects", hint="the register is older than the codebook: rerun "
                              "`splatscan register`")
        length, width, height = a.obox.size
        rows.append({**asset_row(rec), "storey": a.storey or UNASSIGNED, "room": a.room or UNASSIGNED,
                     "x_b": mm(a.center[0]), "y_b": mm(a.center[1]), "z_b": mm(a.center[2]),
                     "obox_length": mm(length), "obox_width": mm(width), "obox_height": mm(height),
                     "obox_yaw_deg": round(float(a.obox.yaw_deg), 2),
                     "global_id": a.global_id})
        if changes is not None:
            rows[-1].update(change_values(changes.get(a.id)))
    return rows


def export_csv(register: Register, result_dir: str | Path, out: str | Path,
               changes: Changes | None = None) -> list[Path]:
    """``changes``: {asset id: ``compare.ids.AssetChange``} of a re-scan (adds ``CHANGE_COLUMNS``)."""
    path = Path(out)
    rows = register_rows(register, result_dir, changes)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, COLUMNS + (CHANGE_COLUMNS if changes is not None else []), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)
    return [path]
