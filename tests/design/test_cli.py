"""``splatscan design-check`` from the command line."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from splatscan.cli import _load_commands
from splatscan.cli.app import app
from splatscan.errors import FormatError
from tests.design.test_hand_design import write_design


def test_design_check_command(hand_scan, tmp_path):
    _load_commands()
    scan, result = hand_scan
    write_design(tmp_path / "d.ifc")
    res = CliRunner().invoke(app, ["design-check", str(scan), str(result), "--design", str(tmp_path / "d.ifc"),
                                   "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    assert "missing" in res.output and "design_check.bcf" in res.output
    assert json.loads((tmp_path / "out" / "design_check.json").read_text())["summary"]["missing"] == 1


def test_a_broken_map_is_refused_naming_file_and_field(hand_scan, tmp_path):
    _load_commands()
    scan, result = hand_scan
    write_design(tmp_path / "d.ifc")
    (tmp_path / "m.yaml").write_text("rules:\n  - {ifc_class: IfcDoor, class: sofa}\n")
    res = CliRunner().invoke(app, ["design-check", str(scan), str(result), "--design", str(tmp_path / "d.ifc"),
                                   "--map", str(tmp_path / "m.yaml")])
    assert isinstance(res.exception, FormatError)
    assert "m.yaml" in str(res.exception) and "rules[0].class" in str(res.exception)
