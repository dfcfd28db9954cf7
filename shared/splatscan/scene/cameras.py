"""Pinhole cameras and COLMAP models (read and written through pycolmap)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg")
F64 = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole view. Pose is world-to-camera: x_cam = R @ x_world + t (COLMAP/OpenCV axes:
    x right, y down, z forward). Pixel (0, 0)'s top-left corner is the image origin, so the
    centre of pixel (i, j) is at (i + 0.5, j + 0.5)."""

    name: str  # view name, the image name without extension
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    R: F64  # [3, 3] world-to-camera rotation
    t: F64  # [3] world-to-camera translation
    image_name: str | None = None  # file name inside images/, e.g. "f0012_c3.png"

    @property
    def K(self) -> F64:  # [3, 3]
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], dtype=np.float64)

    @property
    def world_to_camera(self) -> F64:  # [4, 4]
        m = np.eye(4, dtype=np.float64)
        m[:3, :3] = self.R
        m[:3, 3] = self.t
        return m

    @property
    def center(self) -> F64:  # [3] camera centre in world
        return np.asarray(-np.asarray(self.R).T @ np.asarray(self.t), np.float64)

    def to_camera(self, points: npt.ArrayLike) -> F64:
        """World points [N, 3] to camera frame [N, 3]."""
        return np.asarray(points, np.float64) @ np.asarray(self.R, np.float64).T + np.asarray(self.t, np.float64)

    def project(self, points: npt.ArrayLike) -> tuple[F64, F64]:
        """World points [N, 3] -> (pixel coords [N, 2] (continuous), view-space depth z [N]).
        Points with z <= 0 get NaN pixel coordinates."""
        pc = self.to_camera(points)
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(z > 0, self.fx * pc[:, 0] / z + self.cx, np.nan)
            v = np.where(z > 0, self.fy * pc[:, 1] / z + self.cy, np.nan)
        return np.stack([u, v], axis=1), z

    def pixel_rays(self) -> tuple[F64, F64]:
        """(origin [3], unit directions [H, W, 3]) in world frame through pixel centres."""
        j, i = np.meshgrid(np.arange(self.height) + 0.5, np.arange(self.width) + 0.5, indexing="ij")
        d = np.stack([(i - self.cx) / self.fx, (j - self.cy) / self.fy, np.ones_like(i)], axis=-1)
        d = d @ np.asarray(self.R)  # camera -> world: R^T d, written row-wise
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return self.center, d

    def with_pose(self, R: npt.ArrayLike, t: npt.ArrayLike) -> Camera:
        return Camera(self.name, self.width, self.height, self.fx, self.fy, self.cx, self.cy,
                      np.asarray(R, np.float64), np.asarray(t, np.float64), self.image_name)


def view_name_of(image_name: str) -> str:
    """The view name of a COLMAP image name: the name without its extension."""
    p = Path(image_name)
    if p.suffix.lower() in IMAGE_EXTENSIONS:
        return image_name[: -len(p.suffix)]
    return image_name


def read_colmap_model(model_dir: str | Path) -> list[Camera]:
    """Read a COLMAP model (binary or text) into Cameras, in image-name order."""
    import pycolmap

    model_dir = Path(model_dir)
    if not model_dir.is_dir():
        raise FormatError(model_dir, "COLMAP model folder not found",
                          expected="sparse/0/ with cameras, images and points3D (.bin or .txt)")
    binary = all((model_dir / f"{n}.bin").is_file() for n in ("cameras", "images", "points3D"))
    text = all((model_dir / f"{n}.txt").is_file() for n in ("cameras", "images", "points3D"))
    if not (binary or text):
        present = sorted(p.name for p in model_dir.iterdir())
        raise FormatError(model_dir, f"incomplete COLMAP model (found {present})",
                          expected="cameras, images and points3D, all .bin or all .txt")
    try:
        rec = pycolmap.Reconstruction(str(model_dir))
    except Exception as exc:
        raise FormatError(model_dir, f"pycolmap could not read the model ({exc})") from exc
    cams: list[Camera] = []
    for image in rec.images.values():
        cam = rec.cameras[image.camera_id]
        model = cam.model.name if hasattr(cam.model, "name") else str(cam.model)
        p = [float(v) for v in cam.params]
        if model == "SIMPLE_PINHOLE":
            fx = fy = p[0]
            cx, cy = p[1], p[2]
        elif model == "PINHOLE":
            fx, fy, cx, cy = p[:4]
        else:
            raise FormatError(model_dir, f"camera {image.camera_id} of image '{image.name}' is {model}",
                              field="cameras.model", expected="PINHOLE or SIMPLE_PINHOLE (undistort first)")
        pose = image.cam_from_world() if callable(image.cam_from_world) else image.cam_from_world
        R = np.asarray(pose.rotation.matrix(), np.float64)
        t = np.asarray(pose.translation, np.float64).reshape(3)
        cams.append(Camera(view_name_of(image.name), int(cam.width), int(cam.height), fx, fy, cx, cy,
                           R, t, image.name))
    cams.sort(key=lambda c: c.name)
    return cams


def write_colmap_model(cameras: list[Camera], model_dir: str | Path, *, points: npt.ArrayLike | None = None,
                       colors: npt.ArrayLike | None = None, binary: bool = True) -> None:
    """Write Cameras (and optional 3D points [P, 3] with uint8 colours) as a COLMAP model.
    Cameras with identical intrinsics share one COLMAP camera."""
    import pycolmap

    model_dir = Path(model_dir)
    model_dir.mkdir(parents=True, exist_ok=True)
    rec = pycolmap.Reconstruction()
    intr_ids: dict[tuple[int, int, float, float, float, float], int] = {}
    for image_id, cam in enumerate(cameras, start=1):
        key = (cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy)
        if key not in intr_ids:
            cid = len(intr_ids) + 1
            pc = pycolmap.Camera(model="PINHOLE", width=cam.width, height=cam.height,
                                 params=[cam.fx, cam.fy, cam.cx, cam.cy], camera_id=cid)
            rec.add_camera_with_trivial_rig(pc)  # pycolmap >= 3.12: cameras and images sit in rigs and frames
            intr_ids[key] = cid
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(np.asarray(cam.R, np.float64)), np.asarray(cam.t, np.float64))
        name = cam.image_name or f"{cam.name}.png"
        image = pycolmap.Image(name=name, camera_id=intr_ids[key], image_id=image_id)
        rec.add_image_with_trivial_frame(image, pose)
    if points is not None:
        xyz = np.asarray(points, np.float64)
        cols = np.full((len(xyz), 3), 128, np.uint8) if colors is None else np.asarray(colors, np.uint8)
        for p, c in zip(xyz, cols, strict=False):
            rec.add_point3D(p, pycolmap.Track(), c)
    if binary:
        rec.write_binary(str(model_dir))
    else:
        rec.write_text(str(model_dir))
