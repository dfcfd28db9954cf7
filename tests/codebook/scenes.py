"""Tiny hand-made scenes: axis-aligned boxes with Gaussians on their surfaces, pinhole cameras,
exact ray-cast depth and masks from the ray-cast object ids."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from splatscan.scene import Camera, GaussianScene, MaskRecord, ScanDir, ViewMasks


@dataclass
class Box:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    label: str | None  # None: background (no mask)
    density: float = 4000.0  # Gaussians per m^2


@dataclass
class Scene:
    boxes: list[Box]
    means: np.ndarray  # [N, 3]
    owner: np.ndarray  # [N] box index
    cameras: list[Camera] = field(default_factory=list)


# a back wall, a door on it with a window inside the door, and a chair standing in front
DEFAULT_BOXES = [
    Box((-3.0, -2.0, 6.0), (3.0, 2.0, 6.1), None, 600.0),  # wall
    Box((-1.6, -1.0, 5.9), (-0.6, 1.5, 6.0), "door", 3000.0),  # door, 10 cm proud of the wall
    Box((-1.4, -0.8, 5.85), (-0.8, -0.2, 5.9), "window", 6000.0),  # window, proud of the door
    Box((0.5, 0.2, 3.5), (1.2, 1.2, 4.2), "chair", 2000.0),  # chair in front of the wall
]


def sample_box_surface(box: Box, rng: np.random.Generator) -> np.ndarray:
    lo, hi = np.array(box.lo), np.array(box.hi)
    ext = hi - lo
    pts = []
    for axis in range(3):
        a, b = [i for i in range(3) if i != axis]
        area = ext[a] * ext[b]
        n = max(int(box.density * area), 4)
        for side in (lo[axis], hi[axis]):
            p = lo + rng.random((n, 3)) * ext
            p[:, axis] = side
            pts.append(p)
    return np.concatenate(pts)


def make_scene(boxes: list[Box] | None = None, seed: int = 0) -> Scene:
    rng = np.random.default_rng(seed)
    boxes = boxes or DEFAULT_BOXES
    parts = [sample_box_surface(b, rng) for b in boxes]
    owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(parts)])
    return Scene(boxes, np.concatenate(parts).astype(np.float32), owner)


def look_camera(name: str, centre, yaw_deg: float = 0.0, size: int = 64, f: float = 40.0) -> Camera:
    yaw = np.deg2rad(yaw_deg)
    # camera looks along +z world rotated by yaw about the y (down) axis
    R_c2w = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
    R = R_c2w.T
    t = -R @ np.asarray(centre, np.float64)
    return Camera(name, size, size, f, f, size / 2, size / 2, R, t, f"{name}.png")


def raycast(scene: Scene, cam: Camera) -> tuple[np.ndarray, np.ndarray]:
    """(view-space depth z [H, W] float32, box index [H, W] (-1: nothing))."""
    origin, dirs = cam.pixel_rays()  # [H, W, 3]
    h, w = dirs.shape[:2]
    best_t = np.full((h, w), np.inf)
    best_i = np.full((h, w), -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
        for i, b in enumerate(scene.boxes):
            t1 = (np.array(b.lo) - origin) * inv
            t2 = (np.array(b.hi) - origin) * inv
            tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
            hit = (tmax >= tmin) & (tmin > 0) & (tmin < best_t)
            best_t[hit] = tmin[hit]
            best_i[hit] = i
    z_axis = np.asarray(cam.R)[2]  # camera z in world
    depth = best_t * (dirs @ z_axis)
    depth[~np.isfinite(depth)] = 0.0
    return depth.astype(np.float32), best_i


def default_cameras(n: int = 4, size: int = 64) -> list[Camera]:
    xs = np.linspace(-0.6, 0.6, n)
    return [look_camera(f"v{k:02d}", (x, 0.0, 0.0), yaw_deg=4.0 * (k - n / 2), size=size) for k, x in enumerate(xs)]


def write_scan(root, scene: Scene, cameras: list[Camera], *, classes=("door", "window", "chair"),
               score: float = 0.9, test_views: list[str] | None = None,
               labels_override: dict | None = None, contains: dict | None = None) -> ScanDir:
    """A scan directory with masks = the ray-cast objects (one mask per visible labelled box).
    ``contains`` {label: [labels]}: a mask also covers the boxes it contains (a door mask
    covers its window, as detectors do); default: the door contains the window."""
    contains = {"door": ["window"]} if contains is None else contains
    scan = ScanDir.create(root, "tiny", list(classes))
    scan.write_cameras(cameras)
    n = len(scene.means)
    scan.write_gaussians(GaussianScene.from_activated(scene.means, np.full((n, 3), 0.01), np.tile([1, 0, 0, 0], (n, 1)),
                                                      np.full(n, 0.9), np.full((n, 3), 0.5)))
    scene.cameras = cameras
    for cam in cameras:
        depth, ids = raycast(scene, cam)
        scan.write_depth(cam.name, depth)
        recs = []
        for i, b in enumerate(scene.boxes):
            m = ids == i
            for j, other in enumerate(scene.boxes):
                if other.label in contains.get(b.label, ()):
                    m |= ids == j
            if b.label is None or m.sum() < 4:
                continue
            label = (labels_override or {}).get((cam.name, b.label), b.label)
            recs.append(MaskRecord.from_mask(len(recs) + 1, label, m, score))
        scan.write_masks(ViewMasks(cam.name, cam.width, cam.height, recs))
    if test_views is not None:
        (scan.root / "gt").mkdir(exist_ok=True)
        (scan.root / "gt" / "test_views.txt").write_text("\n".join(test_views) + "\n")
    return scan
