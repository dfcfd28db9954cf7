"""A split or an add takes what the view shows in the drawn region: a sign on a door split off
by its mask takes the sign, and the door's Gaussians hidden behind the sign stay with the door."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatscan.corrections.geometry import Splat, add_rows, split_rows
from splatscan.scene.cameras import Camera

W = H = 64
DOOR_Z, SIGN_Z = 2.0, 1.9


class FakeScan:
    """The little of a scan the geometry reads: one camera, no depth/ (the depth is given)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.name = "fake"
        self.cameras = {"v": Camera("v", W, H, 64.0, 64.0, 32.0, 32.0, np.eye(3), np.zeros(3))}

    def depth_path(self, view: str) -> Path:
        return self.root / "depth" / f"{view}.npy"

    def read_depth(self, view: str) -> None:
        return None


def grid(x0: float, x1: float, y0: float, y1: float, z: float, step: float) -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step))
    return np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, z)], axis=1)


def door_with_sign(tmp_path: Path) -> tuple[FakeScan, Splat, np.ndarray, np.ndarray]:
    """A 1.6 m door plane at z = 2 and a 0.4 m sign 0.1 m in front of its middle; the view's
    median depth is the sign where it is, the door elsewhere. -> (scan, splat, is_sign, sign mask)."""
    door = grid(-0.8, 0.8, -0.8, 0.8, DOOR_Z, 0.02)
    sign = grid(-0.2, 0.2, -0.2, 0.2, SIGN_Z, 0.02)
    means = np.concatenate([door, sign])
    is_sign = np.r_[np.zeros(len(door), bool), np.ones(len(sign), bool)]
    scan = FakeScan(tmp_path)
    cam = scan.cameras["v"]
    uv, _ = cam.project(sign)
    x0, y0 = np.floor(uv.min(axis=0)).astype(int)
    x1, y1 = np.ceil(uv.max(axis=0)).astype(int)
    mask = np.zeros((H, W), bool)
    mask[y0 : y1 + 1, x0 : x1 + 1] = True
    depth = np.full((H, W), DOOR_Z)
    depth[mask] = SIGN_Z
    splat = Splat(means, np.ones(len(means), bool))
    splat.depths["v"] = depth
    return scan, splat, is_sign, mask


def test_a_split_by_a_nested_objects_mask_takes_it_and_leaves_the_door_behind_it(tmp_path: Path) -> None:
    scan, splat, is_sign, mask = door_with_sign(tmp_path)
    rows = np.arange(len(splat.means), dtype=np.int64)
    taken, how = split_rows(scan, splat, rows, "v", None, mask)  # type: ignore[arg-type]
    assert taken[is_sign].all(), "the sign's Gaussians go with the piece"
    behind = ~is_sign & (np.abs(splat.means[:, 0]) < 0.18) & (np.abs(splat.means[:, 1]) < 0.18)
    assert behind.any() and not taken[behind].any(), "the door behind the sign stays with the door"
    assert not taken[~is_sign].any()
    # the mask's core shows most of the sign; its rim, out of the core, goes with its neighbours
    assert 0.5 * is_sign.sum() < how["visible"] <= is_sign.sum() and how["depth_source"] == "render"


def test_a_split_box_over_the_whole_visible_asset_keeps_the_hidden_rest(tmp_path: Path) -> None:
    """When the view shows none of the asset outside the drawn region, the piece is what it
    shows there and the rest stays: the split is not refused as taking everything."""
    scan, splat, is_sign, _ = door_with_sign(tmp_path)
    rows = np.arange(len(splat.means), dtype=np.int64)
    taken, how = split_rows(scan, splat, rows, "v", (0.0, 0.0, float(W), float(H)))  # type: ignore[arg-type]
    assert taken.any() and not taken.all()
    assert how["visible_kept"] == 0


def test_an_add_takes_only_what_the_view_shows_in_the_box(tmp_path: Path) -> None:
    scan, splat, is_sign, mask = door_with_sign(tmp_path)
    ys, xs = np.nonzero(mask)
    box = (float(xs.min()), float(ys.min()), float(xs.max() + 1 - xs.min()), float(ys.max() + 1 - ys.min()))
    rows, _ = add_rows(scan, splat, "v", box)  # type: ignore[arg-type]
    assert set(rows.tolist()) <= set(np.flatnonzero(is_sign).tolist())  # the sign's, not the door behind it
    assert len(rows) > 0.5 * is_sign.sum()


def test_a_split_takes_a_flat_faces_gaussians_scattered_about_its_surface(tmp_path: Path) -> None:
    """A window's Gaussians lie a centimetre or two off its surface, more than the surface's depth
    varies: the split by its mask takes most of them, not only the few exactly on it."""
    rng = np.random.default_rng(0)
    scan, splat, _, _ = door_with_sign(tmp_path)
    window = grid(-0.3, 0.3, -0.3, 0.3, DOOR_Z, 0.02)
    window[:, 2] += rng.uniform(-0.02, 0.02, len(window))
    door = splat.means[np.abs(splat.means[:, 2] - DOOR_Z) < 1e-9]
    door = door[(np.abs(door[:, 0]) > 0.32) | (np.abs(door[:, 1]) > 0.32)]
    means = np.concatenate([door, window])
    is_window = np.r_[np.zeros(len(door), bool), np.ones(len(window), bool)]
    flat = Splat(means, np.ones(len(means), bool))
    flat.depths["v"] = np.full((H, W), DOOR_Z)
    uv, _ = scan.cameras["v"].project(window)
    mask = np.zeros((H, W), bool)
    x0, y0 = np.floor(uv.min(axis=0)).astype(int)
    x1, y1 = np.ceil(uv.max(axis=0)).astype(int)
    mask[y0:y1, x0:x1] = True
    taken, how = split_rows(scan, flat, np.arange(len(means), dtype=np.int64), "v", None, mask)  # type: ignore[arg-type]
    assert taken[is_window].mean() > 0.9 and taken[~is_window].mean() < 0.05, how


def test_the_surface_is_rendered_from_the_gaussians_that_make_one(tmp_path: Path) -> None:
    """Haze in front of a wall (faint Gaussians, 0.15 opaque) does not pull the rendered surface
    towards the camera, so what the view shows in a region is the wall's Gaussians."""
    from splatscan.corrections.geometry import surface
    from splatscan.scene.gaussians import GaussianScene

    rng = np.random.default_rng(1)
    wall = grid(-1.2, 1.2, -1.2, 1.2, DOOR_Z, 0.02)
    haze = np.c_[rng.uniform(-1.2, 1.2, (3000, 2)), rng.uniform(1.0, 1.8, 3000)]
    means = np.concatenate([wall, haze])
    n = len(means)
    quats = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    scene = GaussianScene.from_activated(
        means,
        np.full((n, 3), 0.015),
        quats,
        np.r_[np.full(len(wall), 0.95), np.full(len(haze), 0.15)],
        np.full((n, 3), 0.5),
    )

    class HazyScan(FakeScan):
        def gaussians(self) -> GaussianScene:
            return scene

    scan = HazyScan(tmp_path)
    splat = Splat.of(scan)  # type: ignore[arg-type]
    depth = surface(scan, scan.cameras["v"], splat)  # type: ignore[arg-type]
    middle = depth[16:48, 16:48]
    assert np.all(np.abs(middle - DOOR_Z) < 0.03), float(np.median(middle))
    rows, _ = add_rows(scan, splat, "v", (16.0, 16.0, 32.0, 32.0))  # type: ignore[arg-type]
    assert len(rows) and (rows < len(wall)).mean() > 0.9


def test_an_added_asset_takes_the_detectors_mask_of_its_label_that_holds_what_the_view_shows() -> None:
    """One view shows a small object's top face: its sighting is a part of the detector's mask of
    it. The mask of its label holding the sighting is the added asset's; one of another label, or
    one only touching it, is not."""
    from splatscan.corrections.pixels import MATCH_IOU, match
    from splatscan.scene.masks import MaskRecord

    whole = np.zeros((40, 60), bool)
    whole[10:27, 20:47] = True  # the detector's mouse: 27 x 17 px
    mouse = MaskRecord.from_mask(1, "computer mouse", whole)
    sighting = (25.0, 19.0, 14.0, 8.0)  # the top face the outline showed
    assert match(mouse, "computer mouse", sighting) >= MATCH_IOU
    assert match(MaskRecord.from_mask(2, "desk", whole), "computer mouse", sighting) < MATCH_IOU
    assert match(mouse, "computer mouse", (40.0, 20.0, 14.0, 8.0)) < MATCH_IOU  # half outside it
