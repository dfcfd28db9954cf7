"""The virtual perspective rig of a 360° camera (COLMAP's panorama default).

The panorama frame uses camera axes (x right, y down, z forward at yaw 0, pitch 0).
A ray d in the panorama frame has yaw = atan2(x, z), pitch = -atan2(y, hypot(x, z)).
View k of a frame sees the world through ``cam_from_pano[k] @ pano_from_world``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class VirtualView:
    index: int  # k in the view name "<frame>_c<k>"
    yaw_deg: float
    pitch_deg: float
    cam_from_pano: np.ndarray  # [3, 3]


def panorama_rotations(num_yaw: int = 4, pitches_deg: tuple[float, ...] = (-35.0, 35.0)) -> list[VirtualView]:
    """COLMAP's default: 4 yaws per pitch, yaws offset by half a step at positive pitch.
    With the defaults: yaw 0/90/180/270 at pitch -35 and 45/135/225/315 at +35 (8 views)."""
    views: list[VirtualView] = []
    for pitch in pitches_deg:
        offset = 360.0 / num_yaw / 2 if pitch > 0 else 0.0
        for i in range(num_yaw):
            yaw = i * 360.0 / num_yaw + offset
            R = Rotation.from_euler("XY", [-pitch, -yaw], degrees=True).as_matrix()
            views.append(VirtualView(len(views), yaw, pitch, R))
    return views


def pinhole_intrinsics(size: int, fov_deg: float = 90.0) -> tuple[float, float, float]:
    """(focal, cx, cy) of a square ``size`` x ``size`` view with horizontal FOV ``fov_deg``."""
    f = size / (2.0 * np.tan(np.radians(fov_deg) / 2.0))
    return float(f), size / 2.0, size / 2.0


def view_name(frame: str, k: int) -> str:
    return f"{frame}_c{k}"
