"""Gravity, the floor and the scale: the building frame of docs/register.md.

Up comes from the cameras first (an upright capture's image "down" axes average to gravity;
the 360° rig's eight views do too) and is then refined to the normal of the floor, a RANSAC
plane fit of the flat horizontal Gaussians under the cameras. x follows the dominant wall
direction (the walls' normals folded to [-45°, 45°)), so rooms come out axis-aligned where
the building is."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from splatscan.errors import InputError
from splatscan.register.floor import choose_floors, explain_no_floor
from splatscan.register.model import Frame
from splatscan.scene.cameras import Camera
from splatscan.scene.gaussians import GaussianScene

if TYPE_CHECKING:
    from splatscan.register.params import RegisterParams

F64 = npt.NDArray[np.float64]

FLAT_RATIO = 0.35  # a Gaussian is "flat" when its smallest scale is under this share of the middle one
MIN_OPACITY = 0.3  # faint Gaussians (haze, floaters) say nothing about the structure


@dataclass(frozen=True)
class SurfaceSamples:
    """The splat's flat, opaque Gaussians: positions, unit normals and areas (world frame)."""

    rows: npt.NDArray[np.intp]  # indices into gaussians.ply
    means: F64  # [M, 3]
    normals: F64  # [M, 3], sign arbitrary
    areas: F64  # [M]


def surface_samples(gaussians: GaussianScene) -> SurfaceSamples:
    scales = gaussians.scales
    order = np.argsort(scales, axis=1)
    s_sorted = np.take_along_axis(scales, order, axis=1)
    flat = (s_sorted[:, 0] < FLAT_RATIO * s_sorted[:, 1]) & (gaussians.opacities > MIN_OPACITY)
    rows = np.flatnonzero(flat)
    if len(rows) == 0:
        return SurfaceSamples(rows, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    q = gaussians.rotations[rows]  # w x y z
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()  # [M, 3, 3], columns = local axes
    normals = np.take_along_axis(rot, order[rows, 0][:, None, None].repeat(3, axis=1), axis=2)[:, :, 0]
    areas = (s_sorted[rows, 1] * s_sorted[rows, 2]).astype(np.float64)
    return SurfaceSamples(rows, gaussians.means[rows].astype(np.float64), np.asarray(normals, np.float64), areas)


def camera_up(cameras: Sequence[Camera]) -> F64:
    """The mean of the views' image-up axes in the world (−R's second row)."""
    ups = np.array([-np.asarray(c.R)[1] for c in cameras])
    m = ups.mean(axis=0)
    if np.linalg.norm(m) < 0.2:
        raise InputError("the views' orientations do not agree on an up direction (a capture tumbling "
                         "or looking straight up and down); give the floor plane another way")
    return np.asarray(m / np.linalg.norm(m), np.float64)


def fit_plane(points: F64, rng: np.random.Generator, tol: float = 0.02,
              iters: int = 300) -> tuple[F64, float, npt.NDArray[np.bool_]]:
    """RANSAC plane: (unit normal, offset d with n·p = d, inlier mask)."""
    best: npt.NDArray[np.bool_] | None = None
    n_pts = len(points)
    for _ in range(iters):
        a, b, c = points[rng.choice(n_pts, 3, replace=False)]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) < 1e-9:
            continue
        n /= np.linalg.norm(n)
        inl = np.abs(points @ n - n @ a) < tol
        if best is None or inl.sum() > best.sum():
            best = inl
    if best is None:
        raise InputError("the floor Gaussians are collinear: no floor plane can be fitted")
    p = points[best]
    centroid = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - centroid, full_matrices=False)
    n = vt[2]
    return n, float(n @ centroid), np.abs((points - centroid) @ n) < tol


def horizontal_normal(samples: SurfaceSamples, hz: npt.NDArray[np.bool_], up: F64) -> F64:
    """The common normal of the horizontal-looking surfaces (floors, ceilings, desk tops: all
    parallel), area-weighted: the cameras' up made exact enough to slice the surfaces into
    layers by height (a few degrees of tilt smear an 18 m floor over half a metre)."""
    n = samples.normals[hz]
    w = samples.areas[hz]
    vals, vecs = np.linalg.eigh((n * w[:, None]).T @ n)
    v: F64 = vecs[:, -1]
    return v if v @ up > 0 else -v


def horizontal(samples: SurfaceSamples, up: F64, max_deg: float = 15.0) -> npt.NDArray[np.bool_]:
    along: F64 = np.abs(samples.normals @ up)
    return along > float(np.cos(np.radians(max_deg)))


def vertical(samples: SurfaceSamples, up: F64, max_deg: float = 15.0) -> npt.NDArray[np.bool_]:
    along: F64 = np.abs(samples.normals @ up)
    return along < float(np.sin(np.radians(max_deg)))


def floor_under_cameras(samples: SurfaceSamples, centres: F64, up: F64,
                        radius: float = 1.0) -> tuple[F64, F64]:
    """Per camera, the height (along ``up``) of the highest horizontal surface below it and of
    the lowest above it, within ``radius`` of its vertical line (NaN where none)."""
    from scipy.spatial import cKDTree

    hz = horizontal(samples, up)
    pts = samples.means[hz]
    h = pts @ up
    basis = plane_basis(up)
    tree = cKDTree(pts @ basis.T)
    floors = np.full(len(centres), np.nan)
    ceilings = np.full(len(centres), np.nan)
    for i, near in enumerate(tree.query_ball_point(centres @ basis.T, radius)):
        if not near:
            continue
        hc = centres[i] @ up
        hs = h[near]
        below, above = hs[hs < hc - 0.2], hs[hs > hc + 0.1]
        if len(below) >= 5:
            floors[i] = _densest(below, top=True)
        if len(above) >= 5:
            ceilings[i] = _densest(above, top=False)
    return floors, ceilings


def _densest(h: F64, *, top: bool, bin_m: float = 0.05) -> float:
    """The height of the nearest well-populated layer (the floor under a camera, not a desk
    top: a layer counts when it holds at least a third of the best layer's samples)."""
    edges = np.arange(h.min() - bin_m, h.max() + 2 * bin_m, bin_m)
    counts, edges = np.histogram(h, edges)
    good = np.flatnonzero(counts >= max(5, counts.max() / 3))
    if not len(good):  # a few scattered samples: no layer
        return float("nan")
    k = good[-1] if top else good[0]
    sel = (h >= edges[k]) & (h < edges[k + 1])
    return float(np.median(h[sel]))


def plane_basis(up: F64) -> F64:
    """[2, 3]: two unit vectors spanning the plane normal to ``up``."""
    a = np.array([1.0, 0, 0]) if abs(up[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(up, a)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(up, e1)])


def wall_angle(samples: SurfaceSamples, up: F64, basis: F64) -> float:
    """The dominant wall direction in the plane's basis, folded to [-45°, 45°) (radians)."""
    vt = vertical(samples, up)
    if vt.sum() < 50:
        return 0.0
    n2 = samples.normals[vt] @ basis.T
    ang = np.arctan2(n2[:, 1], n2[:, 0])
    w = samples.areas[vt]
    # fold by 90°: average on the circle of 4θ
    c, s = (w * np.cos(4 * ang)).sum(), (w * np.sin(4 * ang)).sum()
    theta = np.arctan2(s, c) / 4
    return float((theta + np.pi / 4) % (np.pi / 2) - np.pi / 4)


def metric_scale(params: RegisterParams, centres: F64, camera_heights: F64, synthetic: bool) -> tuple[float, str]:
    """(scale, source) in the order of docs/register.md."""
    if params.reference is not None:
        a, b = np.asarray(params.reference[:3]), np.asarray(params.reference[3:6])
        return params.reference[6] / float(np.linalg.norm(a - b)), "reference"
    if params.capture_height is not None:
        h = float(np.nanmedian(camera_heights))
        if not h > 0:
            raise InputError("capture_height: the cameras' height above the floor could not be measured")
        return params.capture_height / h, "capture-height"
    if synthetic:
        return 1.0, "synthetic-metres"
    return 1.0, "sfm"


def find_frame(gaussians: GaussianScene, cameras: Mapping[str, Camera], params: RegisterParams, *, synthetic: bool,
               seed: int = 0) -> tuple[Frame, SurfaceSamples, F64]:
    """The building frame; also the surface samples and camera centres it was found from."""
    samples = surface_samples(gaussians)
    cams = list(cameras.values())
    centres = np.array([c.center for c in cams], np.float64)
    up = camera_up(cams)
    hz = horizontal(samples, up, 25.0)
    if hz.sum() < 30:
        raise InputError("gaussians.ply: no floor found (fewer than 30 flat horizontal Gaussians); "
                         "the register needs a splat that includes the floor")
    up = horizontal_normal(samples, hz, up)
    choice = choose_floors(samples, up, centres)
    flown = choice.camera_floor >= 0
    if not flown.any():
        raise InputError("gaussians.ply: no floor found under the cameras (" + explain_no_floor(choice.layers) +
                         "); the register needs a splat that includes the floor below the flight path")
    floor = min((choice.floors[k] for k in set(choice.camera_floor[flown].tolist())), key=lambda f: f.height)
    lowest = floor.height
    # the lowest storey's floor: horizontal Gaussians near the lowest floor under a camera
    near = hz & (np.abs(samples.means @ up - lowest) < 0.15)
    pts = samples.means[near]
    rng = np.random.default_rng(seed)
    n, d, _ = fit_plane(pts[rng.choice(len(pts), min(len(pts), 20000), replace=False)], rng)
    if n @ up < 0:
        n, d = -n, -d
    if n @ up < np.cos(np.radians(20)):
        raise InputError("the floor's normal is more than 20° from the cameras' up direction; the capture "
                         "is not upright or the floor is not flat")
    up = n
    walls = vertical(samples, up)
    below = float(samples.areas[walls & (samples.means @ up < d - 0.15)].sum() / max(samples.areas[walls].sum(), 1e-12))
    if below > 0.1:
        raise InputError(f"gaussians.ply: no floor found: {100 * below:.0f} % of the wall surfaces continue below the "
                         "lowest horizontal layer under the cameras, so that layer is furniture, not the floor; the "
                         "register needs a splat that includes the floor below the flight path")
    residual = np.abs(pts @ n - d)
    rms = float(np.sqrt(np.mean(residual[residual < 0.02] ** 2))) if (residual < 0.02).any() else float("nan")
    basis = plane_basis(up)
    theta = wall_angle(samples, up, basis)
    ex = np.cos(theta) * basis[0] + np.sin(theta) * basis[1]
    # keep the world's x where the world is already upright (synthetic scans: the identity)
    if abs(up[2]) > 0.99:
        wx = np.array([1.0, 0, 0]) - up[0] * up
        wx /= np.linalg.norm(wx)
        cands = [np.cos(k * np.pi / 2) * ex + np.sin(k * np.pi / 2) * np.cross(up, ex) for k in range(4)]
        ex = max(cands, key=lambda e: e @ wx)
    ey = np.cross(up, ex)
    R = np.stack([ex, ey, up])
    heights = centres @ up - d
    scale, source = metric_scale(params, centres, heights, synthetic)
    m = np.eye(4)
    m[:3, :3] = scale * R
    m[:3, 3] = -scale * np.array([0.0, 0.0, d])
    evidence = choice.evidence(floor)
    mine = choice.camera_floor == choice.floors.index(floor)
    evidence["capture_height_median"] = round(float(np.median(centres[mine] @ up - d)), 3)
    evidence["plane_offset_from_layer"] = round(float(d - lowest), 3)
    ux, uy, uz = (float(v) for v in up.round(9))
    frame = Frame(tuple(tuple(float(v) for v in row) for row in m.round(9)), float(scale), source,
                  (ux, uy, uz), int((residual < 0.02).sum()), rms, evidence)
    return frame, samples, centres
