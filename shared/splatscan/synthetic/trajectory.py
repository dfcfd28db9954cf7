"""A drone trajectory: waypoints smoothed, resampled at a fixed step, jittered, with heading.

The panorama frame uses camera axes (x right, y down, z forward); at zero jitter z points
along the direction of travel and y straight down, so a virtual view k sees the world
through ``cam_from_pano[k] @ pano_from_world``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Frame:
    name: str  # "f0012"
    position: np.ndarray  # [3] world
    pano_from_world: np.ndarray  # [3, 3]


@dataclass(frozen=True)
class TrajectoryConfig:
    height: float = 1.5  # metres above the floor
    step: float = 0.3  # metres between timesteps
    lateral_jitter: float = 0.08  # metres, low-frequency
    height_jitter: float = 0.07
    yaw_jitter_deg: float = 6.0
    tilt_jitter_deg: float = 3.0  # roll and pitch


def _resample(points: np.ndarray, step: float) -> np.ndarray:  # [K, D] -> [N, D] (D = 2 or 3)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    n = max(2, int(s[-1] / step) + 1)
    q = np.arange(n) * step
    return np.stack([np.interp(q, s, points[:, k]) for k in range(points.shape[1])], axis=1)


def _smooth_polyline(points: np.ndarray, radius: float = 0.6) -> np.ndarray:
    """Round the corners: resample densely and low-pass, keeping the end points."""
    dense = _resample(points, 0.05)
    sigma = radius / 0.05 / 2
    out = np.stack([gaussian_filter1d(dense[:, k], sigma, mode="nearest") for k in range(points.shape[1])], axis=1)
    return out


def path_length(waypoints: np.ndarray) -> float:
    """Length of the waypoint polyline (3D where the waypoints carry a floor z)."""
    w = np.asarray(waypoints, np.float64)
    return float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum())


def pano_from_world_of(heading: np.ndarray) -> np.ndarray:
    """[3, 3] rotation whose rows are the panorama's x (right), y (down), z (forward) in world."""
    f = np.array([heading[0], heading[1], 0.0])
    f /= np.linalg.norm(f)
    right = np.array([f[1], -f[0], 0.0])
    down = np.array([0.0, 0.0, -1.0])
    return np.stack([right, down, f])


def make_trajectory(waypoints: np.ndarray, n_frames: int, rng: np.random.Generator, floor_z: float = 0.0,
                    cfg: TrajectoryConfig = TrajectoryConfig(), is_free=None) -> list[Frame]:
    """``waypoints`` [K, 2] xy, or [K, 3] xy + the floor's z under each waypoint (added to
    ``floor_z``; the camera then follows the floor, e.g. up a stair, and the step is measured in
    3D); the path is cut or extended (ping-pong) to ``n_frames`` steps."""
    path = _smooth_polyline(np.asarray(waypoints, np.float64))
    pts = _resample(path, cfg.step)
    while len(pts) < n_frames:  # fly back along the path (another pass), then forth again
        pts = np.concatenate([pts, pts[::-1][1:]])
    pts = pts[:n_frames]
    xy = pts[:, :2]
    floor = floor_z if pts.shape[1] == 2 else floor_z + pts[:, 2]
    n = len(xy)
    tangent = np.gradient(gaussian_filter1d(xy, 2.0, axis=0, mode="nearest"), axis=0)
    norm = np.linalg.norm(tangent, axis=1)
    for i in range(n):  # a turnaround has no direction of travel: keep the previous heading
        if norm[i] < 1e-6:
            tangent[i], norm[i] = (tangent[i - 1], 1.0) if i > 0 else (np.array([1.0, 0.0]), 1.0)
    tangent /= norm[:, None]
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)

    def lowpass(scale):
        return gaussian_filter1d(rng.normal(0, 1, n), 3.0, mode="nearest") * scale * 2.5

    lat = lowpass(cfg.lateral_jitter)
    pos = np.concatenate([xy + normal * lat[:, None],
                          (floor + cfg.height + lowpass(cfg.height_jitter))[:, None]], axis=1)
    if is_free is not None:  # never jitter into a wall
        bad = ~is_free(pos)
        pos[bad, :2] = xy[bad]
    yaw = np.radians(lowpass(cfg.yaw_jitter_deg))
    roll = np.radians(lowpass(cfg.tilt_jitter_deg))
    pitch = np.radians(lowpass(cfg.tilt_jitter_deg))
    frames = []
    for i in range(n):
        base = pano_from_world_of(tangent[i])
        jitter = Rotation.from_euler("zxy", [roll[i], pitch[i], yaw[i]]).as_matrix()  # in the pano frame
        frames.append(Frame(f"f{i:04d}", pos[i].copy(), jitter @ base))
    return frames
