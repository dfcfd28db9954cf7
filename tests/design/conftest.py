"""A scan made by hand (a 6 m x 4 m room, cameras in it, a splat of its walls; a closed room
beyond its east wall that no view enters) with its register, and IFC helpers."""

from __future__ import annotations

import numpy as np
import pytest

from splatscan.register.ids import stable_global_id
from splatscan.register.model import Frame, OrientedBox, Register, RegisteredAsset, Room, Storey
from splatscan.scene import Camera, GaussianScene, ScanDir

CLASSES = ["door", "window", "fire extinguisher", "exit sign", "lamp", "fire alarm", "chair"]
ROOM = (6.0, 4.0, 2.6)
# the register's assets (building frame = world frame here): id, class, centre, size, yaw
ASSETS = [
    (1, "door", (0.04, 1.0, 1.05), (0.9, 0.08, 2.1), 90.0),
    (2, "door", (3.5, 0.04, 1.05), (0.9, 0.08, 2.1), 0.0),
    (3, "fire extinguisher", (5.9, 3.0, 0.6), (0.16, 0.16, 0.55), 0.0),
    (4, "exit sign", (3.0, 3.97, 2.3), (0.32, 0.05, 0.16), 0.0),  # the design has it 2 m west
    (5, "lamp", (1.5, 2.5, 2.5), (0.4, 0.4, 0.1), 0.0),
    (6, "chair", (4.5, 1.5, 0.45), (0.5, 0.5, 0.9), 0.0),  # the design has a fire alarm here
    (7, "window", (0.02, 3.0, 1.5), (1.0, 0.04, 1.0), 90.0),  # not in the design
]


def _plane(origin, u, v, nu, nv, step=0.04):
    a, b = np.meshgrid(np.arange(0, nu, step), np.arange(0, nv, step), indexing="ij")
    return np.asarray(origin) + a.reshape(-1, 1) * np.asarray(u) + b.reshape(-1, 1) * np.asarray(v)


def _splat() -> GaussianScene:
    w, d, h = ROOM
    x, y, z = np.eye(3)
    parts = [_plane((0, 0, 0), x, y, w, d), _plane((0, 0, h), x, y, w, d),
             _plane((0, 0, 0), x, z, w, h), _plane((0, d, 0), x, z, w, h),
             _plane((0, 0, 0), y, z, d, h), _plane((w, 0, 0), y, z, d, h),
             _plane((w + 3, 0, 0), y, z, d, h)]  # the far wall of the closed room beyond x = 6
    means = np.concatenate(parts)
    n = len(means)
    rot = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return GaussianScene.from_activated(means, np.full((n, 3), 0.02), rot, np.full(n, 0.9), np.full((n, 3), 0.5))


def _camera(name: str, center, yaw_deg: float) -> Camera:
    a = np.radians(yaw_deg)
    f = np.array([np.cos(a), np.sin(a), 0.0])
    r = np.array([np.sin(a), -np.cos(a), 0.0])
    R = np.stack([r, np.cross(f, r), f])
    return Camera(name, 64, 48, 32.0, 32.0, 32.0, 24.0, R, -R @ np.asarray(center, float), f"{name}.png")


def _register(scan_name: str) -> Register:
    assets = tuple(RegisteredAsset(i, label, 1.0, "L0", "L0-R01", c, None, OrientedBox(c, s, yaw),
                                   stable_global_id(scan_name, "asset", i), None)
                   for i, label, c, s, yaw in ASSETS)
    w, d, h = ROOM
    frame = Frame(tuple(map(tuple, np.eye(4))), 1.0, "synthetic-metres", (0.0, 0.0, 1.0), 1000, 0.001)
    room = Room("L0-R01", "L0", "L0-R01", ((0.0, 0.0), (w, 0.0), (w, d), (0.0, d)), w * d, h)
    return Register(scan_name, frame, (Storey("L0", 0, 0.0, h),), (room,), assets)


def make_hand_scan(root):
    """(scan root, result dir): the hand-made room's scan at ``root`` and its register beside it."""
    scan = ScanDir.create(root, "hand-room", CLASSES)
    cams = [_camera(f"v{k:02d}_{int(yaw)}", (cx, 2.0, 1.5), yaw)
            for k, cx in enumerate((1.5, 3.0, 4.5)) for yaw in range(0, 360, 45)]
    scan.write_cameras(cams)
    scan.write_gaussians(_splat())
    result = root.parent / "result"
    _register(scan.name).write(result)
    return root, result


@pytest.fixture(scope="session")
def hand_scan(tmp_path_factory):
    return make_hand_scan(tmp_path_factory.mktemp("design") / "scan")


def box_body(f, body, length, width, height):
    """A centred box representation (an extruded rectangle) in the file's units."""
    profile = f.createIfcRectangleProfileDef("AREA", None, None, float(length), float(width))
    position = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, -height / 2)), None, None)
    solid = f.createIfcExtrudedAreaSolid(profile, position, f.createIfcDirection((0.0, 0.0, 1.0)), float(height))
    return f.createIfcShapeRepresentation(body, "Body", "SweptSolid", [solid])
