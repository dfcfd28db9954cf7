"""End-to-end: run_codebook and the CLI on a tiny hand-made scene."""

import json

import numpy as np
import pytest

from splatscan.codebook.build import STEPS, CodebookParams, run_codebook
from splatscan.errors import FormatError, InputError
from splatscan.scene import MaskRecord, ScanDir, ViewMasks
from tests.codebook.scenes import default_cameras, make_scene, raycast, write_scan


@pytest.fixture(scope="module")
def scene():
    return make_scene()


@pytest.fixture(scope="module")
def scan_root(tmp_path_factory, scene):
    root = tmp_path_factory.mktemp("cb") / "scan"
    write_scan(root, scene, default_cameras(), test_views=["v00", "v02"])
    return root


@pytest.fixture(scope="module")
def ours(scan_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("cb") / "ours"
    return out, run_codebook(scan_root, out, CodebookParams(), detection_views=ScanDir(scan_root).detection_views())


def test_result_directory_matches_formats(scan_root, ours, scene):
    out, summary = ours
    cb = json.loads((out / "codebook.json").read_text())
    assert cb["format"] == "splatscan-codebook/1" and cb["method"] == "ours"
    for k in ("tau_overlap", "tau_filter1", "tau_spatial", "tau_filter2", "tau_object", "depth_window", "depth_cap"):
        assert k in cb["params"]
    assert cb["params"]["tau_overlap"] == 0.2 and cb["params"]["depth_cap"] == 0.5
    assert sorted(o["label"] for o in cb["objects"]) == ["chair", "door", "window"]
    assert {"association", "depth", "total"} <= set(cb["timings_s"])
    npz = np.load(out / "object_gaussians.npz")
    assert sorted(npz.files) == sorted(str(o["id"]) for o in cb["objects"])
    for o in cb["objects"]:
        g = npz[str(o["id"])]
        assert g.dtype == np.int64 and np.all(np.diff(g) > 0) and g.size == o["n_gaussians"]
        # nearly all of an object's Gaussians come from its box (no wall behind it)
        boxes = {"door": [1, 2], "window": [2], "chair": [3]}[o["label"]]  # the door mask covers its window
        assert np.mean(np.isin(scene.owner[g], boxes)) > 0.9, o
        # confidence: the mean mask score; the paper's aggregate c_O = ln(n_masks) x that mean beside it
        assert o["n_masks"] == 4 and o["confidence"] == pytest.approx(0.9, rel=1e-4)
        assert o["score_aggregate"] == pytest.approx(np.log(4) * 0.9, rel=1e-4)
    assert summary["n_objects"] == 3 and summary["n_masks"] == 12


def test_relabelled_masks_are_consistent_across_views(scan_root, ours):
    out, _ = ours
    scan = ScanDir(scan_root)
    ids_by_label = {}
    for v in scan.view_names:
        res = ViewMasks.read(out / "masks" / f"{v}.json", classes=scan.classes, expect_view=v)
        inp = scan.read_masks(v)
        assert len(res.masks) == len(inp.masks)
        for m in res.masks:
            ids_by_label.setdefault(m.label, set()).add(m.id)
            src = next(i for i in inp.masks if i.label == m.label)
            assert m.rle == src.rle and m.score == src.score
    assert all(len(ids) == 1 for ids in ids_by_label.values())
    assert len(set.union(*ids_by_label.values())) == 3


def test_detections_enclose_the_visible_objects(scan_root, ours, scene):
    out, _ = ours
    det = json.loads((out / "detections.json").read_text())
    assert sorted(det) == ["v00", "v02"]  # gt/test_views.txt, as ScanDir.detection_views reads it
    cams = {c.name: c for c in default_cameras()}
    for view, items in det.items():
        _, ids = raycast(scene, cams[view])
        assert sorted(d["label"] for d in items) == ["chair", "door", "window"]
        for d in items:
            boxes = {"door": [1, 2], "window": [2], "chair": [3]}[d["label"]]
            ys, xs = np.nonzero(np.isin(ids, boxes))
            gt = [xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1]
            assert np.allclose(d["bbox"], gt, atol=1.5), (d, gt)
            assert d["score"] == pytest.approx(np.log(4) * 0.9, rel=1e-4)


def test_every_ablation_and_gaga_run(scan_root, tmp_path):
    names = set()
    for step in STEPS:
        s = run_codebook(scan_root, tmp_path / step, CodebookParams(without=(step,)))
        names.add(json.loads((tmp_path / step / "codebook.json").read_text())["method"])
        assert s["n_objects"] >= 1
    assert names == {f"ours-without-{s}" for s in STEPS}
    # without the semantic constraint the window (a subset of the door region) joins the door,
    # under the paper's rule for a mask inside an object (nested_ratio keeps a whole view of a
    # part out of a container whatever the labels)
    run_codebook(scan_root, tmp_path / "semantic-paper-2b", CodebookParams(without=("semantic",), nested_ratio=0.0))
    cb = json.loads((tmp_path / "semantic-paper-2b" / "codebook.json").read_text())
    assert len(cb["objects"]) < 3
    s = run_codebook(scan_root, tmp_path / "gaga", CodebookParams(method="gaga"))
    cb = json.loads((tmp_path / "gaga" / "codebook.json").read_text())
    assert cb["method"] == "gaga" and s["n_objects"] >= 1
    assert all(o["label"] in ("door", "window", "chair") for o in cb["objects"])


def test_params_validation_and_overrides():
    p = CodebookParams.from_overrides(tau_overlap="0.25", depth_window="5", object_filter="on")
    assert p.tau_overlap == 0.25 and p.depth_window == 5 and p.object_filter == "on"
    with pytest.raises(InputError, match="unknown codebook parameter"):
        CodebookParams.from_overrides(tau_nope="1")
    with pytest.raises(InputError, match="unknown step"):
        CodebookParams(without=("nothing",))
    with pytest.raises(InputError):
        CodebookParams(method="magic")
    with pytest.raises(InputError):
        CodebookParams(depth_window=4)
    assert CodebookParams.from_overrides(depth_min_opacity="0.3").depth_min_opacity == 0.3
    with pytest.raises(InputError, match="depth_min_opacity"):
        CodebookParams(depth_min_opacity=1.5)
    assert CodebookParams(without=("semantic", "depth")).method_name == "ours-without-depth+semantic"


def test_robust_to_empty_views_unusable_masks_and_one_label_views(tmp_path, scene):
    cams = default_cameras()
    scan = write_scan(tmp_path / "scan", scene, cams, labels_override={("v01", "window"): "door",
                                                                       ("v01", "chair"): "door"})
    scan.write_masks(ViewMasks("v03", 64, 64, []))  # an empty view
    vm = scan.read_masks("v02")
    sky = np.zeros((64, 64), bool)
    sky[:2, :2] = True  # nothing there: no inlier Gaussians
    vm.masks.append(MaskRecord.from_mask(99, "chair", sky, 0.8))
    scan.write_masks(vm)
    s = run_codebook(tmp_path / "scan", tmp_path / "out", CodebookParams())
    assert s["n_masks_without_inliers"] == 1
    cb = json.loads((tmp_path / "out" / "codebook.json").read_text())
    labels = sorted(o["label"] for o in cb["objects"])
    assert labels == ["chair", "door", "window"]  # mislabelled masks out-voted, merged spatially
    assert not (tmp_path / "out" / "masks" / "v03.json").exists()
    v02 = json.loads((tmp_path / "out" / "masks" / "v02.json").read_text())
    sky_rle = next(m.rle for m in vm.masks if m.id == 99)
    # the mask without inliers joined no object, so it is not among the relabelled masks (whose
    # ids are object ids, never the input's 99); the door, window and chair masks all are
    assert len(v02["masks"]) == len(vm.masks) - 1 == 3
    assert sky_rle not in [m["rle"] for m in v02["masks"]]


def test_unknown_label_is_a_clear_error(tmp_path, scene):
    cams = default_cameras(2)
    scan = write_scan(tmp_path / "scan", scene, cams)
    doc = json.loads(scan.mask_path("v00").read_text())
    doc["masks"][0]["label"] = "sofa"
    scan.mask_path("v00").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="unknown label 'sofa'"):
        run_codebook(tmp_path / "scan", tmp_path / "out", CodebookParams())


def test_missing_depth_without_renderer_is_a_clear_error(tmp_path, scene, monkeypatch):
    import builtins

    scan = write_scan(tmp_path / "scan", scene, default_cameras(2))
    scan.depth_path("v01").unlink()
    real_import = builtins.__import__

    def no_render(name, *a, **kw):
        if name == "splatscan.render":
            raise ImportError("no renderer")
        return real_import(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_render)
    with pytest.raises(InputError, match="depth/<view>.npy is missing"):
        run_codebook(tmp_path / "scan", tmp_path / "out", CodebookParams())


def test_cli(scan_root, tmp_path):
    from typer.testing import CliRunner

    from splatscan.cli import _load_commands
    from splatscan.cli.app import app

    _load_commands()
    r = CliRunner().invoke(app, ["codebook", str(scan_root), "--out", str(tmp_path / "o"), "--without", "outliers",
                                 "--set", "tau_spatial=0.35"])
    assert r.exit_code == 0, r.output
    cb = json.loads((tmp_path / "o" / "codebook.json").read_text())
    assert cb["method"] == "ours-without-outliers" and cb["params"]["tau_spatial"] == 0.35
    r = CliRunner().invoke(app, ["codebook", str(scan_root), "--out", str(tmp_path / "g"), "--method", "gaga"])
    assert r.exit_code == 0, r.output


def test_thousands_of_masks_in_one_view(tmp_path, scene):
    cams = default_cameras(2)
    scan = write_scan(tmp_path / "scan", scene, cams)
    rng = np.random.default_rng(0)
    recs = []
    for k in range(1500):  # small overlapping masks all over the image, random labels
        m = np.zeros((64, 64), bool)
        x, y = rng.integers(0, 60, 2)
        m[y:y + 4, x:x + 4] = True
        recs.append(MaskRecord.from_mask(k + 1, ["door", "window", "chair"][k % 3], m, float(rng.uniform(0.1, 1))))
    scan.write_masks(ViewMasks("v01", 64, 64, recs))
    s = run_codebook(tmp_path / "scan", tmp_path / "out", CodebookParams(without=("outliers",), separate_in_view=False))
    assert s["n_masks"] == 1500 + 3
    res = json.loads((tmp_path / "out" / "masks" / "v01.json").read_text())
    ids = [m["id"] for m in res["masks"]]
    assert len(ids) == len(set(ids))  # masks of one object in one view are merged into one
    # with separate detections kept apart, each view's same-label masks that barely overlap in
    # 2D never share an object
    s = run_codebook(tmp_path / "scan", tmp_path / "sep", CodebookParams(without=("outliers",), separate_in_view=True))
    res = json.loads((tmp_path / "sep" / "masks" / "v01.json").read_text())
    assert s["n_masks"] == 1500 + 3 and len(res["masks"]) > len(ids)


def test_codebook_refuses_depth_made_with_another_min_opacity(tmp_path, scene):
    scan = write_scan(tmp_path / "scan", scene, default_cameras(2))  # supplied depth, no record
    with pytest.raises(InputError, match="depth/render.json"):
        run_codebook(tmp_path / "scan", tmp_path / "out", CodebookParams(depth_min_opacity=0.3))
    assert not (tmp_path / "out").exists()
    for v in scan.view_names:
        scan.depth_path(v).unlink()
    s = run_codebook(tmp_path / "scan", tmp_path / "out", CodebookParams(depth_min_opacity=0.3))
    assert s["depth_tiles"]["views_rendered"] == 2  # rendered again, as tiles, with 0.3
    from splatscan.render.depth_tiles import cache_path

    for v in scan.view_names:
        with np.load(cache_path(scan, v)) as z:
            assert json.loads(str(z["settings"]))["min_opacity"] == 0.3
    assert json.loads((tmp_path / "out" / "codebook.json").read_text())["params"]["depth_min_opacity"] == 0.3


def test_a_codebook_with_no_object_left_is_still_a_readable_result(scan_root, tmp_path):
    out = tmp_path / "none"
    s = run_codebook(scan_root, out, CodebookParams(object_filter="on", tau_object=1e6))
    assert s["n_objects"] == 0
    assert (out / "masks").is_dir() and not list((out / "masks").iterdir())
    assert json.loads((out / "codebook.json").read_text())["objects"] == []


def test_without_depth_processing_a_sparse_object_takes_the_dense_wall_behind_it(tmp_path):
    """The ablation the paper's Table 7 reports, on a scene built for it: a sparsely sampled box
    in front of a densely sampled wall. GAGA's front 20 % per patch then keeps wall Gaussians
    behind the box (a patch holds a few box centres and many wall ones); depth-adaptive inliers
    keep only what lies at the rendered depth."""
    from tests.codebook.scenes import Box

    boxes = [Box((-3.0, -2.0, 6.0), (3.0, 2.0, 6.1), None, 40000.0),  # dense wall
             Box((-0.6, -0.6, 3.5), (0.6, 0.6, 4.0), "chair", 300.0)]  # sparse box in front
    scene = make_scene(boxes)
    write_scan(tmp_path / "scan", scene, default_cameras(3), classes=("chair",), contains={})
    share = {}
    for name, without in (("ours", ()), ("without-depth", ("depth",))):
        # clean=off: the test scene's sparse box is dots of 1 cm 6 cm apart, which cleaning removes
        run_codebook(tmp_path / "scan", tmp_path / name, CodebookParams(without=without + ("outliers",), clean="off"))
        npz = np.load(tmp_path / name / "object_gaussians.npz")
        g = np.concatenate([npz[k] for k in npz.files])
        share[name] = float(np.mean(scene.owner[g] == 0))
    assert share["ours"] < 0.02 and share["without-depth"] > 0.2, share


def test_every_parameter_is_documented_and_listed_with_both_presets():
    import dataclasses

    from typer.testing import CliRunner

    from splatscan.cli import _load_commands
    from splatscan.cli.app import app

    docs = CodebookParams.field_docs()
    assert {f.name for f in dataclasses.fields(CodebookParams)} == set(docs)
    _load_commands()
    res = CliRunner().invoke(app, ["codebook", "--params"], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    assert "separate_in_view" in res.output and "outlier_min_cluster_fraction" in res.output
    assert "paper" in res.output and "default" in res.output
    res = CliRunner().invoke(app, ["codebook"])
    assert res.exit_code != 0


def test_depth_window_spans_one_angle_of_the_view_at_any_image_size(scan_root, ours):
    p = CodebookParams()
    # 7 px at 384 px (focal 192), 13 px at 768 px; never under depth_window; the paper's is fixed
    assert [p.depth_window_for(f) for f in (48, 96, 192, 384, 768)] == [7, 7, 7, 13, 27]
    assert all(p.depth_window_for(f) % 2 == 1 for f in np.linspace(50, 2000, 40))
    paper = CodebookParams.from_preset("paper")
    assert paper.depth_window_rad == 0 and paper.depth_window_for(768) == 7
    out, _ = ours
    focals = {c.fx for c in ScanDir(scan_root).cameras.values()}
    choice = json.loads((out / "codebook.json").read_text())["choices"]["depth_window"]
    assert choice == {"rad": p.depth_window_rad, "min_px": 7, "px": sorted({p.depth_window_for(f) for f in focals})}
