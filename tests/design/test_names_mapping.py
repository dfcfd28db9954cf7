"""Names as BIM tools write them, the default table and ``--map`` files."""

from __future__ import annotations

import json

import pytest

from splatscan.design.mapping import check_rule_classes, default_rules, load_rules, resolve
from splatscan.design.names import name_key, name_keys
from splatscan.errors import FormatError


@pytest.mark.parametrize("name", ["Fire extinguisher", "FIRE_EXTINGUISHER", "FireExtinguisher", "fire-extinguisher",
                                  "FIREEXTINGUISHER", " fire  extinguisher "])
def test_name_variants_share_a_key(name):
    assert name_key(name) == "fireextinguisher"


def test_revit_names_give_their_family_without_the_instance_number():
    assert "fireextinguisher" in name_keys("Fire Extinguisher:6kg:348812")
    assert name_keys("Door 12") == ["door12", "door"]
    assert name_keys("1234") == [] and name_keys(None) == []


def _resolve(entity_chain, keys, rules=None, classes=("door", "lamp", "exit sign", "fire extinguisher")):
    return resolve(lambda e: e in entity_chain, [("element Name", k) for k in keys],
                   rules or default_rules(), set(classes))


def test_the_default_table_reads_the_register_export_back():
    assert _resolve({"IfcFireSuppressionTerminal"}, ["fireextinguisher"]).scan_class == "fire extinguisher"
    assert _resolve({"IfcLightFixture"}, ["securitylighting"]).scan_class == "exit sign"
    assert _resolve({"IfcLightFixture"}, ["pointsource"]).scan_class == "lamp"
    assert _resolve({"IfcDoor"}, []).scan_class == "door"  # by entity alone
    # a sprinkler is not an extinguisher, and no rule maps a bare IfcFireSuppressionTerminal
    assert _resolve({"IfcFireSuppressionTerminal"}, ["sprinkler"]).scan_class == "sprinkler"
    assert _resolve({"IfcFireSuppressionTerminal"}, []).scan_class is None


def test_a_class_the_scan_has_wins_over_one_it_lacks():
    tv = _resolve({"IfcAudioVisualAppliance"}, ["display"], classes=("computer monitor",))
    assert tv.scan_class == "computer monitor"
    assert _resolve({"IfcAudioVisualAppliance"}, ["display"], classes=("television",)).scan_class == "television"


def _write(tmp_path, doc, name="map.json"):
    p = tmp_path / name
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def test_map_rules_come_before_the_defaults_and_can_drop_a_class(tmp_path):
    p = _write(tmp_path, "rules:\n  - {ifc_class: IfcDoor, type: FIRE_EXIT_DOOR, class: exit sign}\n"
                         "  - {ifc_class: IfcLightFixture, class: null}\n", "map.yaml")
    rules = load_rules(p)
    assert rules[0].source == "map.yaml: rules[0]" and len(rules) > 2
    assert _resolve({"IfcDoor"}, ["fireexitdoor"], rules).scan_class == "exit sign"
    assert _resolve({"IfcLightFixture"}, [], rules).scan_class is None
    only = load_rules(_write(tmp_path, {"rules": [{"type": "Lamp", "class": "lamp"}], "defaults": False}))
    assert len(only) == 1 and _resolve({"IfcDoor"}, [], only).scan_class is None


@pytest.mark.parametrize("doc, field, words", [
    ("{not json", None, "not valid JSON"),
    ([1, 2], None, "is a list"),
    ({"rules": {}}, "rules", "a list of rules"),
    ({"rules": [{"ifc_class": "IfcDoor"}]}, "rules[0]", "has no 'class'"),
    ({"rules": [{"class": "door"}]}, "rules[0]", "neither"),
    ({"rules": [{"ifc_class": "IfcDoorway", "class": "door"}]}, "rules[0].ifc_class", "not an IFC entity"),
    ({"rules": [{"type": "door", "class": "door", "colour": "red"}]}, "rules[0]", "unknown keys"),
    ({"rules": [{"type": 3, "class": "door"}]}, "rules[0].type", "is 3"),
    ({"rules": [], "defaults": "yes"}, "defaults", "true or false"),
])
def test_a_broken_map_names_the_file_and_field(tmp_path, doc, field, words):
    with pytest.raises(FormatError) as err:
        load_rules(_write(tmp_path, doc))
    assert err.value.path.endswith("map.json") and err.value.field == field and words in str(err.value)


def test_a_map_class_the_scan_lacks_is_refused(tmp_path):
    p = _write(tmp_path, {"rules": [{"ifc_class": "IfcFurniture", "class": "sofa"}]})
    with pytest.raises(FormatError, match="'sofa' is not one of the scan's classes") as err:
        check_rule_classes(load_rules(p), ["door", "chair"], p)
    assert err.value.field == "rules[0].class"
