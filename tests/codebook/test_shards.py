"""The sharded codebook (docs/shards.md): the layout, the partial codebooks, the merge against
the unsharded run, its independence of the order the shards finish in, and its errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from splatscan.codebook import shard_merge, shards
from splatscan.codebook.build import CodebookParams, run_codebook
from splatscan.errors import FormatError, InputError
from splatscan.scene import ScanDir
from tests.codebook.scenes import Box, default_cameras, look_camera, make_scene, write_scan

N_VIEWS = 8


@pytest.fixture(scope="module")
def scan_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("shards") / "scan"
    write_scan(root, make_scene(), default_cameras(N_VIEWS), test_views=["v00", "v03", "v07"])
    return root


@pytest.fixture(autouse=True)
def _two_processes(monkeypatch):
    monkeypatch.setenv(shard_merge.PROCESSES_ENV, "2")
    monkeypatch.delenv(shards.MEMORY_ENV, raising=False)


def _run(scan_root, out, **fields) -> dict:
    run_codebook(scan_root, out, CodebookParams(**fields), detection_views=ScanDir(scan_root).detection_views())
    doc = json.loads((out / "codebook.json").read_text())
    sets = dict(np.load(out / "object_gaussians.npz"))
    masks = {p.name: json.loads(p.read_text()) for p in sorted((out / "masks").glob("*.json"))}
    return {"doc": doc, "sets": sets, "masks": masks, "detections": json.loads((out / "detections.json").read_text()),
            "out": out}


@pytest.fixture(scope="module")
def unsharded(scan_root, tmp_path_factory):
    return _run(scan_root, tmp_path_factory.mktemp("shards") / "k1")


def _objects(result):
    return [{k: o[k] for k in ("id", "label", "n_masks", "n_gaussians", "center")} for o in result["doc"]["objects"]]


def test_layout_follows_the_trajectory_in_runs_of_equal_work(scan_root):
    scan = ScanDir(scan_root)
    layout = shards.plan_shards(scan, 3)
    views = scan.view_names
    assert [v for core in layout.core for v in core] == views  # every view owned once, in order
    assert layout.views == layout.core and layout.to_dict()["shared_views"] == 0  # no margin by default
    sizes = [sum(scan.mask_path(v).stat().st_size for v in core) for core in layout.core]
    assert max(sizes) < 2 * min(sizes)
    shared = shards.plan_shards(scan, 3, margin_stations=1)
    for k in range(3):
        lo, hi = views.index(shared.core[k][0]), views.index(shared.core[k][-1])
        assert list(shared.views[k]) == views[max(0, lo - 1):hi + 2]  # one station (one view here) each side
    doc = shared.to_dict()
    assert doc["k"] == 3 and doc["shared_views"] == 4 and sum(doc["owned_views_per_shard"]) == N_VIEWS
    with pytest.raises(InputError, match="only 8 camera positions"):
        shards.plan_shards(scan, 9)


def test_auto_shards_from_the_view_count_and_the_worker_memory():
    assert shards.resolve_k("auto", 100) == 1
    assert shards.resolve_k("auto", 2232) == 4
    assert shards.resolve_k("auto", 2232, max_memory_gib=1.0) == 4  # 2232 x 0.7 MiB over 0.4 GiB of room
    assert shards.resolve_k("auto", 2232, max_memory_gib=0.8) == 8
    assert shards.resolve_k(3, 10) == 3
    with pytest.raises(InputError, match="leaves no room"):
        shards.resolve_k("auto", 100, max_memory_gib=0.5)
    assert shards.parse_memory("4GiB") == 4.0 and shards.parse_memory("512MiB") == 0.5
    with pytest.raises(InputError, match="MAX_WORKER_MEMORY"):
        shards.parse_memory("lots")
    for bad in ("0", "-2", "two", "1.5"):
        with pytest.raises(InputError, match="shards"):
            CodebookParams(shards=bad)
    assert CodebookParams.from_overrides(shards="auto").shards == "auto"
    assert CodebookParams.from_overrides(shards="4").shards == 4


def test_sharded_codebook_equals_the_unsharded_one(scan_root, unsharded, tmp_path):
    for k in (2, 3):
        got = _run(scan_root, tmp_path / f"k{k}", shards=k)
        assert _objects(got) == _objects(unsharded), k
        assert got["sets"].keys() == unsharded["sets"].keys()
        for key, rows in unsharded["sets"].items():
            np.testing.assert_array_equal(got["sets"][key], rows)
        assert got["masks"] == unsharded["masks"] and got["detections"] == unsharded["detections"]
        rec = got["doc"]["choices"]["shards"]
        assert got["doc"]["params"]["shards"] == k
        assert rec["k"] == k and rec["margin_stations"] == shards.MARGIN_STATIONS and rec["requested"] == k
        assert len(rec["views_per_shard"]) == k and sum(rec["owned_views_per_shard"]) == N_VIEWS
        assert [s["views"] for s in rec["per_shard"]] == rec["views_per_shard"]
        assert all(s["peak_rss_gib"] > 0 and s["cpu_s"] > 0 for s in rec["per_shard"])
        picture = tmp_path / f"k{k}" / "cleaning.png"  # drawn as an unsharded run draws it
        assert picture.read_bytes().startswith(b"\x89PNG") and (unsharded["out"] / "cleaning.png").is_file()


def test_the_merge_draws_cleaning_png_from_the_shards_cleaning_without_classifying_again(scan_root, unsharded,
                                                                                         tmp_path, monkeypatch):
    """The splat is classified once, for every shard (clean.npz keeps the isolated ones for the
    picture): at full size a second classification was a quarter of the merge."""
    from splatscan.scene import cleaning

    calls = []
    real = cleaning.classify_gaussians
    monkeypatch.setattr(cleaning, "classify_gaussians", lambda *a, **k: calls.append(1) or real(*a, **k))
    got = _run(scan_root, tmp_path / "k2", shards=2)
    assert len(calls) == 1  # clean_once's; the shards run in their own processes
    assert _objects(got) == _objects(unsharded)
    assert (tmp_path / "k2" / "cleaning.png").read_bytes().startswith(b"\x89PNG")


def test_a_shard_renders_its_depth_from_what_its_views_reach_and_records_its_share(tmp_path):
    """A wall filling the views, a door and a chair in front of it, a room behind it with a
    chair of its own, the depth left to render (each run its own copy of the scan): every shard
    reads fewer Gaussians than its views' frustums hold, never the room behind the wall, records
    its share, and the codebook is still the unsharded one."""
    boxes = [Box((-3.5, -2.2, 4.5), (3.5, 2.2, 4.6), None, 1500.0),
             Box((-1.6, -1.0, 4.4), (-0.6, 1.5, 4.5), "door", 3000.0),
             Box((-1.4, -0.8, 4.35), (-0.8, -0.2, 4.4), "window", 6000.0),
             Box((0.5, 0.2, 2.5), (1.2, 1.2, 3.2), "chair", 2000.0),
             Box((-1.0, -1.0, 7.0), (1.0, 1.0, 8.0), "chair", 1500.0)]  # behind the wall: never seen
    cams = [look_camera(f"v{k:02d}", (x, 0.0, 0.0), yaw_deg=2.0 * (k - 4), f=80.0)
            for k, x in enumerate(np.linspace(-0.6, 0.6, N_VIEWS))]
    scene = make_scene(boxes)
    runs = {}
    for k in (1, 2):
        root = tmp_path / f"scan{k}"
        write_scan(root, scene, cams, test_views=["v00", "v03", "v07"])
        shutil.rmtree(root / "depth")
        runs[k] = _run(root, tmp_path / f"k{k}", shards=k)
    assert _objects(runs[2]) == _objects(runs[1]) and runs[2]["masks"] == runs[1]["masks"]
    for key, rows in runs[1]["sets"].items():
        np.testing.assert_array_equal(runs[2]["sets"][key], rows)
    scan = ScanDir(tmp_path / "scan2")
    layout = shards.plan_shards(scan, 2)
    splat = scan.gaussians()
    for k, rec in enumerate(runs[2]["doc"]["choices"]["shards"]["per_shard"]):
        cams = [scan.cameras[v] for v in layout.views[k]]
        frustum = shards.frustum_rows(splat.means, splat.log_scales, np.arange(len(splat)), cams)
        assert 0 < rec["gaussians"] < frustum.size
        assert rec["gaussian_share"] == round(rec["gaussians"] / len(splat), 4) < frustum.size / len(splat)
    behind = np.flatnonzero(scene.owner == 4)
    assert np.isin(behind, frustum).all()  # in the frustums, and never read:
    assert all(s["gaussians"] <= len(splat) - behind.size for s in runs[2]["doc"]["choices"]["shards"]["per_shard"])


def test_the_merge_does_not_depend_on_the_order_the_shards_finish_in(scan_root, tmp_path):
    seen = []

    def reversed_runner(*args):
        out = shard_merge.pool_runner(*args)
        seen.append([s["shard"] for s in out])
        return list(reversed(sorted(out, key=lambda s: s["shard"])))

    first = _run(scan_root, tmp_path / "a", shards=3)
    with shard_merge.use_runner(reversed_runner):
        second = _run(scan_root, tmp_path / "b", shards=3)
    assert seen and sorted(seen[0]) == [0, 1, 2]
    assert _objects(first) == _objects(second) and first["masks"] == second["masks"]
    for key in first["sets"]:
        np.testing.assert_array_equal(first["sets"][key], second["sets"][key])


def test_a_shards_result_round_trips_and_a_broken_one_is_named(scan_root, tmp_path):
    summary = shards.run_shard(scan_root, tmp_path, CodebookParams(shards=2), 1, n_shards=2, backend="cpu")
    part = shards.read_partial(summary["partial"])
    layout = shards.plan_shards(ScanDir(scan_root), 2)
    assert tuple(part.views) == layout.views[1] and part.summary["shard"] == 1
    assert part.entries and {e.view for e in part.entries} == set(layout.views[1])
    assert all(e.rle is not None and e.gaussians.dtype == np.int32 for e in part.entries)
    assert summary["cpu_s"] > 0 and summary["peak_rss_gib"] > 0
    assert summary["gaussians"] == 0 == summary["gaussian_share"]  # its views' depth is supplied: none to render
    again = tmp_path / "again.npz"
    shards.write_partial(again, part.summary, tuple(part.views), part.entries)
    back = shards.read_partial(again)
    assert [(e.view, e.mask_id, e.label, e.score, e.gaussians.tolist(), e.rle) for e in back.entries] == \
        [(e.view, e.mask_id, e.label, e.score, e.gaussians.tolist(), e.rle) for e in part.entries]
    broken = tmp_path / "broken.npz"
    broken.write_bytes(again.read_bytes()[:200])
    with pytest.raises(FormatError, match="broken.npz.*not a readable shard result"):
        shards.read_partial(broken)
    with pytest.raises(InputError, match="shard 5 of a 2-shard layout"):
        shards.run_shard(scan_root, tmp_path, CodebookParams(shards=2), 5, n_shards=2, backend="cpu")
    keep = np.arange(10) % 3 > 0
    shards.write_cleaning(tmp_path / "clean.npz", keep, {"kept": 6})
    got, report = shards.read_cleaning(tmp_path / "clean.npz", 10)
    assert got.tolist() == keep.tolist() and report == {"kept": 6}
    with pytest.raises(FormatError, match="a cleaning of 10 Gaussians, the splat has 11"):
        shards.read_cleaning(tmp_path / "clean.npz", 11)
    assert shards.read_cleaning_picture(tmp_path / "clean.npz") is None  # written without isolated
    isolated = np.arange(10) % 3 == 0
    shards.write_cleaning(tmp_path / "picture.npz", keep, {"kept": 6}, isolated)
    got, iso = shards.read_cleaning_picture(tmp_path / "picture.npz")
    assert (got.tolist(), iso.tolist()) == (keep.tolist(), isolated.tolist())
    assert shards.read_cleaning(tmp_path / "picture.npz", 10)[0].tolist() == keep.tolist()


def test_shards_from_another_scan_version_are_refused(scan_root, tmp_path):
    def wrong_views(scan_root_, work_dir, params, n, views, progress):
        out = shard_merge.pool_runner(scan_root_, work_dir, params, n, views, progress)
        part = shards.read_partial(out[0]["partial"])
        shards.write_partial(Path(out[0]["partial"]), part.summary, tuple(part.views[:-1]),
                             [e for e in part.entries if e.view in part.views[:-1]])
        return out

    with shard_merge.use_runner(wrong_views), pytest.raises(InputError, match="another version of the scan"):
        run_codebook(scan_root, tmp_path / "out", CodebookParams(shards=2))


def test_gaga_is_not_sharded(scan_root, tmp_path):
    with pytest.raises(InputError, match="sharding applies to method 'ours'"):
        run_codebook(scan_root, tmp_path / "out", CodebookParams(method="gaga", shards=2))


def test_cli_shards_option(scan_root, tmp_path):
    from typer.testing import CliRunner

    from splatscan.cli import _load_commands
    from splatscan.cli.app import app

    _load_commands()
    res = CliRunner().invoke(app, ["codebook", str(scan_root), "--out", str(tmp_path / "cli"), "--shards", "2"])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "cli" / "codebook.json").read_text())["choices"]["shards"]["k"] == 2
