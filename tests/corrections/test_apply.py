"""Each kind of edit on a tiny corridor's inventory: what it changes, what it refuses, how a
revert undoes it, how edits made on one job land on another, and the corrected result directory."""

from __future__ import annotations

import numpy as np
import pytest

from splatscan.corrections import (
    AssetRedirected,
    EditRejected,
    apply_edits,
    load_base,
    materialise,
    new_edit,
    parse_add,
    parse_merge,
    parse_patch,
    parse_revert,
    parse_split,
)
from splatscan.inventory import read_inventory
from splatscan.scene import ScanDir

from .conftest import renumbered


@pytest.fixture(scope="module")
def world(tiny):
    scan_root, out = tiny
    scan = ScanDir(scan_root)
    return scan, load_base(out, means=scan.gaussians().means)


def _make(req, base, edits, scan):
    e = new_edit(req, base, edits, scan=scan, author="ana", comment="test")
    edits.append(e)
    return e


def _split_request(base, asset_id=1):
    a = next(a for a in base.assets if a.object_id == asset_id)
    s = a.best_sighting()
    x, y, w, h = s.bbox
    return parse_split(asset_id, {"view": s.view, "box": [x, y, w / 2, h]})


def _all_kinds(scan, base):
    """One edit of each kind, on assets 2..7 and 1 (split), and one add in an empty corner."""
    edits: list = []
    other = next(c for c in scan.classes if c != base.assets[1].label)
    _make(parse_patch(2, {"label": other}, classes=scan.classes)[0], base, edits, scan)
    _make(parse_patch(3, {"deleted": True})[0], base, edits, scan)
    _make(parse_merge({"asset_ids": [4, 5]}), base, edits, scan)
    _make(parse_patch(6, {"attributes": {"tag": "A-6", "condition": 3}})[0], base, edits, scan)
    _make(parse_patch(7, {"box": {"center": [1.0, 2.0, 1.0]}})[0], base, edits, scan)
    _make(_split_request(base), base, edits, scan)
    _make(parse_add({"label": "door", "view": "f0002_c2", "box": [10, 10, 30, 30]}), base, edits, scan)
    return edits, other


def test_each_kind_changes_what_it_says(world):
    scan, base = world
    edits, other = _all_kinds(scan, base)
    c = apply_edits(base, edits)
    assert not c.conflicts and len(c.applied) == 7
    assert c.get(2).label == other and c.get(2).edited
    assert c.get(3).deleted and 3 not in [a.object_id for a in c.visible()]
    with pytest.raises(AssetRedirected) as exc:
        c.get(5)
    assert exc.value.into == 4
    rows4 = np.union1d(base.groups[4], base.groups[5])
    assert np.array_equal(c.rows(4), rows4) and c.get(4).n_gaussians == len(rows4)
    means = scan.gaussians().means[rows4]
    assert np.allclose(c.get(4).bbox_min, means.min(axis=0)) and np.allclose(c.get(4).bbox_max, means.max(axis=0))
    assert c.get(6).attributes == {"tag": "A-6", "condition": 3}
    assert c.get(7).center == (1.0, 2.0, 1.0)
    size = np.subtract(c.get(7).bbox_max, c.get(7).bbox_min)
    assert np.allclose(size, np.subtract(base.assets[6].bbox_max, base.assets[6].bbox_min))
    piece = c.get(base.max_id + 1)
    assert piece.split_from == 1 and piece.n_gaussians > 0
    assert len(c.rows(1)) + len(c.rows(piece.object_id)) == len(base.groups[1])
    added = c.get(base.max_id + 2)
    assert added.added and added.label == "door" and added.n_gaussians > 0 and added.sightings
    assert {s.view for s in added.sightings} >= {"f0002_c2"}
    assert c.assets_corrected == 8  # 2, 3, 4 (5 went into it), 6, 7, 1 and its piece, the added one
    assert edits[1].before[0].deleted is False and edits[1].after[0].deleted is True
    assert edits[2].asset_ids == (4, 5) and [s.id for s in edits[2].before] == [4, 5]


def test_a_split_by_a_mask_takes_the_gaussians_on_it(world):
    from splatscan.scene.masks import encode_rle

    scan, base = world
    a = base.assets[0]
    s = a.best_sighting()
    cam = scan.cameras[s.view]
    x, y, w, h = (int(v) for v in s.bbox)
    pix = np.zeros((cam.height, cam.width), bool)
    pix[y : y + h, x : x + max(w // 2, 1)] = True
    by_mask = new_edit(parse_split(1, {"view": s.view, "mask": encode_rle(pix)}), base, [], scan=scan, author="ana")
    by_box = new_edit(
        parse_split(1, {"view": s.view, "box": [x, y, max(w // 2, 1), h]}), base, [], scan=scan, author="ana"
    )
    assert by_mask.after[-1].gaussians == by_box.after[-1].gaussians  # the same pixels either way
    assert 0 < len(by_mask.after[-1].gaussians) < len(base.groups[1])


def test_requests_that_do_not_apply_are_refused(world):
    scan, base = world
    edits: list = []
    _make(parse_patch(3, {"deleted": True})[0], base, edits, scan)
    _make(parse_merge({"asset_ids": [4, 5]}), base, edits, scan)
    label = base.assets[1].label
    for req, match in [
        (parse_patch(3, {"deleted": True})[0], "already deleted"),
        (parse_patch(2, {"label": label})[0], "already"),
        (parse_patch(4, {"deleted": False})[0], "already in the inventory"),
        (parse_merge({"asset_ids": [3, 6]}), "deleted asset"),
        (parse_revert({"edit": "e-nothing"}), "no edit"),
    ]:
        with pytest.raises(EditRejected, match=match):
            new_edit(req, base, edits, scan=scan, author="ana")
    with pytest.raises(AssetRedirected):
        new_edit(parse_patch(5, {"label": "door"})[0], base, edits, scan=scan, author="ana")
    with pytest.raises(EditRejected, match="none of"):
        new_edit(
            parse_split(1, {"view": base.assets[0].best_sighting().view, "box": [0.0, 0.0, 1.0, 1.0]}),
            base,
            edits,
            scan=scan,
            author="ana",
        )


def test_reverting_every_edit_gives_back_the_codebook(world):
    scan, base = world
    edits, _ = _all_kinds(scan, base)
    plain = apply_edits(base, [])
    for e in reversed(list(edits)):
        _make(parse_revert({"edit": e.id}), base, edits, scan)
    c = apply_edits(base, edits)
    assert not c.conflicts and c.assets_corrected == 0 and not c.redirects
    assert [a.object_id for a in c.assets] == [a.object_id for a in plain.assets]
    assert c.assets == plain.assets
    _make(parse_revert({"edit": edits[-1].id}), base, edits, scan)  # undoes the revert of the relabel of 2
    again = apply_edits(base, edits)
    assert again.get(2).edited and again.assets_corrected == 1


def test_edits_follow_the_assets_onto_another_job(world, tmp_path):
    scan, base = world
    edits, other = _all_kinds(scan, base)
    new_ids = renumbered(base.result_dir, tmp_path / "rerun")
    there = load_base(tmp_path / "rerun", means=scan.gaussians().means)
    assert there.job != base.job
    c = apply_edits(there, edits)
    assert not c.conflicts, c.conflicts
    assert c.get(new_ids[2]).label == other
    assert c.get(new_ids[3]).deleted
    kept = min(new_ids[4], new_ids[5])
    assert c.redirects == {max(new_ids[4], new_ids[5]): kept}
    assert np.array_equal(c.rows(kept), np.union1d(base.groups[4], base.groups[5]))
    assert c.get(new_ids[6]).attributes["tag"] == "A-6"
    here = apply_edits(base, edits)
    assert np.array_equal(c.rows(new_ids[1]), here.rows(1))
    assert c.anchors[edits[0].id] == {2: new_ids[2]}


def test_an_edit_that_no_longer_applies_is_a_conflict(world, tmp_path):
    scan, base = world
    edits: list = []
    _make(parse_merge({"asset_ids": [4, 5]}), base, edits, scan)
    _make(parse_patch(2, {"label": "door" if base.assets[1].label != "door" else "window"})[0], base, edits, scan)
    # the other job already holds 4 and 5 as one asset, and has no asset 2
    dst = tmp_path / "merged"
    renumbered(base.result_dir, dst)
    there = load_base(dst)
    groups = dict(there.groups)
    g4 = [k for k, v in groups.items() if np.array_equal(v, base.groups[4])][0]
    g5 = [k for k, v in groups.items() if np.array_equal(v, base.groups[5])][0]
    g2 = [k for k, v in groups.items() if np.array_equal(v, base.groups[2])][0]
    groups[g4] = np.union1d(groups[g4], groups.pop(g5))
    groups[g2] = np.zeros(0, np.int64)
    assets = tuple(a for a in there.assets if a.object_id not in (g5, g2))
    from dataclasses import replace

    there = replace(there, assets=assets, groups=groups)
    c = apply_edits(there, edits)
    reasons = {x.kind: x.reason for x in c.conflicts}
    assert reasons == {"merge": "already", "relabel": "not_found"}, c.conflicts


def test_a_corrected_result_reads_as_any_result(world, tmp_path):
    scan, base = world
    edits, other = _all_kinds(scan, base)
    summary = materialise(scan, base.result_dir, edits, tmp_path / "corrected")
    assert summary["assets_corrected"] == 8 and not summary["conflicts"]
    inv = {a.object_id: a for a in read_inventory(tmp_path / "corrected")}
    assert 3 not in inv and 5 not in inv and inv[2].label == other
    assert {s.view for s in inv[4].sightings if s.source == "mask"} == {
        s.view for a in base.assets if a.object_id in (4, 5) for s in a.sightings if s.source == "mask"
    }
    import json

    dets = json.loads((tmp_path / "corrected" / "detections.json").read_text())
    assert {d["label"] for items in dets.values() for d in items if d["object"] == 2} == {other}
    piece = base.max_id + 1
    assert inv[piece].sightings and inv[1].sightings
    from splatscan.scene.masks import ViewMasks

    for path in (tmp_path / "corrected" / "masks").rglob("*.json"):
        ids = [m.id for m in ViewMasks.read(path, unique_ids=False).masks]
        vm = ViewMasks.read(path, unique_ids=False)
        assert len(ids) == len(set(ids)) and set(ids) <= set(inv)
        assert all(m.label == other for m in vm.masks if m.id == 2)
    materialise(scan, base.result_dir, edits, tmp_path / "corrected")  # a corrected result is replaced
    with pytest.raises(Exception, match="not a corrected result"):
        materialise(scan, base.result_dir, edits, scan.root)


def test_the_register_checks_and_exports_say_how_many_assets_were_corrected(world, tmp_path):
    import json

    from splatscan.checks.run import run_checks
    from splatscan.register.exports.geojson import export_geojson
    from splatscan.register.model import read_register
    from splatscan.register.run import run_register

    scan, base = world
    edits: list = []
    _make(parse_patch(3, {"deleted": True})[0], base, edits, scan)
    _make(parse_merge({"asset_ids": [4, 5]}), base, edits, scan)
    corrected = tmp_path / "corrected"
    materialise(scan, base.result_dir, edits, corrected)
    summary = run_register(scan.root, corrected)
    assert summary["assets_corrected"] == 2 and summary["assets"] == len(base.assets) - 2
    register = read_register(corrected)
    assert register.corrections == {"n_edits": 2, "assets_corrected": 2, "conflicts": 0}
    run_checks(scan.root, corrected)
    assert json.loads((corrected / "checks.json").read_text())["summary"]["assets_corrected"] == 2
    for path in export_geojson(register, corrected, tmp_path / "geojson"):
        assert json.loads(path.read_text())["corrections"]["assets_corrected"] == 2


def test_the_register_with_the_corrections_without_a_rerun(world, tmp_path):
    import shutil

    from splatscan.corrections import correct_register
    from splatscan.register.model import read_register
    from splatscan.register.run import run_register

    scan, base = world
    result = tmp_path / "result"
    shutil.copytree(base.result_dir, result, ignore=shutil.ignore_patterns("edits.json"))
    run_register(scan.root, result)
    register = read_register(result)
    edits, other = _all_kinds(scan, base)
    c = apply_edits(base, edits)
    fixed = correct_register(register, c, base)
    ids = {a.id: a for a in fixed.assets}
    assert 3 not in ids and 5 not in ids and ids[2].label == other
    assert base.max_id + 1 in ids and base.max_id + 2 in ids  # the split-off piece and the added asset
    kept = next(a for a in register.assets if a.id == 6)  # only its attributes changed: the same place
    assert ids[6].obox == kept.obox and ids[6].room == kept.room
    moved = next(a for a in register.assets if a.id == 7)
    assert ids[7].center != moved.center and ids[7].global_id == moved.global_id
    assert fixed.corrections == {"n_edits": 7, "assets_corrected": 8, "conflicts": 0}
