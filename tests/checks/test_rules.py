"""Rule files: the built-in rule sets load; a file with an unknown key, a wrong unit, a
missing parameter (and other mistakes) is refused naming the field."""

from __future__ import annotations

import pytest
import yaml

from splatscan.checks.rules import DEFAULT_RULESETS, builtin_path, load_rules
from splatscan.errors import FormatError


def _builtin(name="nfpa10") -> dict:
    return yaml.safe_load(builtin_path(name).read_text())


def _write(tmp_path, doc) -> str:
    p = tmp_path / "rules.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(p)


def test_builtin_rule_sets_load_with_si_values_and_their_sources():
    rs = load_rules()
    ids = [r.id for r in rs.rules]
    assert ids == ["extinguisher-travel-distance", "extinguisher-mounting-height", "extinguisher-obstruction",
                   "exit-sign-at-door", "exit-sign-visible"]
    assert [f["ruleset"] for f in rs.files] == list(DEFAULT_RULESETS)
    rules = {r.id: r for r in rs.rules}
    travel = rules["extinguisher-travel-distance"]
    assert travel.params["max_travel"].unit == "m" and travel.params["max_travel"].original == "75 ft"
    assert travel.value("max_travel") == pytest.approx(22.9, abs=0.05)
    mount = rules["extinguisher-mounting-height"]
    assert mount.value("max_top_light") == pytest.approx(1.53) and mount.value("min_bottom") == pytest.approx(0.10)
    assert mount.params["light_mass_limit"].unit == "kg"
    assert rules["extinguisher-obstruction"].value("clear_depth") == pytest.approx(0.9, abs=0.02)
    assert set(rules["extinguisher-obstruction"].applies_to) == {"fire extinguisher", "fire alarm"}
    for r in rs.rules:
        assert r.source["standard"] and r.source["clause"] and r.severity in ("critical", "major", "minor")


def test_a_builtin_name_or_a_path_selects_one_rule_set():
    assert [r.id for r in load_rules(["osha-exit-signs"]).rules] == ["exit-sign-at-door", "exit-sign-visible"]
    assert len(load_rules([str(builtin_path("nfpa10"))]).rules) == 3


@pytest.mark.parametrize("edit, field, words", [
    (lambda d: d["rules"][0].update(colour="red"), "rules[0] (extinguisher-travel-distance).colour", "unknown key"),
    (lambda d: d["rules"][0]["params"]["max_travel"].update(unit="ft", value=75),
     "rules[0] (extinguisher-travel-distance).params.max_travel.unit", "unit 'ft' is wrong"),
    (lambda d: d["rules"][1]["params"].pop("min_bottom"),
     "rules[1] (extinguisher-mounting-height).params.min_bottom", "missing parameter 'min_bottom'"),
    (lambda d: d["rules"][0]["params"].update(max_walk={"value": 1, "unit": "m"}),
     "rules[0] (extinguisher-travel-distance).params.max_walk", "unknown parameter 'max_walk'"),
    (lambda d: d["rules"][0]["params"]["max_travel"].update(value=30.0),
     "rules[0] (extinguisher-travel-distance).params.max_travel.value", "does not match original 75 ft"),
    (lambda d: d["rules"][0]["params"]["max_travel"].update(original="75 furlongs"),
     "rules[0] (extinguisher-travel-distance).params.max_travel.original", "not a length in a known unit"),
    (lambda d: d["rules"][0]["params"]["max_travel"].update(extra=1),
     "rules[0] (extinguisher-travel-distance).params.max_travel.extra", "unknown key 'extra'"),
    (lambda d: d["rules"][0].pop("severity"), "rules[0] (extinguisher-travel-distance).severity", "missing 'severity'"),
    (lambda d: d["rules"][0].update(severity="fatal"), "rules[0] (extinguisher-travel-distance).severity", "fatal"),
    (lambda d: d["rules"][0].update(check="teleport"), "rules[0] (extinguisher-travel-distance).check",
     "unknown check"),
    (lambda d: d["rules"][2]["params"]["clear_depth"].update(unit="m2"),
     "rules[2] (extinguisher-obstruction).params.clear_depth.unit", "wrong for a length"),
    (lambda d: d.update(version=2), "version", "unknown key 'version'"),
])
def test_a_broken_rule_file_is_refused_naming_the_field(tmp_path, edit, field, words):
    doc = _builtin()
    edit(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(FormatError) as exc:
        load_rules([path])
    assert exc.value.field == field
    assert words in str(exc.value) and path in str(exc.value)


def test_duplicate_rule_ids_across_files_and_a_missing_file_are_refused(tmp_path):
    path = _write(tmp_path, _builtin())
    with pytest.raises(FormatError, match="also in"):
        load_rules([path, "nfpa10"])
    with pytest.raises(FormatError, match="file not found"):
        load_rules([str(tmp_path / "nope.yaml")])


def test_a_user_rule_file_with_other_limits_is_used(tmp_path):
    doc = _builtin()
    doc["rules"][0]["params"]["max_travel"] = {"value": 15.24, "unit": "m", "original": "50 ft"}
    doc["rules"][0]["id"] = "class-b-travel"
    rs = load_rules([_write(tmp_path, doc)])
    assert rs.rules[0].id == "class-b-travel" and rs.rules[0].value("max_travel") == 15.24
