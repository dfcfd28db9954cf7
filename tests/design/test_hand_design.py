"""A design model written by hand with ifcopenshell (millimetres, a rotated and shifted design
frame, a storey 3 m up, entities and names the generator never writes, a type carried by the
type object, geometry only on the type, an element with no geometry) checked against a scan."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from splatscan.design.bcf import read_bcf
from splatscan.design.params import DesignParams
from splatscan.design.run import run_design_check
from tests.design.conftest import box_body

SHIFT = np.array([10.0, 20.0])
STOREY_Z = 3.0


def design_from_building(p):
    """The design frame: building x, y turned 90 degrees and shifted; the storey 3 m up."""
    x, y, z = p
    return np.array([-y + SHIFT[0], x + SHIFT[1], z + STOREY_Z])


def _matrix(center_b, yaw_b_deg):
    m = np.eye(4)
    a = np.radians(yaw_b_deg + 90.0)
    m[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    m[:3, 3] = design_from_building(center_b)
    return m


def write_design(path, *, few: bool = False):
    import ifcopenshell.api.aggregate
    import ifcopenshell.api.context
    import ifcopenshell.api.geometry
    import ifcopenshell.api.project
    import ifcopenshell.api.root
    import ifcopenshell.api.spatial
    import ifcopenshell.api.type
    import ifcopenshell.api.unit

    f = ifcopenshell.api.project.create_file(version="IFC4")
    project = ifcopenshell.api.root.create_entity(f, ifc_class="IfcProject", name="hand design")
    ifcopenshell.api.unit.assign_unit(f, length={"is_metric": True, "raw": "MILLIMETERS"})
    model = ifcopenshell.api.context.add_context(f, context_type="Model")
    body = ifcopenshell.api.context.add_context(f, context_type="Model", context_identifier="Body",
                                                target_view="MODEL_VIEW", parent=model)
    site = ifcopenshell.api.root.create_entity(f, ifc_class="IfcSite", name="site")
    building = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBuilding", name="building")
    storey = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBuildingStorey", name="Level 1")
    storey.Elevation = STOREY_Z * 1000
    ifcopenshell.api.aggregate.assign_object(f, products=[site], relating_object=project)
    ifcopenshell.api.aggregate.assign_object(f, products=[building], relating_object=site)
    ifcopenshell.api.aggregate.assign_object(f, products=[storey], relating_object=building)
    ids = {}

    def add(key, ifc_class, center_b, yaw_b=0.0, size_m=None, name=None, predefined=None, object_type=None,
            type_obj=None):
        el = ifcopenshell.api.root.create_entity(f, ifc_class=ifc_class, name=name, predefined_type=predefined)
        if object_type is not None:
            el.ObjectType = object_type
        ifcopenshell.api.spatial.assign_container(f, products=[el], relating_structure=storey)
        ifcopenshell.api.geometry.edit_object_placement(f, product=el, matrix=_matrix(center_b, yaw_b))
        if size_m is not None:
            rep = box_body(f, body, *(1000 * s for s in size_m))
            ifcopenshell.api.geometry.assign_representation(f, product=el, representation=rep)
        if type_obj is not None:
            ifcopenshell.api.type.assign_type(f, related_objects=[el], relating_type=type_obj)
        ids[key] = el.GlobalId
        return el

    add("door_a", "IfcDoor", (0.04, 1.0, 1.05), 90.0, (0.9, 0.08, 2.1), name="Door:Single-Flush:101")
    add("door_b", "IfcDoor", (3.5, 0.04, 1.05), 0.0, (0.9, 0.08, 2.1))
    if not few:
        add("extinguisher", "IfcFurnishingElement", (5.9, 3.0, 0.6), 0.0, (0.16, 0.16, 0.55), name="FireExtinguisher")
        sign_type = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBuildingElementProxyType", name="Generic",
                                                        predefined_type="USERDEFINED")
        sign_type.ElementType = "EXIT_SIGN"
        ifcopenshell.api.geometry.assign_representation(f, product=sign_type,
                                                        representation=box_body(f, body, 320.0, 50.0, 160.0))
        sign = add("sign", "IfcBuildingElementProxy", (1.0, 3.97, 2.3), 0.0, name="Proxy 7", type_obj=sign_type)
        sign.Representation = None  # assign_type mapped the type's shape onto it: only the type has one now
        add("lamp", "IfcLamp", (1.5, 2.5, 2.5), 0.0, name="Bulb")
        alarm_type = ifcopenshell.api.root.create_entity(f, ifc_class="IfcAlarmType", name="Pull station",
                                                         predefined_type="MANUALPULLBOX")
        add("alarm", "IfcAlarm", (4.5, 1.5, 0.45), 0.0, (0.1, 0.05, 0.15), type_obj=alarm_type)
        add("missing", "IfcFireSuppressionTerminal", (1.0, 0.1, 0.6), 0.0, (0.16, 0.16, 0.55),
            predefined="USERDEFINED", object_type="Fire extinguisher")
        add("unseen", "IfcWindow", (7.5, 2.0, 1.5), 90.0, (1.0, 0.04, 1.0))
        add("toilet", "IfcSanitaryTerminal", (2.0, 2.0, 0.4), 0.0, (0.6, 0.4, 0.8), predefined="TOILETPAN")
        add("wall", "IfcWall", (3.0, 0.0, 1.3), 0.0, (6.0, 0.1, 2.6))
    f.write(str(path))
    return ids


@pytest.fixture(scope="module")
def checked(hand_scan, tmp_path_factory):
    scan, result = hand_scan
    tmp = tmp_path_factory.mktemp("hand")
    ids = write_design(tmp / "design.ifc")
    summary = run_design_check(scan, result, tmp / "design.ifc", out_dir=tmp / "out")
    doc = json.loads((tmp / "out" / "design_check.json").read_text())
    return ids, summary, doc, tmp / "out"


def test_every_status_of_a_hand_written_design(checked):
    ids, summary, doc, _ = checked
    assert doc["format"] == "splatscan-design-check/1" and summary["alignment"] == "trusted"
    from splatscan import schemas

    schemas.validate(doc, "design-check", path="design_check.json")
    by_id = {e["global_id"]: e for e in doc["elements"]}
    status = {k: by_id[g]["status"] for k, g in ids.items() if g in by_id}
    assert status == {"door_a": "installed", "door_b": "installed", "extinguisher": "installed",
                      "sign": "displaced", "lamp": "installed", "alarm": "other_type", "missing": "missing",
                      "unseen": "not_seen", "toilet": "not_checked"}
    assert ids["wall"] not in by_id and doc["design"]["ignored_by_ifc_class"] == {"IfcWall": 1}
    assert by_id[ids["sign"]]["asset_id"] == 4 and by_id[ids["sign"]]["distance_m"] == pytest.approx(2.0, abs=0.05)
    assert by_id[ids["alarm"]]["asset_id"] == 6 and by_id[ids["alarm"]]["asset_class"] == "chair"
    assert by_id[ids["missing"]]["seen_views"] >= 3 and by_id[ids["unseen"]]["seen_views"] == 0
    assert [(a["asset_id"], a["status"]) for a in doc["assets"]] == [(7, "not_in_design")]


def test_names_types_boxes_and_frame_read_as_bim_tools_write_them(checked):
    ids, _, doc, _ = checked
    by_id = {e["global_id"]: e for e in doc["elements"]}
    assert by_id[ids["extinguisher"]]["class"] == "fire extinguisher"  # "FireExtinguisher" on a furnishing
    assert by_id[ids["extinguisher"]]["matched_by"] == "element Name 'fireextinguisher'"
    assert by_id[ids["sign"]]["class"] == "exit sign"  # "EXIT_SIGN" on the type object only
    assert by_id[ids["sign"]]["matched_by"].startswith("type object ElementType")
    assert by_id[ids["alarm"]]["class"] == "fire alarm"  # MANUALPULLBOX on the type object
    assert by_id[ids["lamp"]]["class"] == "lamp"  # IfcLamp, by entity
    assert by_id[ids["door_a"]]["box_source"] == "geometry"
    assert by_id[ids["sign"]]["box_source"] == "type_geometry"
    assert by_id[ids["lamp"]]["box_source"] == "placement"
    assert by_id[ids["door_a"]]["size"] == pytest.approx([0.9, 0.08, 2.1], abs=1e-3)  # millimetres read as metres
    assert by_id[ids["door_a"]]["center"] == pytest.approx([0.04, 1.0, 1.05], abs=0.02)  # in the building frame
    a = doc["alignment"]
    assert a["rotation_deg"] == pytest.approx(-90.0, abs=0.5) and a["rms_m"] < 0.02
    assert np.asarray(a["building_from_design"])[2, 3] == pytest.approx(-STOREY_Z, abs=1e-6)


def test_bcf_csv_and_plan_read_back(checked):
    ids, _, doc, out = checked
    topics = read_bcf(out / "design_check.bcf")
    labels = sorted(t["labels"][0] for t in topics)
    assert labels == ["displaced", "missing", "not_in_design", "other_type"]
    selected = {t["labels"][0]: t["viewpoints"][0]["components"] for t in topics}
    assert selected["missing"] == [ids["missing"]] and selected["displaced"] == [ids["sign"]]
    assert all(len(t["viewpoints"]) == 1 and len(t["viewpoints"][0]["camera"]) == 3 for t in topics)
    # the camera is in the design model's coordinates, near the designed place
    missing = next(t for t in topics if t["labels"][0] == "missing")  # on the wall y = 0, seen from the room
    toward = np.array([1.5 - 1.0, 2.0 - 0.1])  # the nearest capture camera stands at (1.5, 2.0)
    x, y = np.array([1.0, 0.1]) + 2.5 * toward / np.linalg.norm(toward)
    eye = design_from_building((x, y, 0.6 + 0.5))
    assert np.asarray(missing["viewpoints"][0]["camera"]) == pytest.approx(eye, abs=0.05)
    rows = list(csv.DictReader((out / "design_check.csv").open()))
    assert len(rows) == len(doc["elements"]) + len(doc["assets"])
    assert (out / "design_plan_L0.png").stat().st_size > 1000


def test_the_bcf_opens_in_ifcopenshells_bcf_reader(checked):
    bcfxml = pytest.importorskip("bcf.v3.bcfxml")
    ids, _, _, out = checked
    opened = bcfxml.BcfXml.load(out / "design_check.bcf")
    assert opened.version.version_id == "3.0" and len(opened.topics) == 4
    for topic in opened.topics.values():
        (viewpoint,) = topic.viewpoints.values()
        info = viewpoint.visualization_info
        assert info.components.selection.component[0].ifc_guid and info.perspective_camera is not None
        assert topic.topic.labels.label[0] in ("displaced", "other_type", "missing", "not_in_design")
    selected = {t.topic.labels.label[0]: list(t.viewpoints.values())[0].visualization_info.components.selection
                .component[0].ifc_guid for t in opened.topics.values()}
    assert selected["missing"] == ids["missing"] and selected["other_type"] == ids["alarm"]


def test_too_few_pairs_is_said_not_guessed(hand_scan, tmp_path):
    scan, result = hand_scan
    write_design(tmp_path / "few.ifc", few=True)
    summary = run_design_check(scan, result, tmp_path / "few.ifc", out_dir=tmp_path / "out")
    doc = json.loads((tmp_path / "out" / "design_check.json").read_text())
    assert summary["alignment"] == "untrusted" and doc["alignment"]["reasons"]
    assert {e["status"] for e in doc["elements"]} == {"not_checked"} and doc["assets"] == []
    assert not (tmp_path / "out" / "design_check.bcf").exists()


def test_building_frame_is_taken_as_given(hand_scan, tmp_path):
    from splatscan.register.exports.ifc import write_ifc
    from splatscan.register.model import read_register

    scan, result = hand_scan
    write_ifc(read_register(result), tmp_path / "own.ifc")
    run_design_check(scan, result, tmp_path / "own.ifc", DesignParams(frame="building"), out_dir=tmp_path / "out")
    doc = json.loads((tmp_path / "out" / "design_check.json").read_text())
    assert doc["alignment"]["status"] == "given"
    assert {e["status"] for e in doc["elements"]} == {"installed"} and doc["assets"] == []
