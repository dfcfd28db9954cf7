"""A shard's depth pass from the Gaussians its views reach (``splatscan.codebook.visible``): the
depth equals a render of every Gaussian, bit for bit, while the Gaussians behind walls are
never read."""

from __future__ import annotations

import numpy as np
import pytest

from splatscan.codebook.visible import SplatRows, block_bound, render_visible, shells_by_distance
from splatscan.render.rasterize import rasterize_batch
from splatscan.scene import GaussianScene, ScanDir
from tests.codebook.scenes import Box, look_camera, make_scene

# a wall with a doorway 3 m in front of the cameras, filling their views but for the doorway;
# behind it a far wall with a door seen through the doorway, and translucent haze in front
ROOMS = [
    Box((-4.0, -3.0, 3.0), (-0.4, 3.0, 3.1), None, 2000.0),
    Box((0.4, -3.0, 3.0), (4.0, 3.0, 3.1), None, 2000.0),
    Box((-8.5, -6.0, 7.0), (8.5, 6.0, 7.1), None, 400.0),
    Box((-0.4, -1.0, 6.9), (0.4, 1.0, 7.0), "door", 3000.0),
]


def _splat(tmp_path, seed=0):
    rng = np.random.default_rng(seed)
    built = make_scene(ROOMS, seed)
    haze = rng.uniform((-1.0, -1.0, 0.8), (1.0, 1.0, 2.5), (400, 3)).astype(np.float32)
    means = np.concatenate([built.means, haze])
    n = len(means)
    size = np.array([0.03, 0.03, 0.05, 0.02])[built.owner]  # about a pixel wide where each is seen
    opacity = np.r_[np.full(n - len(haze), 0.9), rng.uniform(0.05, 0.4, len(haze))]
    scales = np.r_[np.repeat(size[:, None], 3, axis=1), rng.uniform(0.02, 0.1, (len(haze), 3))]
    scene = GaussianScene.from_activated(means, scales, np.tile([1, 0, 0, 0], (n, 1)), opacity, np.full((n, 3), 0.5))
    scan = ScanDir.create(tmp_path / "scan", "rooms", ["door"])
    scan.write_gaussians(scene)
    return scan, scan.gaussians()  # float32, as the PLY holds it


def _cameras():
    return {f"v{k}": look_camera(f"v{k}", (x, 0.1 * k, 0.0), yaw_deg=yaw, size=96, f=60.0)
            for k, (x, yaw) in enumerate([(-0.5, -8.0), (0.0, 0.0), (0.4, 10.0), (0.1, 4.0)])}


@pytest.mark.parametrize("shells", [(0.5, 1.0), (0.125, 0.25, 0.5, 1.0), (0.02, 0.05, 0.5, 1.0)])
def test_the_depth_from_what_the_views_reach_is_the_whole_splats(tmp_path, shells):
    scan, scene = _splat(tmp_path)
    cams = _cameras()
    rng = np.random.default_rng(1)
    wanted = {v: np.ones((6, 6), bool) for v in cams}
    wanted["v2"] = rng.random((6, 6)) < 0.4  # a partial render: only those tiles
    rows = np.arange(len(scene))
    centres = np.array([c.center for c in cams.values()])
    splat = SplatRows(scan.path_gaussians)
    files, read, summary = render_visible(splat, scene.means, rows, cams, wanted, centres, tmp_path / "work",
                                          shells=shells)
    full = rasterize_batch(scene, cams.values(), outputs=("median_depth",), backend="cpu", tiles=iter(wanted.values()))
    for view, want in zip(cams, full, strict=True):
        np.testing.assert_array_equal(np.load(files[view]), want["median_depth"], err_msg=view)
    assert summary["candidates"] == len(scene) and read.size == summary["read"]
    # the far wall away from the doorway, behind the near wall from every camera, is never read
    m = scene.means
    hidden = np.flatnonzero((m[:, 2] >= 7.0) & (np.abs(m[:, 0]) > 3.5) & (np.abs(m[:, 0]) < 8.0)
                            & (np.abs(m[:, 1]) < 5.0))
    assert hidden.size > 1000 and not np.isin(hidden, read).any()
    assert read.size < len(scene) - hidden.size


def test_shells_grow_with_the_distance_to_the_cameras():
    means = np.array([[0, 0, d] for d in (5.0, 1.0, 3.0, 2.0, 4.0, 0.5, 6.0, 7.0)], np.float32)
    parts = shells_by_distance(means, np.arange(8), np.zeros((1, 3)), (0.25, 0.5, 1.0))
    assert [p.tolist() for p in parts] == [[1, 5], [2, 3], [0, 4, 6, 7]]
    assert shells_by_distance(means, np.zeros(0, np.int64), np.zeros((1, 3))) == []


def test_a_blocks_bound_is_its_deepest_median_and_open_where_a_pixel_has_none():
    depth = np.full((20, 20), 2.0, np.float32)
    depth[3, 3] = 5.0
    depth[18, 2] = np.nan  # no median: anything may show there
    tiles = np.array([[True, False], [True, True]])
    bound = block_bound(depth, tiles, 16, 4).reshape(8, 8)
    assert bound[0, 0] == 5.0 and bound[0, 1] == 2.0 and bound[4, 0] == np.inf and bound[4, 1] == 2.0
    assert (bound[:4, 4:] == -np.inf).all()  # a tile not rendered
    assert bound[4, 4] == 2.0 and (bound[5:, 5:] == -np.inf).all()  # outside the image


def test_splat_rows_read_what_read_ply_reads(tmp_path):
    scan, scene = _splat(tmp_path)
    splat = SplatRows(scan.path_gaussians)
    rows = np.array([0, 5, 17, len(scene) - 1])
    got = splat.scene(rows)
    whole = scan.gaussians()
    for name in ("means", "quats", "log_scales", "opacity_logits"):
        np.testing.assert_array_equal(getattr(got, name), getattr(whole, name)[rows])
    np.testing.assert_array_equal(splat.columns(["x", "y", "z"]), whole.means)
