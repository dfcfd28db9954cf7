"""The register's exports (docs/register.md, "Exports") on a small fabricated register: two
storeys, three rooms, seven assets (one with no room, one with no storey, one unknown class)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from splatscan.errors import FormatError, InputError
from splatscan.register.exports import FORMATS, export
from splatscan.register.ids import is_global_id, stable_global_id
from splatscan.register.ifc_classes import ifc_class_of
from splatscan.register.model import (
    UNASSIGNED,
    BestView,
    Frame,
    OrientedBox,
    Register,
    RegisteredAsset,
    Room,
    Storey,
    read_register,
)
from splatscan.scene import GaussianScene, ScanDir, read_ply

SCAN = "fabricated-register"
# id, label, storey, room, obox centre, size, yaw
ASSETS = [
    (1, "door", "L0", "L0-R01", (4.95, 2.0, 1.0), (0.9, 0.05, 2.0), 90.0),
    (2, "fire extinguisher", "L0", "L0-R01", (0.3, 0.3, 0.5), (0.2, 0.15, 0.5), 0.0),
    (3, "chair", "L0", "L0-R02", (7.0, 2.0, 0.45), (0.6, 0.5, 0.9), 30.0),
    (4, "exit sign", "L1", "L1-R01", (3.0, 4.9, 5.3), (0.35, 0.05, 0.2), 0.0),
    (5, "mystery gadget", "L1", "L1-R01", (1.0, 1.0, 3.4), (0.3, 0.2, 0.2), 45.0),
    (6, "lamp", "L0", None, (10.5, 2.0, 2.5), (0.4, 0.4, 0.3), 12.5),
    (7, "mug", None, None, (2.0, 2.0, 9.0), (0.1, 0.08, 0.1), 0.0),
]
N_GAUSSIANS = {1: 30, 2: 12, 3: 25, 4: 8, 5: 5, 6: 10, 7: 3}


def make_register() -> Register:
    frame = Frame(((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, 1.0, 0), (0, 0, 0, 1.0)), 1.0, "synthetic-metres",
                  (0.0, 0.0, 1.0), 1000, 0.003)
    storeys = (Storey("L0", 0, 0.0, 2.8), Storey("L1", 1, 3.0, 2.6))
    rooms = (Room("L0-R01", "L0", "office", ((0, 0), (5, 0), (5, 4), (0, 4)), 20.0, 2.8),
             Room("L0-R02", "L0", "L0-R02", ((5, 0), (9, 0), (9, 4), (5, 4)), 16.0, 2.8),
             Room("L1-R01", "L1", "L1-R01", ((0, 0), (6, 0), (6, 5), (3, 5), (3, 3), (0, 3)), 24.0, 2.6))
    assets = []
    for oid, label, storey, room, c, size, yaw in ASSETS:
        r = next((x for x in rooms if x.id == room), None)
        st = next((s for s in storeys if s.id == storey), None)
        rp = (c[0] - r.origin[0], c[1] - r.origin[1], c[2] - st.elevation) if r else None
        assets.append(RegisteredAsset(
            id=oid, label=label, confidence=round(0.3 + 0.08 * oid, 2), storey=storey, room=room, center=c,
            room_position=rp,
            obox=OrientedBox(c, size, yaw), global_id=stable_global_id(SCAN, "asset", oid),
            best_view=BestView("v00", 1, (1.0, 2.0, 30.0, 20.0), 0.8, f"evidence/{oid}.jpg")))
    return Register(SCAN, frame, storeys, rooms, tuple(assets), {"total": 0.1})


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> tuple[Path, Path]:
    """(scan root, result dir): register.json, codebook.json, gaussians.ply,
    object_gaussians.npz and labels.npy, all fabricated."""
    root = tmp_path_factory.mktemp("exports")
    scan_root, out = root / "scan", root / "result"
    scan = ScanDir.create(scan_root, SCAN, ["door", "fire extinguisher", "chair", "exit sign", "lamp", "mug"])
    rng = np.random.default_rng(0)
    n_background = 20
    n = sum(N_GAUSSIANS.values()) + n_background
    scan.write_gaussians(GaussianScene.from_activated(
        rng.uniform(-1, 1, (n, 3)), np.full((n, 3), 0.02), np.tile([1.0, 0, 0, 0], (n, 1)), np.full(n, 0.9),
        rng.uniform(0, 1, (n, 3))))
    make_register().write(out)
    labels = np.zeros(n, np.int32)
    groups, objects, start = {}, [], n_background
    for oid, label, _, _, c, size, _ in ASSETS:
        idx = np.arange(start, start + N_GAUSSIANS[oid], dtype=np.int64)
        start += len(idx)
        groups[str(oid)] = idx
        labels[idx] = oid
        half = np.asarray(size) / 2
        objects.append({"id": oid, "label": label, "label_scores": {label: 1.0},
                        "confidence": round(0.3 + 0.08 * oid, 2),
                        "n_masks": 2, "n_gaussians": len(idx), "center": list(c),
                        "bbox_min": list(np.asarray(c) - half), "bbox_max": list(np.asarray(c) + half)})
    np.savez(out / "object_gaussians.npz", **groups)
    np.save(out / "labels.npy", labels)
    (out / "codebook.json").write_text(json.dumps({"format": "splatscan-codebook/1", "method": "ours",
                                                   "params": {}, "objects": objects, "timings_s": {}}))
    return scan_root, out


@pytest.fixture(scope="module")
def ifc_file(result, tmp_path_factory) -> Path:
    scan_root, out = result
    paths = export("ifc", scan_root, out, tmp_path_factory.mktemp("ifc") / "model.ifc")
    assert len(paths) == 1 and paths[0].is_file()
    return paths[0]


def test_formats_and_media_types():
    assert list(FORMATS) == ["ifc", "cobie", "cobie-csv", "geojson", "csv", "ply"]
    assert FORMATS["ifc"].suffix == ".ifc" and FORMATS["cobie"].suffix == ".xlsx" and FORMATS["csv"].suffix == ".csv"
    assert all(FORMATS[f].folder and FORMATS[f].download_media_type == "application/zip"
               for f in ("cobie-csv", "geojson", "ply"))
    assert FORMATS["cobie"].file_name("office") == "office.xlsx" and FORMATS["ply"].file_name("a") == "a.ply.zip"


def test_stable_global_id():
    g = stable_global_id(SCAN, "asset", 3)
    assert is_global_id(g) and g == stable_global_id(SCAN, "asset", "3")
    assert g != stable_global_id(SCAN, "asset", 4) != stable_global_id("other", "asset", 3)
    assert stable_global_id(SCAN, "storey", "L0") != stable_global_id(SCAN, "space", "L0")


def test_ifc_class_mapping():
    fe = ifc_class_of("Fire_Extinguisher")
    assert (fe.entity, fe.predefined_type, fe.object_type) == ("IfcFireSuppressionTerminal", "USERDEFINED",
                                                                "FIREEXTINGUISHER")
    assert ifc_class_of("door").predefined_type == "DOOR" and ifc_class_of("door").object_type is None
    unknown = ifc_class_of("mystery gadget")
    assert (unknown.entity, unknown.predefined_type, unknown.object_type) == (
        "IfcBuildingElementProxy", "USERDEFINED", "mystery gadget")
    assert ifc_class_of("chair").asset_type == "Moveable" and ifc_class_of("exit sign").asset_type == "Fixed"


def test_ifc_validates(ifc_file):
    import ifcopenshell.validate

    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(str(ifc_file), logger, express_rules=True)  # WHERE rules too
    assert logger.statements == []


def test_ifc_structure(ifc_file):
    import ifcopenshell
    import ifcopenshell.util.element
    import ifcopenshell.util.placement

    f = ifcopenshell.open(str(ifc_file))
    assert f.schema == "IFC4"
    unit = next(u for u in f.by_type("IfcSIUnit") if u.UnitType == "LENGTHUNIT")
    assert unit.Prefix is None and unit.Name == "METRE"
    body = [c for c in f.by_type("IfcGeometricRepresentationSubContext") if c.ContextIdentifier == "Body"]
    assert len(body) == 1 and body[0].ParentContext.ContextType == "Model"
    storeys = {s.Name: s for s in f.by_type("IfcBuildingStorey")}
    assert set(storeys) == {"L0", "L1"} and storeys["L1"].Elevation == pytest.approx(3.0)
    building = f.by_type("IfcBuilding")[0]
    assert ifcopenshell.util.element.get_aggregate(storeys["L0"]) == building
    spaces = {s.Name: s for s in f.by_type("IfcSpace")}
    assert set(spaces) == {"L0-R01", "L0-R02", "L1-R01"}
    assert spaces["L0-R01"].LongName == "office"
    for name, sp in spaces.items():
        assert ifcopenshell.util.element.get_aggregate(sp) == storeys[name[:2]]
        solid = sp.Representation.Representations[0].Items[0]
        assert solid.is_a("IfcExtrudedAreaSolid") and solid.SweptArea.is_a("IfcArbitraryClosedProfileDef")
        assert solid.Depth == pytest.approx(2.6 if name.startswith("L1") else 2.8)
        z = ifcopenshell.util.placement.get_local_placement(sp.ObjectPlacement)[2, 3]
        assert z == pytest.approx(3.0 if name.startswith("L1") else 0.0)
    classified = {}
    for rel in f.by_type("IfcRelAssociatesClassification"):
        ref = rel.RelatingClassification
        if ref.is_a("IfcClassification"):  # the system itself, associated with the project
            assert ref.Name == "SplatScan classes" and rel.RelatedObjects == (f.by_type("IfcProject")[0],)
            continue
        assert ref.ReferencedSource.Name == "SplatScan classes"
        for obj in rel.RelatedObjects:
            classified[obj.GlobalId] = ref.Identification

    reg = make_register()
    for a in reg.assets:
        el = f.by_guid(a.global_id)
        cls = ifc_class_of(a.label)
        assert el.is_a() == cls.entity
        assert el.PredefinedType == cls.predefined_type and el.ObjectType == cls.object_type
        container = ifcopenshell.util.element.get_container(el)
        if a.room is not None:
            assert container.is_a("IfcSpace") and container.Name == a.room
        elif a.storey is not None:
            assert container.is_a("IfcBuildingStorey") and container.Name == a.storey
        else:
            assert container == building
        m = ifcopenshell.util.placement.get_local_placement(el.ObjectPlacement)
        assert np.linalg.norm(m[:3, 3] - np.asarray(a.obox.center)) < 0.01
        assert np.allclose(m[:3, :3], a.obox.matrix()[:3, :3], atol=1e-6)
        solid = el.Representation.Representations[0].Items[0]
        assert (solid.SweptArea.XDim, solid.SweptArea.YDim, solid.Depth) == pytest.approx(a.obox.size)
        psets = ifcopenshell.util.element.get_psets(el)
        assert psets["Pset_ConstructionOccurence"]["TagNumber"] == str(a.id)
        assert psets["Pset_ConstructionOccurence"]["AssetIdentifier"] == a.global_id
        assert classified[a.global_id] == a.label
    assert f.by_guid(reg.assets[1].global_id).ObjectType == "FIREEXTINGUISHER"
    assert f.by_guid(reg.assets[4].global_id).ObjectType == "mystery gadget"


def test_ifc_ids_are_stable(result, ifc_file, tmp_path):
    import ifcopenshell

    again = export("ifc", *result, tmp_path / "again.ifc")[0]
    ids = [sorted((e.is_a(), e.Name or "", e.GlobalId) for e in ifcopenshell.open(str(p)).by_type("IfcRoot"))
           for p in (ifc_file, again)]
    assert ids[0] == ids[1]
    assert len({g for _, _, g in ids[0]}) == len(ids[0])  # unique


def _sheet_rows(ws) -> list[dict]:
    rows = list(ws.iter_rows(values_only=True))
    return [dict(zip(rows[0], r, strict=False)) for r in rows[1:]]


def test_cobie_xlsx(result, ifc_file, tmp_path):
    import ifcopenshell
    import openpyxl

    from splatscan.register.exports.cobie import COBIE_COLUMNS

    path = export("cobie", *result, tmp_path / "register.xlsx")[0]
    wb = openpyxl.load_workbook(path)
    assert wb.sheetnames == ["Contact", "Facility", "Floor", "Space", "Type", "Component", "Attribute"]
    for name in wb.sheetnames:
        assert [c.value for c in wb[name][1]] == COBIE_COLUMNS[name]
    assert COBIE_COLUMNS["Component"] == [
        "Name", "CreatedBy", "CreatedOn", "TypeName", "Space", "Description", "ExtSystem", "ExtObject",
        "ExtIdentifier", "SerialNumber", "InstallationDate", "WarrantyStartDate", "TagNumber", "BarCode",
        "AssetIdentifier"]
    comps = _sheet_rows(wb["Component"])
    reg = make_register()
    assert len(comps) == len(reg.assets)
    f = ifcopenshell.open(str(ifc_file))
    ifc_ids = {e.GlobalId for e in f.by_type("IfcElement")}
    assert {c["ExtIdentifier"] for c in comps} == ifc_ids
    by_tag = {c["TagNumber"]: c for c in comps}
    for a in reg.assets:
        c = by_tag[str(a.id)]
        assert c["Space"] == (a.room or UNASSIGNED) and c["TypeName"] == a.label
        assert c["ExtObject"] == f.by_guid(a.global_id).is_a()
    types = {t["Name"]: t for t in _sheet_rows(wb["Type"])}
    assert set(types) == {a.label for a in reg.assets}
    assert types["door"]["AssetType"] == "Fixed" and types["chair"]["AssetType"] == "Moveable"
    assert {t["AssetType"] for t in types.values()} <= {"Fixed", "Moveable"}
    assert [r["Name"] for r in _sheet_rows(wb["Floor"])] == ["L0", "L1"]
    spaces = _sheet_rows(wb["Space"])
    assert [s["Name"] for s in spaces] == ["L0-R01", "L0-R02", "L1-R01"] and spaces[0]["FloorName"] == "L0"
    assert {c["TypeName"] for c in comps} <= set(types)
    attrs = _sheet_rows(wb["Attribute"])
    names = {c["Name"] for c in comps}
    assert {a["RowName"] for a in attrs} == names and {a["SheetName"] for a in attrs} == {"Component"}
    assert {"Confidence", "BoxLength", "BoxWidth", "BoxHeight", "RoomPositionX"} <= {a["Name"] for a in attrs}
    facility = _sheet_rows(wb["Facility"])
    assert len(facility) == 1 and facility[0]["LinearUnits"] == "meters"


def test_cobie_csv(result, tmp_path):
    from splatscan.register.exports.cobie import COBIE_COLUMNS

    paths = export("cobie-csv", *result, tmp_path / "cobie")
    assert sorted(p.name for p in paths) == sorted(f"{s}.csv" for s in COBIE_COLUMNS)
    with open(tmp_path / "cobie" / "Component.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == COBIE_COLUMNS["Component"]
    assert {r["ExtIdentifier"] for r in rows} == {a.global_id for a in make_register().assets}


def _closed_ring(ring) -> bool:
    return len(ring) >= 4 and ring[0] == ring[-1]


def test_geojson(result, tmp_path):
    from shapely.geometry import shape

    paths = export("geojson", *result, tmp_path / "geo")
    assert sorted(p.name for p in paths) == ["L0.geojson", "L1.geojson", "unassigned.geojson"]
    reg = make_register()
    for p in paths:
        doc = json.loads(p.read_text())
        assert doc["type"] == "FeatureCollection" and "crs" not in doc and "building-frame" in doc["note"]
        storey = p.stem
        for feat in doc["features"]:
            assert feat["type"] == "Feature" and feat["geometry"]["type"] == "Polygon"
            for ring in feat["geometry"]["coordinates"]:
                assert _closed_ring(ring)
            geom = shape(feat["geometry"])
            assert geom.is_valid and geom.exterior.is_ccw
        rooms = [x for x in doc["features"] if x["properties"]["kind"] == "room"]
        assets = [x for x in doc["features"] if x["properties"]["kind"] == "asset"]
        want_rooms = [r for r in reg.rooms if r.storey == storey]
        want_assets = [a for a in reg.assets if (a.storey or "unassigned") == storey]
        assert [x["properties"]["id"] for x in rooms] == [r.id for r in want_rooms]
        assert [x["properties"]["id"] for x in assets] == [a.id for a in want_assets]
        for x, r in zip(rooms, want_rooms, strict=False):
            assert shape(x["geometry"]).area == pytest.approx(r.area_m2)
            assert x["properties"]["height"] == r.height and x["properties"]["name"] == r.name
        for x, a in zip(assets, want_assets, strict=False):
            props = x["properties"]
            assert props["label"] == a.label and props["room"] == a.room
            assert props["z"] == pytest.approx(a.obox.center[2]) and props["height"] == pytest.approx(a.obox.size[2])
            assert shape(x["geometry"]).area == pytest.approx(a.obox.size[0] * a.obox.size[1], abs=1e-5)
            assert shape(x["geometry"]).centroid.x == pytest.approx(a.obox.center[0], abs=1e-6)


def test_csv(result, tmp_path):
    from splatscan.inventory import CSV_COLUMNS

    path = export("csv", *result, tmp_path / "assets.csv")[0]
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    cols = reader.fieldnames
    assert cols[:len(CSV_COLUMNS)] == CSV_COLUMNS
    assert {"storey", "room", "x_b", "y_b", "z_b", "obox_length", "obox_width", "obox_height",
            "obox_yaw_deg", "global_id"} <= set(cols)
    reg = make_register()
    assert [int(r["asset_id"]) for r in rows] == [a.id for a in reg.assets]
    for r, a in zip(rows, reg.assets, strict=False):
        assert r["room"] == (a.room or UNASSIGNED) and r["storey"] == (a.storey or UNASSIGNED)
        assert float(r["x_b"]) == pytest.approx(a.center[0], abs=5e-4)
        assert float(r["obox_yaw_deg"]) == pytest.approx(a.obox.yaw_deg, abs=5e-3)
        assert float(r["obox_length"]) == pytest.approx(a.obox.size[0], abs=5e-4) and r["global_id"] == a.global_id
        # lengths to the millimetre, as a person reads them (never 0.40296999999999994)
        for col in ("x", "y", "z", "size_x", "size_y", "size_z", "x_b", "y_b", "z_b", "obox_length"):
            assert len(r[col].partition(".")[2]) <= 3, (col, r[col])
        assert int(r["n_gaussians"]) == N_GAUSSIANS[a.id]


def test_ply(result, tmp_path):
    scan_root, out = result
    paths = export("ply", scan_root, out, tmp_path / "ply")
    names = sorted(p.name for p in paths)
    assert names == sorted([f"{oid}.ply" for oid in N_GAUSSIANS] + ["labels.npy"])
    scene = read_ply(scan_root / "gaussians.ply")
    groups = np.load(out / "object_gaussians.npz")
    for oid, n in N_GAUSSIANS.items():
        part = read_ply(tmp_path / "ply" / f"{oid}.ply")
        assert len(part) == n
        assert np.array_equal(part.means, scene.means[groups[str(oid)]])
    assert np.array_equal(np.load(tmp_path / "ply" / "labels.npy"), np.load(out / "labels.npy"))


def test_errors(result, tmp_path):
    scan_root, out = result
    with pytest.raises(InputError, match="format"):
        export("dwg", scan_root, out, tmp_path / "x")
    with pytest.raises(FormatError, match="register.json"):
        export("ifc", scan_root, tmp_path / "no-result", tmp_path / "x.ifc")
    (tmp_path / "a-file").write_text("")
    with pytest.raises(InputError, match="a-file"):
        export("geojson", scan_root, out, tmp_path / "a-file")
    broken = tmp_path / "broken"
    reg = make_register()
    bad = Register(reg.scan, reg.frame, reg.storeys, reg.rooms,
                   (RegisteredAsset(**{**reg.assets[0].__dict__, "global_id": "not-an-id"}),), reg.timings_s)
    bad.write(broken)
    np.save(broken / "labels.npy", np.load(out / "labels.npy"))
    with pytest.raises(FormatError, match="global_id"):
        export("ifc", scan_root, broken, tmp_path / "bad.ifc")
    with pytest.raises(FormatError, match="object_gaussians.npz"):
        export("ply", scan_root, broken, tmp_path / "ply")


def test_cli(result, tmp_path):
    from typer.testing import CliRunner

    import splatscan.cli
    from splatscan.cli.app import app

    splatscan.cli._load_commands()
    scan_root, out = result
    res = CliRunner().invoke(app, ["export", str(scan_root), str(out), "--format", "geojson",
                                   "--out", str(tmp_path / "geo")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "geo" / "L0.geojson").is_file()
    res = CliRunner().invoke(app, ["export", str(scan_root), str(out), "--format", "dwg", "--out", str(tmp_path)])
    assert res.exit_code != 0
    assert isinstance(res.exception, InputError) and "dwg" in str(res.exception)
    assert read_register(out).scan == SCAN
