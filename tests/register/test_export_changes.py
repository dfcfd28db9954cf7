"""What changed, in a re-scan's exports (docs/rescans.md, "Ids"; docs/register.md, "Exports"):
with a comparison every format but ply carries each asset's change class, baseline asset id and
a move's displacement; without one the files are as before. On the fabricated register of
test_exports.py with a hand-made changes.json (one asset of each class, one not named)."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from splatscan.compare.exports import export
from splatscan.compare.run import CHANGES_FORMAT
from splatscan.register.ids import stable_global_id
from tests.register.test_exports import SCAN, make_register, result  # noqa: F401  (result: the fixture)

BASE_NAME = "fabricated-baseline"
# x_base = s·R·x_new + t: R a quarter turn about z, s = 2 (the register's frame is the identity,
# so a displacement d of changes.json is Rᵀ·d / 2 in the exported building frame)
R = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
S = 2.0
# new codebook id -> (class, base id, stable id, displacement in changes.json)
RECORDS = {
    1: ("unchanged", 11, 11, [0.01, 0.0, 0.0]),      # door
    2: ("moved", 12, 12, [1.2, 0.0, -0.5]),          # fire extinguisher: (0, -0.6, -0.25) m, 0.65 m
    3: ("relabelled", 13, 13, [0.2, 0.0, 0.0]),      # chair (a stool before)
    4: ("added", None, 20, None),                    # exit sign
    # 5 (mystery gadget): not named, a class only this scan lists
    6: ("unverified", None, 21, None),               # lamp (claimed added, never looked at)
    7: ("moved", 14, 14, [0.0, 2.0, 0.0]),           # mug: (1, 0, 0) m
}
WANT_DISP = {2: (0.0, -0.6, -0.25), 7: (1.0, 0.0, 0.0)}
WANT_DIST = {2: 0.65, 7: 1.0}
SPARE = 22  # the stable id the not-named asset 5 gets with tags: above every other
LABELS = {a.id: a.label for a in make_register().assets}


def _changes_doc(result_dir: Path) -> dict:
    recs = [{"class": cls, "base_id": b, "new_id": n, "asset_id": sid, "label": LABELS[n],
             "base_label": "stool" if cls == "relabelled" else (LABELS[n] if b is not None else None),
             "displacement_m": d, "distance_m": round(float(np.linalg.norm(d)), 4) if d else None, "part_of": None}
            for n, (cls, b, sid, d) in RECORDS.items()]
    recs.append({"class": "removed", "base_id": 15, "new_id": None, "asset_id": 15, "label": "chair",
                 "base_label": "chair", "displacement_m": None, "distance_m": None, "part_of": None})
    return {"format": CHANGES_FORMAT, "transform": {"R": R, "t": [3.0, 1.0, 0.0], "s": S}, "changes": recs,
            "base": {"scan": "/nowhere/base", "name": BASE_NAME, "result": ""},
            "new": {"scan": "/nowhere/new", "name": SCAN, "result": str(result_dir)}}


@pytest.fixture(scope="module")
def rescan(result, tmp_path_factory) -> tuple[Path, Path, Path]:  # noqa: F811 (the imported fixture)
    """(scan root, result dir, comparison dir): the fabricated result with
    ``comparisons/c1/changes.json``."""
    scan_root, out0 = result
    out = tmp_path_factory.mktemp("rescan") / "result"
    shutil.copytree(out0, out)
    cmp_dir = out / "comparisons" / "c1"
    cmp_dir.mkdir(parents=True)
    (cmp_dir / "changes.json").write_text(json.dumps(_changes_doc(out)))
    return scan_root, out, cmp_dir


def _plain(result_dir: Path, tmp: Path) -> Path:
    """The result without its comparisons (a copy)."""
    plain = tmp / "plain-result"
    shutil.copytree(result_dir, plain, ignore=shutil.ignore_patterns("comparisons"))
    return plain


def test_carry_forward_changes_follow_the_renamed_assets(rescan):
    from splatscan.compare.ids import NOT_COMPARED, carry_forward, carry_forward_changes

    _, out, cmp_dir = rescan
    reg = make_register()
    assert carry_forward_changes(reg, out, cmp_dir)[0] == carry_forward(reg, out, cmp_dir)
    for tags in (False, True):
        new, changes = carry_forward_changes(reg, out, cmp_dir, tags=tags)
        assert set(changes) == {a.id for a in new.assets}
        for old, a in zip(reg.assets, new.assets, strict=False):
            c = changes[a.id]
            if old.id not in RECORDS:
                assert c == NOT_COMPARED and a.id == (SPARE if tags else old.id)
                continue
            cls, base_id, sid, _ = RECORDS[old.id]
            assert a.id == (sid if tags else old.id) and a.label == old.label
            assert (c.change, c.baseline_asset_id) == (cls, base_id)
            if old.id in WANT_DISP:
                assert c.displacement_m == pytest.approx(WANT_DISP[old.id]) and c.distance_m == WANT_DIST[old.id]
            else:
                assert c.displacement_m is None and c.distance_m is None
            if base_id is not None:
                assert a.global_id == stable_global_id(BASE_NAME, "asset", base_id)
    # no comparison: the register as it is, no changes
    plain = Path(str(out) + "-none")
    shutil.copytree(out, plain, ignore=shutil.ignore_patterns("comparisons"))
    assert carry_forward_changes(reg, plain) == (reg, None)


def test_building_displacement_uses_the_transform_and_the_frame():
    from splatscan.compare.ids import building_displacement
    from splatscan.register.model import Frame

    # building_from_world: scale 0.5, a quarter turn the other way
    m = np.eye(4)
    m[:3, :3] = 0.5 * np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    frame = Frame(tuple(map(tuple, m)), 0.5, "reference", (0.0, 0.0, 1.0), 10, 0.01)
    d = building_displacement([1.2, 0.0, -0.5], {"R": R, "s": S}, frame)
    assert d == pytest.approx((-0.3, 0.0, -0.125))  # R^T d / s = (0, -0.6, -0.25), then 0.5 * R_b
    assert building_displacement([1.0, 2.0, 3.0], {}, frame) == pytest.approx((1.0, -0.5, 1.5))


def test_csv_carries_the_changes(rescan, tmp_path):
    from splatscan.register.exports.table import CHANGE_COLUMNS, COLUMNS

    scan_root, out, cmp_dir = rescan
    with open(export("csv", scan_root, out, tmp_path / "assets.csv")[0], newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert reader.fieldnames == COLUMNS + CHANGE_COLUMNS
    assert CHANGE_COLUMNS == ["change", "baseline_asset_id", "displacement_m", "displacement_dx", "displacement_dy",
                              "displacement_dz"]
    by_id = {int(r["asset_id"]): r for r in rows}  # csv: the codebook ids (no stable tags)
    assert set(by_id) == set(LABELS)
    for oid, r in by_id.items():
        assert r["label"] == LABELS[oid]
        if oid not in RECORDS:
            assert all(r[c] == "" for c in CHANGE_COLUMNS)
            continue
        cls, base_id, _, _ = RECORDS[oid]
        assert r["change"] == cls
        assert r["baseline_asset_id"] == ("" if base_id is None else str(base_id))
        if oid in WANT_DISP:
            assert float(r["displacement_m"]) == pytest.approx(WANT_DIST[oid])
            assert [float(r[f"displacement_d{k}"]) for k in "xyz"] == pytest.approx(WANT_DISP[oid])
        else:
            assert all(r[c] == "" for c in ("displacement_m", "displacement_dx", "displacement_dy", "displacement_dz"))
    assert by_id[4]["change"] == "added" and by_id[4]["baseline_asset_id"] == ""
    # the same with --comparison named
    named = export("csv", scan_root, out, tmp_path / "named.csv", comparison=cmp_dir)[0]
    assert named.read_text() == (tmp_path / "assets.csv").read_text()


def test_csv_without_a_comparison_is_unchanged(rescan, tmp_path):
    scan_root, out, _ = rescan
    plain = _plain(out, tmp_path)
    text = export("csv", scan_root, plain, tmp_path / "plain.csv")[0].read_text()
    # the plain header, exactly: no change columns
    assert text.splitlines()[0] == (
        "asset_id,label,confidence,score_aggregate,x,y,z,size_x,size_y,size_z,min_x,min_y,min_z,max_x,max_y,max_z,n_views,"
        "n_gaussians,storey,room,x_b,y_b,z_b,obox_length,obox_width,obox_height,obox_yaw_deg,global_id")
    assert "change" not in text and "baseline" not in text
    for fmt in ("geojson", "cobie-csv"):
        for p in export(fmt, scan_root, plain, tmp_path / f"plain-{fmt}"):
            body = p.read_text()
            assert "baseline" not in body.lower() and '"change"' not in body


def test_geojson_carries_the_changes(rescan, tmp_path):
    scan_root, out, _ = rescan
    props = {}
    for p in export("geojson", scan_root, out, tmp_path / "geo"):
        for feat in json.loads(p.read_text())["features"]:
            if feat["properties"]["kind"] == "asset":
                props[feat["properties"]["id"]] = feat["properties"]
            else:
                assert "change" not in feat["properties"]  # rooms: no change
    assert set(props) == set(LABELS)
    for oid, pr in props.items():
        if oid not in RECORDS:
            assert (pr["change"], pr["baseline_asset_id"], pr["displacement_m"], pr["distance_m"]) == (None,) * 4
            continue
        cls, base_id, _, _ = RECORDS[oid]
        assert (pr["change"], pr["baseline_asset_id"]) == (cls, base_id)
        if oid in WANT_DISP:
            assert pr["displacement_m"] == pytest.approx(list(WANT_DISP[oid])) and pr["distance_m"] == WANT_DIST[oid]
        else:
            assert pr["displacement_m"] is None and pr["distance_m"] is None
    assert props[4]["change"] == "added" and props[4]["baseline_asset_id"] is None
    assert props[2]["global_id"] == stable_global_id(BASE_NAME, "asset", 12)


def _sheet_rows(ws) -> list[dict]:
    rows = list(ws.iter_rows(values_only=True))
    return [dict(zip(rows[0], r, strict=False)) for r in rows[1:]]


def _component_changes(components: list[dict], attributes: list[dict]) -> dict[str, dict]:
    """TagNumber -> {attribute name: (value, unit)} of the change attributes."""
    from splatscan.register.exports.cobie import CHANGE_ATTRIBUTES

    by_name = {c["Name"]: str(c["TagNumber"]) for c in components}
    out = {tag: {} for tag in by_name.values()}
    for a in attributes:
        if a["Name"] in CHANGE_ATTRIBUTES:
            assert a["SheetName"] == "Component"
            out[by_name[a["RowName"]]][a["Name"]] = (a["Value"], a["Unit"])
    return out


def _check_cobie(got: dict[str, dict], components: list[dict], number) -> None:
    tag_of = {oid: str(RECORDS[oid][2] if oid in RECORDS else SPARE) for oid in LABELS}  # stable ids as tags
    label_of_tag = {str(c["TagNumber"]): c["TypeName"] for c in components}
    assert set(got) == set(tag_of.values())
    for oid, tag in tag_of.items():
        attrs = got[tag]
        assert label_of_tag[tag] == LABELS[oid]  # the change follows the renamed asset
        if oid not in RECORDS:
            assert attrs == {"ChangeSinceBaseline": ("n/a", "n/a"), "BaselineAssetId": ("n/a", "n/a")}
            continue
        cls, base_id, _, _ = RECORDS[oid]
        assert attrs["ChangeSinceBaseline"] == (cls, "n/a")
        assert attrs["BaselineAssetId"] == ("n/a" if base_id is None else str(base_id), "n/a")
        if oid in WANT_DISP:
            assert number(attrs["DisplacementSinceBaseline"][0]) == pytest.approx(WANT_DIST[oid])
            assert [number(attrs[f"DisplacementSinceBaseline{k}"][0]) for k in "XYZ"] == pytest.approx(WANT_DISP[oid])
            assert {attrs[f"DisplacementSinceBaseline{k}"][1] for k in ("", "X", "Y", "Z")} == {"meters"}
        else:
            assert set(attrs) == {"ChangeSinceBaseline", "BaselineAssetId"}
    assert got["20"]["ChangeSinceBaseline"][0] == "added" and got["20"]["BaselineAssetId"][0] == "n/a"


def test_cobie_workbook_carries_the_changes(rescan, tmp_path):
    import openpyxl

    scan_root, out, _ = rescan
    wb = openpyxl.load_workbook(export("cobie", scan_root, out, tmp_path / "register.xlsx")[0])
    comps, attrs = _sheet_rows(wb["Component"]), _sheet_rows(wb["Attribute"])
    _check_cobie(_component_changes(comps, attrs), comps, float)
    change_rows = [a for a in attrs if a["Name"] == "ChangeSinceBaseline"]
    assert len(change_rows) == len(comps)
    assert change_rows[0]["AllowedValues"] == "unchanged,moved,added,relabelled,unverified"
    assert {a["Category"] for a in change_rows} == {"Submitted"}


def test_cobie_csv_carries_the_changes(rescan, tmp_path):
    scan_root, out, _ = rescan
    export("cobie-csv", scan_root, out, tmp_path / "cobie")
    sheets = {}
    for name in ("Component", "Attribute"):
        with open(tmp_path / "cobie" / f"{name}.csv", newline="") as fh:
            sheets[name] = list(csv.DictReader(fh))
    _check_cobie(_component_changes(sheets["Component"], sheets["Attribute"]), sheets["Component"], float)


def test_ifc_carries_the_changes_and_validates(rescan, tmp_path):
    import ifcopenshell
    import ifcopenshell.util.element
    import ifcopenshell.validate

    scan_root, out, _ = rescan
    path = export("ifc", scan_root, out, tmp_path / "new.ifc")[0]
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(str(path), logger, express_rules=True)
    assert logger.statements == []
    f = ifcopenshell.open(str(path))
    by_tag = {el.Tag: el for el in f.by_type("IfcElement")}
    for oid, label in LABELS.items():
        el = by_tag[str(RECORDS[oid][2] if oid in RECORDS else SPARE)]
        assert el.Description == label
        psets = ifcopenshell.util.element.get_psets(el)
        if oid not in RECORDS:
            assert "SplatScan_Change" not in psets
            continue
        cls, base_id, _, _ = RECORDS[oid]
        ps = psets["SplatScan_Change"]
        assert ps["Change"] == cls and ps.get("BaselineAssetId") == base_id
        if oid in WANT_DISP:
            assert ps["Displacement"] == pytest.approx(WANT_DIST[oid])
            assert [ps[f"Displacement{k}"] for k in "XYZ"] == pytest.approx(WANT_DISP[oid])
        else:
            assert not any(k.startswith("Displacement") for k in ps)
    pset = next(p for p in f.by_type("IfcPropertySet") if p.Name == "SplatScan_Change"
                and any(q.Name == "Displacement" for q in p.HasProperties))
    types = {q.Name: q.NominalValue.is_a() for q in pset.HasProperties}
    assert types == {"Change": "IfcLabel", "BaselineAssetId": "IfcInteger", "Displacement": "IfcLengthMeasure",
                     "DisplacementX": "IfcLengthMeasure", "DisplacementY": "IfcLengthMeasure",
                     "DisplacementZ": "IfcLengthMeasure"}
    assert "BaselineAssetId" not in ifcopenshell.util.element.get_psets(by_tag["20"])["SplatScan_Change"]
    # the entities of the plain export keep their ids: the change psets come after them
    plain = export("ifc", scan_root, _plain(out, tmp_path), tmp_path / "plain.ifc", comparison=None)[0]
    g = ifcopenshell.open(str(plain))
    assert not [p for p in g.by_type("IfcPropertySet") if p.Name == "SplatScan_Change"]
    plain_ids = {e.id(): e.GlobalId for e in g.by_type("IfcRoot") if not e.is_a("IfcElement")}
    for step_id, gid in plain_ids.items():
        assert f.by_id(step_id).GlobalId == gid
    # one change pset per asset the comparison names
    assert len(f.by_type("IfcPropertySet")) - len(g.by_type("IfcPropertySet")) == len(RECORDS)
