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


# -- equirectangular <-> ray geometry (COLMAP's panorama_sfm mapping) -------------------------

def equirect_from_dirs(dirs: np.ndarray, pano_w: int, pano_h: int) -> np.ndarray:
    """Panorama-frame directions [..., 3] -> continuous equirect pixel coords [..., 2] (u, v).
    Pixel (i, j)'s centre is at (i + 0.5, j + 0.5); yaw 0 is the image centre column."""
    d = np.asarray(dirs, np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    yaw = np.arctan2(x, z)
    pitch = -np.arctan2(y, np.hypot(x, z))
    u = (1.0 + yaw / np.pi) / 2.0 * pano_w
    v = (1.0 - 2.0 * pitch / np.pi) / 2.0 * pano_h
    return np.stack([u, v], axis=-1)


def dirs_from_equirect(uv: np.ndarray, pano_w: int, pano_h: int) -> np.ndarray:
    """Inverse of ``equirect_from_dirs``: pixel coords [..., 2] -> unit directions [..., 3]."""
    uv = np.asarray(uv, np.float64)
    yaw = (2.0 * uv[..., 0] / pano_w - 1.0) * np.pi
    pitch = (1.0 - 2.0 * uv[..., 1] / pano_h) * np.pi / 2.0
    c = np.cos(pitch)
    return np.stack([c * np.sin(yaw), -np.sin(pitch), c * np.cos(yaw)], axis=-1)


def equirect_pixel_dirs(pano_w: int, pano_h: int) -> np.ndarray:
    """Unit panorama-frame directions through every equirect pixel centre [H, W, 3]."""
    v, u = np.meshgrid(np.arange(pano_h) + 0.5, np.arange(pano_w) + 0.5, indexing="ij")
    return dirs_from_equirect(np.stack([u, v], axis=-1), pano_w, pano_h)


@dataclass(frozen=True)
class Rig:
    """The virtual pinhole rig of one panorama: square ``size`` views, horizontal FOV ``fov_deg``."""

    views: tuple[VirtualView, ...]
    size: int
    fov_deg: float = 90.0

    @classmethod
    def default(cls, num_views: int = 8, size: int = 768, fov_deg: float = 90.0) -> Rig:
        """8 views: COLMAP's 4 yaws x pitch (-35, +35); 4 views: 4 yaws at pitch 0;
        12 views: COLMAP 4.x's 'overlapping' preset (4 yaws x pitch -35, 0, +35)."""
        presets = {4: (0.0,), 8: (-35.0, 35.0), 12: (-35.0, 0.0, 35.0)}
        if num_views not in presets:
            from splatscan.errors import InputError
            raise InputError(f"--views {num_views}: supported rigs have 4, 8 or 12 views")
        if num_views == 12:  # COLMAP 4.x does not offset the yaws of its overlapping preset
            views: list[VirtualView] = []
            for pitch in presets[12]:
                for i in range(4):
                    R = Rotation.from_euler("XY", [-pitch, -i * 90.0], degrees=True).as_matrix()
                    views.append(VirtualView(len(views), i * 90.0, pitch, R))
            return cls(tuple(views), size, fov_deg)
        return cls(tuple(panorama_rotations(4, presets[num_views])), size, fov_deg)

    @property
    def intrinsics(self) -> tuple[float, float, float]:  # (focal, cx, cy)
        return pinhole_intrinsics(self.size, self.fov_deg)

    @property
    def K(self) -> np.ndarray:  # [3, 3]
        f, cx, cy = self.intrinsics
        return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1]], np.float64)

    def camera_rays(self) -> np.ndarray:
        """Unit camera-frame rays through every pixel centre of a view [size, size, 3]."""
        f, cx, cy = self.intrinsics
        j, i = np.meshgrid(np.arange(self.size) + 0.5, np.arange(self.size) + 0.5, indexing="ij")
        d = np.stack([(i - cx) / f, (j - cy) / f, np.ones_like(i)], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def remap_tables(self, pano_w: int, pano_h: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per view, the cv2.remap tables (map_x, map_y), float32 [size, size] each, that
        sample the view out of a ``pano_w`` x ``pano_h`` equirect image."""
        rays = self.camera_rays()
        tables = []
        for view in self.views:
            rays_pano = rays @ view.cam_from_pano  # row-wise cam_from_pano^T @ d
            uv = equirect_from_dirs(rays_pano, pano_w, pano_h) - 0.5
            tables.append((uv[..., 0].astype(np.float32), uv[..., 1].astype(np.float32)))
        return tables

    def to_json(self) -> dict:
        f, cx, cy = self.intrinsics
        return {"model": "PINHOLE", "width": self.size, "height": self.size,
                "fx": f, "fy": f, "cx": cx, "cy": cy, "fov_deg": self.fov_deg,
                "views": [{"index": v.index, "suffix": view_name("", v.index), "yaw_deg": v.yaw_deg,
                           "pitch_deg": v.pitch_deg, "cam_from_pano": np.asarray(v.cam_from_pano).tolist()}
                          for v in self.views]}

    @classmethod
    def from_json(cls, doc: dict, *, where: str = "scan.json rig") -> Rig:
        from splatscan.errors import FormatError
        try:
            views = tuple(VirtualView(int(v["index"]), float(v["yaw_deg"]), float(v["pitch_deg"]),
                                      np.asarray(v["cam_from_pano"], np.float64).reshape(3, 3))
                          for v in doc["views"])
            rig = cls(views, int(doc["width"]), float(doc["fov_deg"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise FormatError(where, f"malformed rig ({exc!r})", field="rig",
                              expected='{"width", "fov_deg", "views": [{"index", "yaw_deg", "pitch_deg", '
                                       '"cam_from_pano"}]}') from exc
        if int(doc["width"]) != int(doc.get("height", doc["width"])) or not views:
            raise FormatError(where, "rig views must be square and at least one", field="rig")
        return rig
