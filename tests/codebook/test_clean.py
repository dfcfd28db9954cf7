"""Cleaning the splat before 2A: floaters and haze kept out of the depth and the inliers."""

import json

import numpy as np
import pytest

from splatscan.codebook.build import CodebookParams, run_codebook
from splatscan.errors import InputError
from splatscan.scene import GaussianScene, ScanDir
from splatscan.scene.cleaning import CleanParams, surface_gaussians
from tests.codebook.scenes import default_cameras, make_scene, write_scan


def _with_floaters(root, n_float=300, seed=0):
    """The tiny scene's scan with opaque floaters 1-3 m in front of the cameras and faint haze,
    and no depth/ (the codebook renders it from the splat, floaters and all)."""
    scan = ScanDir(root)
    gs = scan.gaussians()
    rng = np.random.default_rng(seed)
    pts = np.stack([rng.uniform(-1.5, 1.5, n_float), rng.uniform(-1.0, 1.2, n_float),
                    rng.uniform(1.0, 3.0, n_float)], 1)
    floaters = GaussianScene.from_activated(pts, np.full((n_float, 3), 0.03), np.tile([1, 0, 0, 0], (n_float, 1)),
                                            rng.uniform(0.6, 0.9, n_float), np.full((n_float, 3), 0.8))
    haze_pts = np.stack([rng.uniform(-1, 1, 40), rng.uniform(-1, 1, 40), rng.uniform(2.0, 4.0, 40)], 1)
    haze = GaussianScene.from_activated(haze_pts, np.full((40, 3), 0.3), np.tile([1, 0, 0, 0], (40, 1)),
                                        np.full(40, 0.04), np.full((40, 3), 0.7))
    scan.write_gaussians(gs.concatenated(floaters).concatenated(haze))
    for f in (scan.root / "depth").glob("*"):
        f.unlink()
    return len(gs)


@pytest.fixture(scope="module")
def floater_scan(tmp_path_factory):
    root = tmp_path_factory.mktemp("clean") / "scan"
    write_scan(root, make_scene(), default_cameras(), test_views=["v00", "v02"])
    return root, _with_floaters(root)


def test_surface_gaussians_leaves_out_the_floaters_and_haze_only(floater_scan):
    root, n_surface = floater_scan
    gs = ScanDir(root).gaussians()
    keep, report = surface_gaussians(gs)
    assert keep[:n_surface].mean() > 0.99  # the boxes' surfaces stay
    assert not keep[n_surface:].any()  # every floater and haze blob goes
    assert report["faint"] == 40 and report["isolated"] >= 290 and report["opacity_test"]


def test_the_opacity_test_is_skipped_when_the_surfaces_are_translucent():
    rng = np.random.default_rng(1)
    u, v = np.meshgrid(np.arange(0, 2, 0.02), np.arange(0, 2, 0.02))
    pts = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], 1)
    gs = GaussianScene.from_activated(pts, np.full((len(pts), 3), 0.015), np.tile([1, 0, 0, 0], (len(pts), 1)),
                                      rng.uniform(0.02, 0.12, len(pts)), np.full((len(pts), 3), 0.5))
    keep, report = surface_gaussians(gs)
    assert not report["opacity_test"] and keep.all()
    with pytest.raises(InputError, match="clean=off"):
        surface_gaussians(gs, CleanParams(max_faint_share=0.9))


def test_default_codebook_keeps_floaters_out_of_objects_and_the_paper_preset_does_not(floater_scan, tmp_path):
    root, n_surface = floater_scan
    results = {}
    for name, params in (("default", CodebookParams()), ("paper", CodebookParams.from_preset("paper"))):
        scan = tmp_path / name  # each preset renders its own depth
        scan.mkdir()
        for part in ("scan.json", "sparse", "masks", "gt", "gaussians.ply"):
            (scan / part).symlink_to(root / part)
        summary = run_codebook(scan, tmp_path / f"{name}.out", params)
        npz = np.load(tmp_path / f"{name}.out" / "object_gaussians.npz")
        gauss = np.concatenate([npz[k] for k in npz.files])
        with np.load(next((scan / "depth" / "tiles").glob("*.npz"))) as z:  # the tile cache's record
            record = json.loads(str(z["settings"]))
        results[name] = (summary, int(np.sum(gauss >= n_surface)), record)
    summary, n_floaters_in_objects, record = results["default"]
    assert n_floaters_in_objects == 0 and summary["clean"]["isolated"] >= 290
    assert record["clean"] == CleanParams().to_dict()
    cb = json.loads((tmp_path / "default.out" / "codebook.json").read_text())
    assert cb["params"]["preset"] == "default" and cb["choices"]["clean"]["kept"] == summary["clean"]["kept"]
    assert (tmp_path / "default.out" / "cleaning.png").stat().st_size > 5000  # the picture of what went
    assert not (tmp_path / "paper.out" / "cleaning.png").exists()
    summary, n_floaters_in_objects, record = results["paper"]
    assert summary["clean"] is None and record["clean"] is None
    assert n_floaters_in_objects > 0  # the scene does hold the failure the cleaning prevents


def test_depth_made_without_cleaning_is_refused_not_mixed(floater_scan, tmp_path):
    root, _ = floater_scan
    scan = tmp_path / "scan"
    scan.mkdir()
    for part in ("scan.json", "sparse", "masks", "gt", "gaussians.ply"):
        (scan / part).symlink_to(root / part)
    from splatscan.render import render_depth_files

    render_depth_files(ScanDir(scan), backend="cpu", views=["v00"])  # the whole splat's depth
    with pytest.raises(InputError, match="rendered from the whole splat"):
        run_codebook(scan, tmp_path / "out", CodebookParams())


def test_index_boxes_render_the_cleaned_splat(floater_scan, tmp_path, monkeypatch):
    """box_source=index renders median-index maps of the cleaned splat only (its rows mapped
    back to the PLY's), so that no floater the codebook left out can hide an object."""
    import splatscan.render

    root, _ = floater_scan
    scan = tmp_path / "scan"
    scan.mkdir()
    for part in ("scan.json", "sparse", "masks", "gt", "gaussians.ply"):
        (scan / part).symlink_to(root / part)
    views = ScanDir(scan).detection_views()
    rendered = []
    real = splatscan.render.rasterize_batch

    def recording(scene, cameras, **kw):
        rendered.append(len(scene))
        return real(scene, cameras, **kw)

    monkeypatch.setattr(splatscan.render, "rasterize_batch", recording)
    summary = run_codebook(scan, tmp_path / "index", CodebookParams(box_source="index"), detection_views=views)
    assert rendered[-1] == summary["clean"]["kept"] < summary["clean"]["gaussians"]
    run_codebook(scan, tmp_path / "depth", CodebookParams(), detection_views=views)
    by_depth = json.loads((tmp_path / "depth" / "detections.json").read_text())
    by_index = json.loads((tmp_path / "index" / "detections.json").read_text())
    for v in views:
        assert {d["object"] for d in by_index[v]} == {d["object"] for d in by_depth[v]} != set()


def _wall_with_a_floater_swarm(seed=0, opacity=(0.85, 0.95)):
    """A 4 m x 2.5 m wall tiled by Gaussians 2 cm apart, and 600 translucent floaters in a thin
    tube along a camera path 1.5 m in front of it: dense enough that a floater's nearest
    neighbours are other floaters (the k-NN isolation test alone keeps 40 % of them). A swarm
    denser still (1500 in this tube at opacity 0.15-0.6) holds as much opacity as a surface and
    is kept: no local test tells it from one."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.arange(0, 4, 0.02), np.arange(0, 2.5, 0.02))
    wall = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], 1)
    n = 600
    path = np.stack([rng.uniform(0, 4, n), 1.25 + rng.normal(0, 0.06, n), 1.5 + rng.normal(0, 0.06, n)], 1)
    pts = np.concatenate([wall, path])
    m = len(pts)
    scales = np.concatenate([np.full((len(wall), 3), 0.012), rng.uniform(0.005, 0.02, (n, 1)) * np.ones((1, 3))])
    opac = np.concatenate([rng.uniform(*opacity, len(wall)), rng.uniform(0.05, 0.35, n)])
    gs = GaussianScene.from_activated(pts, scales, np.tile([1, 0, 0, 0], (m, 1)), opac, np.full((m, 3), 0.6))
    return gs, len(wall)


def test_the_support_test_removes_floaters_that_crowd_together_along_the_path_and_no_surface():
    gs, n_wall = _wall_with_a_floater_swarm()
    keep_knn, _ = surface_gaussians(gs, CleanParams(min_support=0.0))  # the k-NN isolation test alone
    keep, report = surface_gaussians(gs)
    assert keep_knn[n_wall:].mean() > 0.3  # most of the swarm survives isolation on k-NN distances
    assert keep[n_wall:].mean() < 0.05 and keep[:n_wall].all()
    assert report["unsupported"] >= 0.3 * 600 and report["faint"] + report["isolated"] == (~keep).sum()


def test_the_support_test_is_relative_a_translucent_wall_keeps_its_gaussians():
    gs, n_wall = _wall_with_a_floater_swarm(opacity=(0.2, 0.35))  # glass-like: every Gaussian translucent
    keep, _ = surface_gaussians(gs)
    assert keep[:n_wall].all() and keep[n_wall:].mean() < 0.5


def test_a_few_stragglers_are_no_population_the_support_test_leaves_them():
    gs, n_wall = _wall_with_a_floater_swarm()
    part = n_wall + np.flatnonzero(gs.means[n_wall:, 0] < 0.4)  # 0.4 m of the swarm, as dense: ~0.2 %
    few = gs.subset(np.concatenate([np.arange(n_wall), part]))
    keep_knn, _ = surface_gaussians(few, CleanParams(min_support=0.0))
    keep, report = surface_gaussians(few)
    assert report["unsupported"] > 0 and not report["support_test"]
    assert (keep == keep_knn).all()
