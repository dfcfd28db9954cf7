import re

import fabricate

from splatscan.report import build_report, metrics_summary


def test_report_has_counts_plan_thumbnails_and_views(tmp_path):
    scan = fabricate.make_scan(tmp_path / "scan")
    fabricate.make_result(scan, tmp_path / "out")
    metrics = {"association": {"pooled": {"miou": 0.5, "f1": 0.25}}, "detection": {"map50": 0.75}}
    page = build_report(scan.root, tmp_path / "out", tmp_path / "report.html", metrics=metrics).read_text()
    # per-class counts: one of each fabricated class, total 3
    for c in fabricate.CLASSES:
        assert re.search(rf"{c}</td><td class=n>1</td>", page), c
    assert "<th class=n>3</th>" in page
    assert page.count("class=thumb") == 3                       # a thumbnail per asset
    assert page.count("data:image/png;base64") == 1             # the floor plan
    assert page.count("<figure>") == 4                          # the four views with boxes
    assert "association miou</td><td class=n>0.500" in page and "detection mAP@50</td><td class=n>0.750" in page


def test_metrics_summary_falls_back_to_top_level_numbers():
    assert metrics_summary({"x": 1, "y": "s", "z": True}) == [("x", 1.0)]
