"""The register as a COBie 2.4-shaped workbook (``cobie``, openpyxl) or CSV folder (``cobie-csv``).

Sheets Contact, Facility, Floor, Space, Type, Component, Attribute with the COBie 2.4 column
headers. One Type row per class (AssetType Fixed or Moveable, ``ifc_classes``), one
Component row per asset (ExtIdentifier = the IFC GlobalId of the ``ifc`` export, Space =
the room id or "unassigned"), Attribute rows for each asset's confidence, room position and
box. Values COBie requires but a scan cannot know are "n/a". CreatedOn is register.json's
modification time, so exporting the same register twice gives the same sheets.

A re-scan's export (``changes`` from ``compare.ids.carry_forward_changes``) adds, per
Component, the Attribute rows ``CHANGE_ATTRIBUTES``: ChangeSinceBaseline (the class; n/a when
the comparison does not name the asset), BaselineAssetId (n/a for added) and, for a moved asset,
DisplacementSinceBaseline (the length) and DisplacementSinceBaselineX/Y/Z (building frame), in
meters. Without a comparison there are no such rows."""

from __future__ import annotations

import csv
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from splatscan.register.exports.changes import ASSET_CHANGE_CLASSES, AssetChange, Changes
from splatscan.register.ids import stable_global_id
from splatscan.register.ifc_classes import ifc_class_of
from splatscan.register.model import UNASSIGNED, Register, RegisteredAsset, register_path

NA = "n/a"
EXT_SYSTEM = "SplatScan"
CONTACT = "splatscan@example.invalid"  # COBie needs a contact e-mail for CreatedBy

COBIE_COLUMNS: dict[str, list[str]] = {
    "Contact": ["Email", "CreatedBy", "CreatedOn", "Category", "Company", "Phone", "ExtSystem", "ExtObject",
                "ExtIdentifier", "Department", "OrganizationCode", "GivenName", "FamilyName", "Street",
                "PostalBox", "Town", "StateRegion", "PostalCode", "Country"],
    "Facility": ["Name", "CreatedBy", "CreatedOn", "Category", "ProjectName", "SiteName", "LinearUnits",
                 "AreaUnits", "VolumeUnits", "CurrencyUnit", "AreaMeasurement", "ExternalSystem",
                 "ExternalProjectObject", "ExternalProjectIdentifier", "ExternalSiteObject",
                 "ExternalSiteIdentifier", "ExternalFacilityObject", "ExternalFacilityIdentifier", "Description",
                 "ProjectDescription", "SiteDescription", "Phase"],
    "Floor": ["Name", "CreatedBy", "CreatedOn", "Category", "ExtSystem", "ExtObject", "ExtIdentifier",
              "Description", "Elevation", "Height"],
    "Space": ["Name", "CreatedBy", "CreatedOn", "Category", "FloorName", "Description", "ExtSystem", "ExtObject",
              "ExtIdentifier", "RoomTag", "UsableHeight", "GrossArea", "NetArea"],
    "Type": ["Name", "CreatedBy", "CreatedOn", "Category", "Description", "AssetType", "Manufacturer",
             "ModelNumber", "WarrantyGuarantorParts", "WarrantyDurationParts", "WarrantyGuarantorLabor",
             "WarrantyDurationLabor", "WarrantyDurationUnit", "ExtSystem", "ExtObject", "ExtIdentifier",
             "ReplacementCost", "ExpectedLife", "DurationUnit", "WarrantyDescription", "NominalLength",
             "NominalWidth", "NominalHeight", "ModelReference", "Shape", "Size", "Color", "Finish", "Grade",
             "Material", "Constituents", "Features", "AccessibilityPerformance", "CodePerformance",
             "SustainabilityPerformance"],
    "Component": ["Name", "CreatedBy", "CreatedOn", "TypeName", "Space", "Description", "ExtSystem", "ExtObject",
                  "ExtIdentifier", "SerialNumber", "InstallationDate", "WarrantyStartDate", "TagNumber", "BarCode",
                  "AssetIdentifier"],
    "Attribute": ["Name", "CreatedBy", "CreatedOn", "Category", "SheetName", "RowName", "Value", "Unit",
                  "ExtSystem", "ExtObject", "ExtIdentifier", "Description", "AllowedValues"],
}


CHANGE_ATTRIBUTES = ("ChangeSinceBaseline", "BaselineAssetId", "DisplacementSinceBaseline",
                     "DisplacementSinceBaselineX", "DisplacementSinceBaselineY", "DisplacementSinceBaselineZ")


AttributeRow = tuple[str, object, str, str, str]


def change_attributes(c: AssetChange | None) -> list[AttributeRow]:
    """(Name, Value, Unit, Description, AllowedValues) of one asset's ``AssetChange`` rows (None:
    the comparison does not name the asset)."""
    change = c.change if c is not None else None
    base_id = c.baseline_asset_id if c is not None else None
    rows: list[AttributeRow] = [("ChangeSinceBaseline", change or NA, NA,
             "change since the baseline capture (splatscan compare; n/a: not compared)",
             ",".join(ASSET_CHANGE_CLASSES)),
            ("BaselineAssetId", str(base_id) if base_id is not None else NA, NA,
             "the baseline's asset id this asset carries forward (n/a: added, or not compared)", NA)]
    if c is not None and c.displacement_m is not None:
        desc = "displacement since the baseline capture, building frame"
        rows.append(("DisplacementSinceBaseline", c.distance_m, "meters", "length of the " + desc, NA))
        rows += [(f"DisplacementSinceBaseline{k}", v, "meters", desc, NA)
                 for k, v in zip("XYZ", c.displacement_m, strict=False)]
    return rows


def component_name(a: RegisteredAsset) -> str:
    """The Component's unique Name: ``"<class> <id>"``."""
    return f"{a.label} {a.id}"


def _r(v: float, nd: int = 4) -> float:
    return round(float(v), nd)


Sheets = dict[str, list[dict[str, Any]]]


def cobie_sheets(register: Register, created_on: str, changes: Changes | None = None) -> Sheets:
    """Sheet name -> rows (dicts keyed by ``COBIE_COLUMNS``), in COBie's sheet order. ``changes``:
    {asset id: ``compare.ids.AssetChange``} of a re-scan, or None."""
    scan = register.scan or "scan"
    base = {"CreatedBy": CONTACT, "CreatedOn": created_on}
    ext = {"ExtSystem": EXT_SYSTEM}
    sheets: Sheets = {name: [] for name in COBIE_COLUMNS}
    sheets["Contact"].append({**base, "Email": CONTACT, "Category": NA, "Company": "SplatScan", "Phone": NA,
                              **ext, "ExtObject": "IfcPersonAndOrganization", "ExtIdentifier": NA})
    sheets["Facility"].append({
        **base, "Name": scan, "Category": NA, "ProjectName": scan, "SiteName": scan, "LinearUnits": "meters",
        "AreaUnits": "square meters", "VolumeUnits": "cubic meters", "CurrencyUnit": NA,
        "AreaMeasurement": "free floor area of the room polygons (docs/register.md)", "ExternalSystem": EXT_SYSTEM,
        "ExternalProjectObject": "IfcProject", "ExternalProjectIdentifier": stable_global_id(scan, "project", scan),
        "ExternalSiteObject": "IfcSite", "ExternalSiteIdentifier": stable_global_id(scan, "site", scan),
        "ExternalFacilityObject": "IfcBuilding",
        "ExternalFacilityIdentifier": stable_global_id(scan, "building", scan),
        "Description": f"asset register of scan {scan}", "ProjectDescription": NA, "SiteDescription": NA,
        "Phase": NA})
    for s in register.storeys:
        sheets["Floor"].append({**base, "Name": s.id, "Category": "Floor", **ext, "ExtObject": "IfcBuildingStorey",
                                "ExtIdentifier": stable_global_id(scan, "storey", s.id),
                                "Description": f"storey {s.index}", "Elevation": _r(s.elevation),
                                "Height": _r(s.height)})
    for r in register.rooms:
        sheets["Space"].append({**base, "Name": r.id, "Category": NA, "FloorName": r.storey, "Description": r.name,
                                **ext, "ExtObject": "IfcSpace", "ExtIdentifier": stable_global_id(scan, "space", r.id),
                                "RoomTag": r.name, "UsableHeight": _r(r.height), "GrossArea": _r(r.area_m2),
                                "NetArea": _r(r.area_m2)})
    for label in sorted({a.label for a in register.assets}):
        cls = ifc_class_of(label)
        sheets["Type"].append({**base, "Name": label, "Category": cls.category, "Description": label,
                               "AssetType": cls.asset_type, **ext, "ExtObject": f"{cls.entity}Type",
                               "ExtIdentifier": NA})
    for a in register.assets:
        cls = ifc_class_of(a.label)
        name = component_name(a)
        sheets["Component"].append({
            **base, "Name": name, "TypeName": a.label, "Space": a.room or UNASSIGNED,
            "Description": f"{a.label} (storey {a.storey or UNASSIGNED}, confidence {a.confidence:.3f})",
            **ext, "ExtObject": cls.entity, "ExtIdentifier": a.global_id, "TagNumber": str(a.id),
            "AssetIdentifier": a.global_id})
        length, width, height = a.obox.size
        values: list[tuple[str, object, str, str]] = [
                  ("Confidence", a.confidence, NA, "the codebook's class confidence"),
                  ("Storey", a.storey or UNASSIGNED, NA, "storey id"),
                  ("CentreX", a.center[0], "meters", "centre, building frame"),
                  ("CentreY", a.center[1], "meters", "centre, building frame"),
                  ("CentreZ", a.center[2], "meters", "centre, building frame")]
        if a.room_position is not None:
            desc = "centre from the room's lowest x, lowest y corner and the storey floor"
            values += [(f"RoomPosition{k}", v, "meters", desc) for k, v in zip("XYZ", a.room_position, strict=False)]
        values += [("BoxLength", length, "meters", "oriented box"), ("BoxWidth", width, "meters", "oriented box"),
                   ("BoxHeight", height, "meters", "oriented box"),
                   ("BoxYaw", a.obox.yaw_deg, "degrees", "length axis from building x")]
        attributes: list[AttributeRow] = [(*v, NA) for v in values]
        if changes is not None:
            attributes += change_attributes(changes.get(a.id))
        for key, value, unit, desc, allowed in attributes:
            sheets["Attribute"].append({**base, "Name": key, "Category": "Submitted", "SheetName": "Component",
                                        "RowName": name,
                                        "Value": _r(value, 6) if isinstance(value, (int, float)) else value,
                                        "Unit": unit, **ext, "ExtObject": cls.entity, "ExtIdentifier": a.global_id,
                                        "Description": desc, "AllowedValues": allowed})
    for name, rows in sheets.items():  # every column present; unknown ones "n/a"
        sheets[name] = [{c: row.get(c, NA) for c in COBIE_COLUMNS[name]} for row in rows]
    return sheets


def _created_on(result_dir: str | Path) -> str:
    mtime = register_path(result_dir).stat().st_mtime
    return datetime.fromtimestamp(int(mtime), UTC).strftime("%Y-%m-%dT%H:%M:%S")


def write_cobie_xlsx(sheets: Sheets, path: str | Path) -> Path:
    from openpyxl import Workbook
    from openpyxl.styles import Font

    path = Path(path)
    wb = Workbook()
    wb.remove(wb.active)
    for name, rows in sheets.items():
        ws = wb.create_sheet(name)
        ws.append(COBIE_COLUMNS[name])
        for cell in ws[1]:
            cell.font = Font(bold=True)
        for row in rows:
            ws.append([row[c] for c in COBIE_COLUMNS[name]])
        ws.freeze_panes = "A2"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    wb.save(tmp)
    tmp.replace(path)
    return path


def write_cobie_csv(sheets: Sheets, folder: str | Path) -> list[Path]:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, rows in sheets.items():
        path = folder / f"{name}.csv"
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, COBIE_COLUMNS[name], lineterminator="\n")
            w.writeheader()
            w.writerows(rows)
        tmp.replace(path)
        paths.append(path)
    return paths


def export_cobie(register: Register, result_dir: str | Path, out: str | Path,
                 changes: Changes | None = None) -> list[Path]:
    return [write_cobie_xlsx(cobie_sheets(register, _created_on(result_dir), changes), out)]


def export_cobie_csv(register: Register, result_dir: str | Path, out: str | Path,
                     changes: Changes | None = None) -> list[Path]:
    return write_cobie_csv(cobie_sheets(register, _created_on(result_dir), changes), out)
