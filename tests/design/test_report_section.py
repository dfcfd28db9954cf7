"""The report's design section on the hand-written design: the alignment, the counts per status,
one row per deviation with its element's GlobalId (never a row for an installed element), the
asset the design does not show, and the check's floor plan; nothing without a check."""

from __future__ import annotations

from splatscan.design.run import run_design_check
from splatscan.report.design_section import design_section
from tests.design.conftest import make_hand_scan
from tests.design.test_hand_design import write_design


def test_the_report_shows_every_deviation_with_its_global_id(tmp_path):
    scan, result = make_hand_scan(tmp_path / "scan")
    ids = write_design(tmp_path / "design.ifc")
    assert design_section(result, result / "design") == ""
    run_design_check(scan, result, tmp_path / "design.ifc")
    html = design_section(result, result / "design")
    assert "Design against as built" in html and "alignment trusted" in html
    deviations = html.split("<tr class=deviation>")[1:]
    assert any(ids["missing"] in row and "missing" in row for row in deviations)
    assert any(ids["sign"] in row and "displaced" in row and "2.0" in row for row in deviations)
    assert any("not in design" in row and "asset 7" in row for row in deviations)
    assert not any(ids["door_a"] in row for row in deviations)  # installed: no deviation
    assert html.count("<figure><img src='data:image/png;base64,") >= 1  # the plan of storey L0
