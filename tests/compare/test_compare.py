"""Re-scans: synthetic re-scans with ground truth, the 7-DoF registration, asset
matching and change classes, the evaluation, and the bad inputs (docs/rescans.md). Tiny scans."""

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from splatscan.compare.match import Asset, match_assets
from splatscan.compare.params import CompareParams
from splatscan.compare.run import read_changes, run_comparison
from splatscan.errors import InputError
from splatscan.synthetic.rescan import parse_changes, plan_rescan

FAST = CompareParams(ransac_trials=1, ransac_iterations=20000)  # identical clouds, or a refusal either way


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """A tiny corridor, a re-scan of it with one change of each kind, the codebook on both."""
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.scene import ScanDir
    from splatscan.synthetic.generate import generate_scan

    root = tmp_path_factory.mktemp("rescan")
    base, new = root / "base", root / "new"
    generate_scan(base, preset="corridor", size="tiny", seed=0, contact_sheet=False)
    plan = plan_rescan(base, parse_changes("moved=1,removed=1,added=1,swapped=1"), seed=7)
    generate_scan(new, preset="corridor", size="tiny", seed=7, contact_sheet=False, rescan=plan)
    for scan in (base, new):
        run_codebook(scan, Path(f"{scan}-out"), CodebookParams(), detection_views=ScanDir(scan).detection_views())
    return base, Path(f"{base}-out"), new, Path(f"{new}-out"), plan


def test_parse_changes_refuses_bad_text():
    assert parse_changes("moved=2, added=1") == {"moved": 2, "moved_room": 0, "removed": 0, "added": 1, "swapped": 0}
    for bad in ("moved", "moved=x", "flipped=1", "moved=-1"):
        with pytest.raises(InputError):
            parse_changes(bad)


def test_rescan_ground_truth(pair):
    base, _, new, _, plan = pair
    gt = json.loads((new / "gt" / "changes.json").read_text())
    base_objs = {o["id"]: o for o in json.loads((base / "gt" / "objects.json").read_text())}
    new_objs = {o["id"]: o for o in json.loads((new / "gt" / "objects.json").read_text())}
    kinds = {k: [r for r in gt["changes"] if r["class"] == k] for k in ("moved", "removed", "added", "swapped",
                                                                          "unchanged")}
    assert all(len(kinds[k]) >= 1 for k in ("moved", "removed", "added", "swapped"))
    # every base object once (unchanged, moved, removed, swapped), every new object once
    assert sorted(r["base_id"] for r in gt["changes"] if r["base_id"] is not None) == sorted(base_objs)
    assert sorted(r["new_id"] for r in gt["changes"] if r["new_id"] is not None) == sorted(new_objs)
    for r in kinds["unchanged"] + kinds["moved"]:  # the base's ids carried over
        assert r["base_id"] == r["new_id"] and new_objs[r["new_id"]]["label"] == base_objs[r["base_id"]]["label"]
    for r in kinds["moved"]:
        d = np.asarray(new_objs[r["new_id"]]["obox_base_frame"]["center"]) - base_objs[r["base_id"]]["obox"]["center"]
        assert np.allclose(d, r["displacement_m"], atol=1e-4) and np.linalg.norm(d) >= 0.6
    for r in kinds["added"] + kinds["swapped"]:
        assert r["new_id"] > max(base_objs)
    for r in kinds["swapped"]:
        assert r["label"] != r["base_label"] == base_objs[r["base_id"]]["label"]
    # the new frame: a similarity with scale in [0.8, 1.25] that the Gaussians really are in
    t = gt["transform"]
    assert 0.8 <= t["new_from_base"]["s"] <= 1.25 and abs(t["s"] * t["new_from_base"]["s"] - 1) < 1e-9
    from splatscan.scene import ScanDir

    g = ScanDir(new).gaussians()
    g_obj = np.load(new / "gt" / "gaussian_objects.npy")
    R, tt, s = np.asarray(t["R"]), np.asarray(t["t"]), t["s"]
    oid = kinds["unchanged"][0]["new_id"]
    pts = g.means[g_obj == oid].astype(np.float64) @ (s * R).T + tt  # back in the base frame
    box = base_objs[oid]["obox"]
    assert np.all(np.abs(pts.mean(axis=0) - box["center"]) < np.asarray(box["size"]).max())
    meta = json.loads((new / "scan.json").read_text())["synthetic"]
    assert meta["rescan_of"]["name"] == "synthetic-corridor-tiny-s0" and gt["trajectory"]["direction"] == "reversed"


def test_compare_recovers_the_similarity_and_writes_changes(pair, tmp_path):
    base, bres, new, nres, plan = pair
    out = tmp_path / "cmp"
    run_comparison(base, bres, new, nres, out, CompareParams())
    doc = read_changes(out)
    gt = json.loads((new / "gt" / "changes.json").read_text())["transform"]
    R, Rg = np.asarray(doc["transform"]["R"]), np.asarray(gt["R"])
    angle = np.degrees(np.arccos(np.clip((np.trace(R @ Rg.T) - 1) / 2, -1, 1)))
    assert angle < 0.1 and abs(doc["transform"]["s"] / gt["s"] - 1) < 1e-3
    assert doc["transform"]["fitness"] > 0.9
    for r in doc["changes"]:
        assert r["class"] in ("unchanged", "moved", "removed", "added", "relabelled", "unverified")
        assert isinstance(r["asset_id"], int)
        if r["base_id"] is not None:
            assert r["asset_id"] == r["base_id"]  # the base's id carried forward
    assert (out / "changes_floorplan.png").is_file() and (out / "changes.csv").is_file()
    # codebook.json stays as written
    assert json.loads((nres / "codebook.json").read_text())["format"] == "splatscan-codebook/1"
    # the evaluation: registration errors and per-class figures
    from splatscan.evaluate.changes import run_change_evaluation

    m = run_change_evaluation(new, out)
    assert m["registration"]["translation_error_m"] < 0.02 and m["registration"]["rotation_error_deg"] < 0.1
    assert set(m["changes"]) == {"moved", "removed", "added", "relabelled", "unchanged_as_moved", "moved_by_kind",
                                 "half_swaps_set_aside", "unverified", "missed"}
    found = sum(round((m["changes"][c]["recall"] or 0) * m["changes"][c]["support"])
                for c in ("moved", "removed", "added", "relabelled"))
    support = sum(m["changes"][c]["support"] for c in ("moved", "removed", "added", "relabelled"))
    assert len(m["changes"]["missed"]) == support - found  # each missed change, with the detector's masks
    for miss in m["changes"]["missed"]:
        side = "new_detector" if miss["new_id"] is not None else "base_detector"
        assert miss[side]["views_with_object"] >= miss[side]["masks_over_it"] >= 0
    assert all(m["changes"][c]["support"] >= 1 for c in ("moved", "removed", "added", "relabelled"))
    assert json.loads((out / "metrics.json").read_text())["format"] == "splatscan-change-metrics/1"


def test_a_scan_compared_with_itself_is_the_identity_with_no_change(pair, tmp_path):
    base, bres = pair[0], pair[1]
    out = tmp_path / "self"
    run_comparison(base, bres, base, bres, out, FAST)
    doc = read_changes(out)
    t = doc["transform"]
    assert np.allclose(t["R"], np.eye(3), atol=1e-5) and np.allclose(t["t"], 0, atol=1e-4)
    assert abs(t["s"] - 1) < 1e-5
    assert doc["summary"] == {"unchanged": len(json.loads((bres / "codebook.json").read_text())["objects"]),
                              "moved": 0, "removed": 0, "added": 0, "relabelled": 0, "unverified": 0,
                              "fragments": 0}
    assert all(r["distance_m"] == 0 for r in doc["changes"])


def test_a_base_without_result_is_refused(pair, tmp_path):
    base, _, new, nres, _ = pair
    with pytest.raises(InputError, match="has no result"):
        run_comparison(base, tmp_path / "missing", new, nres, tmp_path / "out", FAST)
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no codebook.json"):
        run_comparison(base, tmp_path / "empty", new, nres, tmp_path / "out", FAST)


def test_different_class_lists_compare_the_shared_classes(pair, tmp_path):
    """The re-scan's class list without 'lamp' and with 'bench': lamps are listed, not compared."""
    base, bres = pair[0], pair[1]
    other = tmp_path / "other"
    other.mkdir()
    for p in base.iterdir():
        if p.name != "scan.json":
            os.symlink(p, other / p.name)
    doc = json.loads((base / "scan.json").read_text())
    doc["classes"] = [c for c in doc["classes"] if c != "lamp"] + ["bench"]
    (other / "scan.json").write_text(json.dumps(doc))
    out = tmp_path / "cmp"
    run_comparison(base, bres, other, bres, out, FAST)
    got = read_changes(out)
    assert got["classes"]["base_only"] == ["lamp"] and got["classes"]["new_only"] == ["bench"]
    assert "lamp" not in got["classes"]["compared"]
    lamps = [o["id"] for o in json.loads((bres / "codebook.json").read_text())["objects"] if o["label"] == "lamp"]
    assert sorted(i["id"] for i in got["ignored"] if i["side"] == "base") == sorted(lamps)
    assert all(r["label"] != "lamp" for r in got["changes"])
    assert got["summary"]["unchanged"] == len(got["changes"])


def test_two_different_buildings_are_refused(pair, tmp_path):
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.synthetic.generate import generate_scan

    base, bres = pair[0], pair[1]
    office = tmp_path / "office"
    generate_scan(office, preset="office", size="tiny", seed=3, contact_sheet=False)
    shutil.copytree(bres, tmp_path / "office-out")  # any result: the registration refuses first
    with pytest.raises(InputError, match="do not overlap"):
        run_comparison(base, bres, office, tmp_path / "office-out", tmp_path / "out", FAST)
    del run_codebook, CodebookParams


def _asset(i, label, c, size=(0.2, 0.2, 0.5)):
    c = np.asarray(c, float)
    return Asset(i, label, c, c - np.asarray(size) / 2, c + np.asarray(size) / 2, 5, 1.0)


def test_matching_classes_and_thresholds():
    base = [_asset(1, "door", (0, 0, 1)), _asset(2, "door", (5, 0, 1)), _asset(3, "fire alarm", (2, 0, 1.4)),
            _asset(4, "television", (8, 0, 1.6)), _asset(5, "lamp", (0, 3, 2.7))]
    new = [_asset(11, "door", (0.1, 0, 1)), _asset(12, "door", (6.0, 0, 1)),
           _asset(14, "fire extinguisher", (8, 0, 0.6)), _asset(15, "exit sign", (3, 3, 2.5))]
    recs = {(r["base_id"], r["new_id"]): r for r in match_assets(base, new, CompareParams())}
    assert recs[(1, 11)]["class"] == "unchanged"
    assert recs[(2, 12)]["class"] == "moved" and np.allclose(recs[(2, 12)]["displacement_m"], [1, 0, 0])
    assert recs[(3, None)]["class"] == "removed" and recs[(5, None)]["class"] == "removed"
    assert recs[(4, 14)]["class"] == "relabelled" and recs[(None, 15)]["class"] == "added"
    # thresholds are parameters: a larger move threshold makes the 1 m move "unchanged"
    recs = {(r["base_id"], r["new_id"]): r for r in match_assets(base, new, CompareParams(moved_min_m=1.5))}
    assert recs[(2, 12)]["class"] == "unchanged"
    recs = {(r["base_id"], r["new_id"]): r for r in match_assets(base, new, CompareParams(max_match_distance=0.5))}
    assert recs[(2, None)]["class"] == "removed" and recs[(None, 12)]["class"] == "added"


def test_a_rescans_exports_carry_the_baselines_ids(pair, tmp_path):
    """IFC / COBie of the re-scan: a matched asset has the baseline's GlobalId and its stable id
    as tag; an added one a GlobalId of its own; the per-asset PLYs keep the codebook ids."""
    import csv

    from splatscan.compare.exports import export
    from splatscan.register.model import read_register
    from splatscan.register.run import run_register

    base, bres0, new, nres0, _ = pair
    bres, nres = tmp_path / "base-out", tmp_path / "new-out"
    shutil.copytree(bres0, bres)
    shutil.copytree(nres0, nres)
    run_register(base, bres)
    run_register(new, nres)
    base_gid = {a.id: a.global_id for a in read_register(bres).assets}
    own_gid = {a.id: a.global_id for a in read_register(nres).assets}
    # which assets a comparison matches depends on the codebooks (tiny captures see different
    # parts of the corridor): the changes.json here pairs them on purpose, the last one added
    from splatscan.compare.run import CHANGES_FORMAT

    nids, bids = sorted(own_gid), sorted(base_gid, reverse=True)
    recs = [{"class": "moved" if k % 2 else "unchanged", "base_id": b, "new_id": n, "asset_id": b, "label": "x"}
            for k, (n, b) in enumerate(zip(nids[:-1], bids, strict=False))]
    recs.append({"class": "added", "base_id": None, "new_id": nids[-1], "asset_id": max(bids) + 1, "label": "x"})
    (nres / "comparisons" / "c1").mkdir(parents=True)
    (nres / "comparisons" / "c1" / "changes.json").write_text(json.dumps({
        "format": CHANGES_FORMAT, "transform": {}, "changes": recs,
        "base": {"scan": str(base), "name": json.loads((base / "scan.json").read_text())["name"], "result": str(bres)},
        "new": {"scan": str(new), "name": "new", "result": str(nres)}}))
    matched = {r["new_id"]: r for r in recs if r["base_id"] is not None}
    added = {r["new_id"]: r for r in recs if r["base_id"] is None}
    assert matched and added
    # the default comparison is the newest RESULT/comparisons/*/
    paths = export("cobie-csv", new, nres, tmp_path / "cobie")
    rows = list(csv.DictReader(open(next(p for p in paths if p.name.startswith("Component")))))
    by_gid = {row["ExtIdentifier"]: row for row in rows}
    for _nid, r in matched.items():
        row = by_gid[base_gid[r["base_id"]]]
        assert row["TagNumber"] == str(r["asset_id"]) == str(r["base_id"])
    for nid, r in added.items():
        assert own_gid[nid] in by_gid and by_gid[own_gid[nid]]["TagNumber"] == str(r["asset_id"])
    assert len({row["ExtIdentifier"] for row in rows}) == len(rows)
    import ifcopenshell

    f = ifcopenshell.open(str(export("ifc", new, nres, tmp_path / "new.ifc")[0]))
    gids = {e.GlobalId for e in f.by_type("IfcElement")}
    assert {base_gid[r["base_id"]] for r in matched.values()} <= gids
    # without the comparison the re-scan's own ids
    shutil.rmtree(nres / "comparisons")
    rows = list(csv.DictReader(open(next(p for p in export("cobie-csv", new, nres, tmp_path / "plain")
                                         if p.name.startswith("Component")))))
    assert {row["ExtIdentifier"] for row in rows} == set(own_gid.values())


def test_the_cli_compares_and_lists_the_claims(pair, tmp_path):
    import subprocess
    import sys

    base, bres, new, nres, _ = pair
    env = {**os.environ, "COLUMNS": "400"}
    res = subprocess.run([sys.executable, "-m", "splatscan", "compare", str(base), str(bres), str(new), str(nres),
                          "--out", str(tmp_path / "cmp"), "--set", "ransac_trials=2"],
                         capture_output=True, text=True, timeout=600, env=env)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out
    assert "distinct pose(s) scored" in out and "changes.json" in out
    doc = read_changes(tmp_path / "cmp")
    assert doc["params"]["ransac_trials"] == 2
    for r in doc["changes"]:
        if r["class"] == "unverified":
            assert f"unverified ({r['claim']})" in out
    res = subprocess.run([sys.executable, "-m", "splatscan", "compare", str(base), str(bres), str(new), str(nres),
                          "--out", str(tmp_path / "bad"), "--set", "max_move_distanse=3"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode != 0 and "unknown comparison parameter" in res.stdout + res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    # the report's changes section names each change by its stable id
    from splatscan.report.html import build_report

    html = build_report(new, nres, tmp_path / "report.html", comparison=tmp_path / "cmp").read_text()
    assert f"Changes since {doc['base']['name']}" in html and "id=changes-floorplan" in html
    for r in doc["changes"]:
        if r["class"] != "unchanged":
            assert f"<tr><td class=n>{r['asset_id']}</td><td>{r['class']}" in html
