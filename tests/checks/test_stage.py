"""The checks stage end to end on a tiny synthetic corridor with planted violations: synth
--violations, codebook, register, `splatscan check`, the evaluation's checks metrics; and the
refusals (no register, bad --violations)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from splatscan.errors import InputError

VIOLATIONS = "mounting=1,travel=1,sign=1,obstruction=1"


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.register.run import run_register
    from splatscan.synthetic.generate import generate_scan

    root = tmp_path_factory.mktemp("checks")
    scan, out = root / "scan", root / "out"
    summary = generate_scan(scan, "corridor", "tiny", seed=1, contact_sheet=False, violations=VIOLATIONS)
    run_codebook(scan, out, CodebookParams())
    run_register(scan, out)
    return scan, out, summary


def test_planted_violations_are_in_the_ground_truth(planted):
    scan, _, summary = planted
    gt = json.loads((scan / "gt" / "violations.json").read_text())
    assert gt["format"] == "splatscan-violations/1" and gt["requested"] == {
        "mounting": 1, "travel": 1, "sign": 1, "obstruction": 1}
    kinds = [p["kind"] for p in gt["planted"]]
    assert sorted(kinds) == ["mounting", "obstruction", "sign", "travel"], gt["planted"]
    rules = {r["rule"]: r for r in gt["rules"]}
    for p in gt["planted"]:
        viol = rules[p["rule"]]["violations"]
        assert any(v["planted"] for v in viol), p
    travel = [v for v in rules["extinguisher-travel-distance"]["violations"] if v["planted"]]
    assert travel[0]["area_m2"] >= 2 and travel[0]["polygons"]
    assert json.loads((scan / "scan.json").read_text())["synthetic"]["violations"] == gt["requested"]
    assert summary["violations"] == gt["requested"]


def test_check_cli_writes_checks_json_and_the_evaluation_scores_it(planted, tmp_path):
    import splatscan.cli
    from splatscan.cli.app import app
    from splatscan.evaluate.run import run_evaluation

    splatscan.cli._load_commands()
    scan, out, _ = planted
    res = CliRunner().invoke(app, ["check", str(scan), str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "checks.json").read_text())
    assert doc["format"] == "splatscan-checks/1"
    ids = [r["id"] for r in doc["rules"]]
    assert ids == ["extinguisher-travel-distance", "extinguisher-mounting-height", "extinguisher-obstruction",
                   "exit-sign-at-door", "exit-sign-visible"]
    for r in doc["rules"]:
        assert r["status"] in ("pass", "fail", "cannot_decide")
        assert r["source"]["standard"] and set(r["counts"]) == {"pass", "fail", "cannot_decide"}
        for it in r["items"]:
            assert {"status", "assets", "rooms", "measured", "reason", "evidence"} <= set(it)
            for crop in it["evidence"]:
                assert (out / crop).is_file()
    travel = doc["rules"][0]
    st = travel["storeys"][0]
    assert st["walkable_m2"] > 10 and 0 <= st["uncovered_share"] <= 1 and (out / st["heatmap"]).is_file()
    assert (out / doc["floorplan"]).is_file()
    mounting = doc["rules"][1]
    for it in mounting["items"]:
        if it["status"] != "cannot_decide" or "shape" not in it["reason"]:
            assert it["measured"]["top_uncertainty_m"] > 0
    metrics = run_evaluation(scan, out, plot=False)
    c = metrics["checks"]
    assert {"precision", "recall", "cannot_decide", "per_rule", "planted"} <= set(c)
    assert set(c["per_rule"]) == set(ids)
    assert json.loads((out / "metrics.json").read_text())["checks"]["per_rule"]
    # --out elsewhere, and a user rule file
    other = tmp_path / "elsewhere"
    res = CliRunner().invoke(app, ["check", str(scan), str(out), "--out", str(other), "--rules", "nfpa10"])
    assert res.exit_code == 0, res.output
    assert [r["id"] for r in json.loads((other / "checks.json").read_text())["rules"]] == ids[:3]


def test_a_broken_rule_file_fails_the_cli_naming_the_field(planted, tmp_path, monkeypatch, capsys):
    from splatscan.cli import main

    scan, out, _ = planted
    bad = tmp_path / "bad.yaml"
    bad.write_text("rules:\n  - id: x\n    check: obstruction\n    source: {standard: a, clause: b}\n"
                   "    applies_to: [door]\n    severity: minor\n    params:\n"
                   "      clear_depth: {value: 3, unit: ft}\n      clear_height: {value: 2, unit: m}\n"
                   "      tolerance: {value: 0.05, unit: m}\n")
    monkeypatch.setattr("sys.argv", ["splatscan", "check", str(scan), str(out), "--rules", str(bad),
                                      "--out", str(tmp_path / "o")])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "rules[0] (x).params.clear_depth.unit" in err and "unit 'ft' is wrong" in err


def test_a_new_check_kind_runs_through_the_checks_stage_and_validates(planted, tmp_path):
    """A check kind declared outside the package (tests/checks/test_kinds.py's toy), a rule file
    using it, `splatscan check --rules` running it: checks.json holds its items and passes the
    checks schema."""
    import splatscan.cli
    from splatscan.checks import kinds as K
    from splatscan.cli.app import app
    from splatscan.schemas import validate
    from tests.checks.test_kinds import TOY, TOY_RULES, toy_max_top

    splatscan.cli._load_commands()
    scan, out, _ = planted
    rules = tmp_path / "toy.yaml"
    rules.write_text(TOY_RULES.replace("applies_to: [fire alarm]", "applies_to: [fire extinguisher]")
                     .replace("value: 2.0, unit: m, original: 200 cm", "value: 1.5, unit: m, original: 150 cm"))
    K.check_kind(TOY, max_top="length", exempt="ids")(toy_max_top)
    try:
        res = CliRunner().invoke(app, ["check", str(scan), str(out), "--out", str(tmp_path / "o"), "--rules",
                                       str(rules)])
    finally:
        K.unregister(TOY)
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "o" / "checks.json").read_text())
    validate(doc, "checks")
    (rule,) = doc["rules"]
    assert rule["check"] == TOY and rule["items"] and rule["params"]["max_top"]["value"] == 1.5
    for it in rule["items"]:  # the toy's verdicts, as its function gives them
        assert it["status"] == ("fail" if it["measured"]["top_m"] > 1.5 else "pass"), it
    assert any(it["status"] == "fail" for it in rule["items"])  # the raised one's top is at 1.85 m


def test_without_a_register_the_checks_name_the_register_stage(planted, tmp_path):
    import shutil

    from splatscan.checks.run import run_checks

    scan, out, _ = planted
    bare = tmp_path / "bare"
    shutil.copytree(out, bare, ignore=shutil.ignore_patterns("register", "checks*"))
    with pytest.raises(InputError, match="splatscan register"):
        run_checks(scan, bare)


def test_violations_option_is_validated():
    from splatscan.synthetic.violations import parse_violations, plant

    assert parse_violations("mounting=2, sign=0") == {"mounting": 2}
    assert parse_violations(None) == {} and parse_violations("") == {}
    for bad in ("mounting", "fire=1", "sign=x", "sign=-1"):
        with pytest.raises(InputError):
            parse_violations(bad)
    with pytest.raises(InputError, match="corridor preset"):
        plant("office", "tiny", 0, {"travel": 1})


def test_the_checks_stage_is_declared_between_register_and_evaluation():
    from splatscan import pipeline, stages

    names = list(stages.STAGES)
    assert names.index("register") < names.index("checks") < names.index("evaluation")
    spec = stages.spec("checks")
    assert spec.inputs == ("scan", "results") and spec.publish == "checks" and spec.queue == "checks"
    params = pipeline.make_params("checks", {"rules": ["nfpa10"], "min_confidence": 0.3})
    assert params.rules == ("nfpa10",) and params.to_dict()["rules"] == ["nfpa10"]
    assert pipeline.params_problems({"checks": {"cell_m": 5.0}})
