"""Depth only where 2A reads it: the tiles under the masks, bit-identical to a full render."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from splatscan.render import rasterize_batch
from splatscan.render.depth_tiles import cache_path, mask_tiles, render_depth_tiles
from splatscan.scene import ScanDir


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    from splatscan.synthetic.generate import generate_scan

    root = tmp_path_factory.mktemp("tiles") / "scan"
    generate_scan(root, "corridor", "tiny", seed=1, contact_sheet=False)
    return root


def _pixels(tiles, shape):
    return np.repeat(np.repeat(tiles, 16, axis=0), 16, axis=1)[:shape[0], :shape[1]]


@pytest.mark.parametrize("cull", [False, True])
def test_rendered_tiles_are_bit_identical_to_the_full_render(tiny, cull, monkeypatch):
    import splatscan.render.cpu_backend as cb

    monkeypatch.setattr(cb, "CULL_MIN_GAUSSIANS", 0 if cull else 10 ** 12)  # the tiles' rectangle culls cells too
    scan = ScanDir(tiny)
    g = scan.gaussians()
    cams = list(scan.cameras.values())[:10]
    rng = np.random.default_rng(0)
    tiles = [rng.random(((c.height + 15) // 16, (c.width + 15) // 16)) < 0.35 for c in cams]
    outputs = ("median_depth", "median_index", "alpha", "expected_depth")
    full = list(rasterize_batch(g, cams, outputs=outputs, backend="cpu"))
    part = list(rasterize_batch(g, cams, outputs=outputs, backend="cpu", tiles=tiles))
    for f, p, t in zip(full, part, tiles, strict=False):
        keep = _pixels(t, f["median_depth"].shape)
        for name in outputs:
            assert np.array_equal(f[name][keep], p[name][keep], equal_nan=True), name
        assert np.isnan(p["median_depth"][~keep]).all() and (p["median_index"][~keep] == -1).all()
        assert (p["alpha"][~keep] == 0).all()


@pytest.mark.parametrize("with_tiles", [False, True])
def test_a_median_only_render_stops_early_and_gives_the_same_median(tiny, with_tiles):
    """Asking only for the median outputs stops each pixel once T < 0.5; the medians must be
    those of the render composited to T_min (asking for alpha too composites fully)."""
    from tests.render.reference import random_scene, rotated_camera

    scan = ScanDir(tiny)
    cases = [(scan.gaussians(), list(scan.cameras.values())[:8])]
    for seed in range(3):  # random translucent scenes: many pixels cross 0.5 late or never
        scene, cam = random_scene(300, seed)
        cases.append((scene, [rotated_camera(cam, seed + 7)]))
    rng = np.random.default_rng(1)
    for scene, cams in cases:
        tiles = [rng.random(((c.height + 15) // 16, (c.width + 15) // 16)) < 0.5 for c in cams] if with_tiles else None
        full = list(rasterize_batch(scene, cams, outputs=("median_depth", "median_index", "alpha"), backend="cpu",
                                    tiles=tiles))
        median = list(rasterize_batch(scene, cams, outputs=("median_depth", "median_index"), backend="cpu",
                                      tiles=tiles))
        for f, m in zip(full, median, strict=False):
            assert np.array_equal(f["median_depth"], m["median_depth"], equal_nan=True)
            assert np.array_equal(f["median_index"], m["median_index"])
        assert any(np.isfinite(f["median_depth"]).any() for f in full)


def test_mask_tiles_cover_the_boxes_and_their_halo():
    t = mask_tiles([(20, 20, 5, 5)], 96, 64, halo=3)
    assert t.shape == (4, 6)
    assert t[1, 1] and t.sum() == 1  # pixels 17..28 stay in tile (1, 1)
    t = mask_tiles([(14, 20, 2, 2)], 96, 64, halo=3)
    assert t[1, 0] and t[1, 1] and t.sum() == 2  # the halo reaches the tile to the left
    assert not mask_tiles([(0, 0, 0, 0)], 96, 64, halo=3).any()


def test_the_cache_renders_only_missing_tiles_and_never_mixes_settings(tiny):
    scan = ScanDir(tiny)
    g = scan.gaussians()
    view = scan.view_names[3]
    cam = scan.cameras[view]
    shape = ((cam.height + 15) // 16, (cam.width + 15) // 16)
    a = np.zeros(shape, bool)
    a[0, :2] = True
    b = a.copy()
    b[2, 3] = True
    settings = {"min_opacity": 0.0, "clean": None, "backend": "cpu", "tile": 16}
    cache_path(scan, view).unlink(missing_ok=True)
    first = render_depth_tiles(scan, g, {view: a}, settings)
    second = render_depth_tiles(scan, g, {view: b}, settings)
    again = render_depth_tiles(scan, g, {view: b}, settings)
    assert (first["tiles_rendered"], second["tiles_rendered"], again["tiles_rendered"]) == (2, 1, 0)
    other = render_depth_tiles(scan, g, {view: b}, {**settings, "min_opacity": 0.3})
    assert other["tiles_rendered"] == 3  # another setting: rendered anew, not mixed
    render_depth_tiles(scan, g, {view: b}, settings)
    with np.load(cache_path(scan, view)) as z:
        depth = z["depth"]
        assert json.loads(str(z["settings"])) == settings and (z["tiles"] == b).all()
    full = next(rasterize_batch(g, [cam], outputs=("median_depth",), backend="cpu"))["median_depth"]
    keep = _pixels(b, full.shape)
    assert np.array_equal(depth[keep], full[keep], equal_nan=True)


def test_the_codebook_on_tiles_equals_the_codebook_on_full_depth(tiny, tmp_path):
    from splatscan.codebook.build import CodebookParams, run_codebook

    results = {}
    for mode in ("tiles", "full"):
        root = tmp_path / mode
        shutil.copytree(tiny, root / "scan", ignore=shutil.ignore_patterns("depth"))
        scan = ScanDir(root / "scan")
        summary = run_codebook(scan.root, root / "out", CodebookParams(depth_pass=mode),
                               detection_views=scan.detection_views())
        results[mode] = root / "out"
        if mode == "tiles":
            assert summary["depth_tiles"]["views_rendered"] > 0
            assert summary["depth_tiles"]["tile_share"] < 0.9
            # the detection views too: their boxes read the depth under the objects' centres only
            assert not any(scan.depth_path(v).is_file() for v in scan.view_names)
            assert summary["depth_tiles_detections"]["views_rendered"] > 0
            assert summary["depth_tiles_detections"]["tile_share"] < 0.9
    a = json.loads((results["tiles"] / "codebook.json").read_text())
    b = json.loads((results["full"] / "codebook.json").read_text())
    assert a["objects"] == b["objects"]
    assert json.loads((results["tiles"] / "detections.json").read_text()) == \
        json.loads((results["full"] / "detections.json").read_text())


def test_culling_whole_cells_changes_no_pixel(tiny, monkeypatch):
    """Cells of Gaussians outside the widened frustum are not projected: every output of every
    view is the same as projecting everything."""
    import splatscan.render.cpu_backend as cb
    from splatscan.render.prepare import prepare_scene

    scan = ScanDir(tiny)
    prep = prepare_scene(scan.gaussians())
    outputs = ("median_depth", "median_index", "alpha", "rgb", "expected_depth")
    kept = []
    for view in scan.view_names[::3]:
        cam = scan.cameras[view]
        monkeypatch.setattr(cb, "CULL_MIN_GAUSSIANS", 10 ** 12)
        every = cb.rasterize_cpu(prep, cam, outputs)
        monkeypatch.setattr(cb, "CULL_MIN_GAUSSIANS", 0)
        culled = cb.rasterize_cpu(prep, cam, outputs)
        for name in outputs:
            assert np.array_equal(every[name], culled[name], equal_nan=True), (view, name)
        kept.append(len(prep.cells.rows_in_view(cam.R, cam.t, cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height,
                                                0.2, 1.3)) / len(prep))
    assert np.mean(kept) < 0.8  # the test means something: most views leave cells out
