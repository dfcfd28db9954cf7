"""Ingestion: a 360° video or an image folder -> a scan directory with perspective views.

Equirectangular input (video or folder) is cut into the rig's virtual pinhole views
(``images/<frame>_c<k>.png``). What ingestion adds to scan.json (extra keys):

- ``"capture"``: {"kind": "video" | "equirect_folder" | "perspective_folder", "source": str,
  "fps": float | null, "frames": [frame, ...], "frame_times_s": [float | null, ...],
  "panorama_size": [w, h] | null}
- ``"rig"`` (equirect input only): ``Rig.to_json()`` — PINHOLE intrinsics shared by all views
  (width, height, fx, fy, cx, cy, fov_deg) and per view k its ``cam_from_pano`` [3x3]; view
  ``<frame>_c<k>`` sees the world through ``cam_from_pano[k] @ pano_from_world(frame)``.
- ``"drone_mask"`` (only with --drone-mask): {"<frame>_c<k>": "drone_mask/c<k>.png", ...}, the
  explicit per-view form that ``splatscan.detect.drone`` reads. The mask is fixed in the
  panorama frame, so one PNG per rig view k serves every frame: uint8, 255 = drone body,
  0 = scene. SfM extracts no features there; detection drops masks on it.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path, PurePath
from typing import cast

import numpy as np

from splatscan.capture.classes import DEFAULT_CLASSES
from splatscan.capture.rig import Rig, view_name
from splatscan.capture.sources import (
    ImageFolderSource,
    StreamedVideo,
    VideoSource,
    as_streamed,
    folder_kind,
    is_equirect,
    read_rgb,
)
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene.scandir import ScanDir

DRONE_MASK_DIR = "drone_mask"  # folder with c<k>.png per rig view
DRONE_MASK_KEY = "drone_mask"  # scan.json key read by splatscan.detect.drone


@dataclass(frozen=True)
class IngestParams:
    fps: float = 3.0  # the paper samples the 360° video at 3 fps
    size: int = 768  # side of each square virtual view (COLMAP's H/2 for a 1536-high panorama)
    views: int = 8  # 8 views per panorama (4 yaws x pitch -35/+35, COLMAP's panorama_sfm default)
    fov_deg: float = 90.0
    drone_mask: str | None = None  # equirect image, non-zero = drone body (fixed in the panorama)
    name: str | None = None  # scan name; default: the source's stem
    classes: tuple[str, ...] = tuple(DEFAULT_CLASSES)
    image_format: str = "png"  # png | jpg
    max_frames: int | None = None  # stop after this many frames (None: all)

    def __post_init__(self) -> None:
        object.__setattr__(self, "classes", tuple(self.classes))  # lists from JSON params
        if isinstance(self.drone_mask, str) and self.drone_mask.strip().lower() in ("", "none"):
            object.__setattr__(self, "drone_mask", None)

    def check(self) -> None:
        """The values' checks that need no input (also run when a job is submitted)."""
        if self.image_format not in ("png", "jpg"):
            raise InputError(f"image_format must be png or jpg, got {self.image_format!r}")
        if self.size < 16:
            raise InputError(f"--size {self.size}: views must be at least 16 pixels wide")
        if not self.fps > 0:
            raise InputError(f"--fps {self.fps}: expected a positive number of frames per second")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["classes"] = list(self.classes)
        return d


def _write_image(path: Path, rgb: np.ndarray, fmt: str) -> None:
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    flags = [cv2.IMWRITE_PNG_COMPRESSION, 3] if fmt == "png" else [cv2.IMWRITE_JPEG_QUALITY, 95]
    img = rgb if rgb.ndim == 2 else cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(path), img, flags):
        raise InputError(f"{path}: could not write the image")


class PanoramaSplitter:
    """Cuts equirect images into the rig's views; remap tables cached per panorama size."""

    def __init__(self, rig: Rig):
        self.rig = rig
        self._tables: dict[tuple[int, int], list] = {}

    def tables(self, w: int, h: int) -> list:
        if (w, h) not in self._tables:
            self._tables[(w, h)] = self.rig.remap_tables(w, h)
        return self._tables[(w, h)]

    def split(self, pano: np.ndarray, *, nearest: bool = False) -> list[np.ndarray]:
        """pano [H, W, C] or [H, W] -> one [size, size(, C)] image per rig view."""
        import cv2

        h, w = pano.shape[:2]
        interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
        return [cv2.remap(pano, mx, my, interp, borderMode=cv2.BORDER_WRAP) for mx, my in self.tables(w, h)]


def _drone_masks(path: str, splitter: PanoramaSplitter) -> list[np.ndarray]:
    import cv2

    p = Path(path)
    img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise InputError(f"--drone-mask {p}: not a readable image")
    h, w = img.shape
    if not is_equirect(w, h):
        raise InputError(f"--drone-mask {p}: {w}x{h} is not 2:1; draw the drone body on an equirectangular "
                         "frame of the video (non-zero = drone)")
    body = (img > 0).astype(np.uint8) * 255
    if not body.any():
        raise InputError(f"--drone-mask {p}: the mask is empty (no non-zero pixel)")
    return [m for m in splitter.split(body, nearest=True)]


def _open_source(source: Path | StreamedVideo, params: IngestParams):
    if not isinstance(source, Path):  # a StreamedVideo, decoded as it is read from the store: no local copy
        return VideoSource(source, params.fps), "video"
    if source.is_dir():
        kind = folder_kind(source)
        return ImageFolderSource(source, kind), f"{kind}_folder"
    if not source.exists():
        raise InputError(f"{source}: no such video file or folder")
    return VideoSource(source, params.fps), "video"


def run_ingestion(source: str | Path | StreamedVideo, scan_root: str | Path, params: IngestParams = IngestParams(),
                  progress: ProgressFn = no_progress) -> dict:
    """Decode ``source`` (a video file or folder, or a ``StreamedVideo`` read in ranges from
    the object store) and write a new scan at ``scan_root``. Returns a summary dict."""
    video = as_streamed(source)
    origin = video if video is not None else Path(cast("str | Path", source))
    params.check()
    src, kind = _open_source(origin, params)
    rig = Rig.default(params.views, params.size, params.fov_deg) if kind != "perspective_folder" else None
    splitter = PanoramaSplitter(rig) if rig else None
    if params.drone_mask and rig is None:
        raise InputError("--drone-mask applies to equirectangular input only (this folder holds perspective images)")

    scan_root = Path(scan_root)
    created_root = not scan_root.exists()
    existing = (scan_root / "scan.json").is_file()
    if existing:
        # a scan made beforehand (e.g. by the API with its name and classes) and not ingested yet
        scan = ScanDir(scan_root)
        if any(scan.images_dir.glob("*")) if scan.images_dir.is_dir() else False:
            raise InputError(f"{scan_root}: already holds an ingested scan (images/ is not empty); "
                             "choose another --out folder")
        if params.name:
            scan.meta.name = params.name
    else:
        if scan_root.exists() and any(scan_root.iterdir()):
            raise InputError(f"{scan_root}: folder is not empty; choose a new or empty --out folder")
        scan = ScanDir.create(scan_root, params.name or PurePath(origin.name).stem or "scan", list(params.classes))
    try:
        return _ingest(src, kind, rig, splitter, scan, origin, params, progress)
    except BaseException:
        # a refused or interrupted ingestion leaves no half-written scan behind
        for sub in ("images", DRONE_MASK_DIR):
            shutil.rmtree(scan_root / sub, ignore_errors=True)
        if created_root:
            shutil.rmtree(scan_root, ignore_errors=True)
        elif not existing:
            (scan_root / "scan.json").unlink(missing_ok=True)
        raise


def _ingest(src, kind: str, rig: Rig | None, splitter, scan: ScanDir, source: Path | StreamedVideo,
            params: IngestParams, progress: ProgressFn) -> dict:

    extra: dict = {}
    if rig is not None and params.drone_mask:
        masks = _drone_masks(params.drone_mask, splitter)
        for k, m in enumerate(masks):
            _write_image(scan.root / DRONE_MASK_DIR / f"c{k}.png", m, "png")

    ext = params.image_format
    frames: list[str] = []
    times: list[float | None] = []
    pano_size = None
    n_views = 0
    total = src.estimated_count()
    if params.max_frames is not None and total is not None:
        total = min(total, params.max_frames)
    t0 = time.perf_counter()
    progress(0.0, f"ingesting {source.name}")
    for frame in src:
        if params.max_frames is not None and len(frames) >= params.max_frames:
            break
        if rig is not None:
            h, w = frame.rgb.shape[:2]
            pano_size = pano_size or [w, h]
            if [w, h] != pano_size:
                raise InputError(f"{source}: frame {frame.name} is {w}x{h}, the first was "
                                 f"{pano_size[0]}x{pano_size[1]}; all panoramas must have one size")
            for k, view in enumerate(splitter.split(frame.rgb)):
                _write_image(scan.images_dir / f"{view_name(frame.name, k)}.{ext}", view, ext)
                n_views += 1
        else:
            _write_image(scan.images_dir / f"{frame.name}.{ext}", frame.rgb, ext)
            n_views += 1
        frames.append(frame.name)
        times.append(frame.time_s)
        frac = len(frames) / total if total else 0.0
        progress(min(frac, 0.99), f"frame {frame.name}")
    elapsed = time.perf_counter() - t0
    if not frames:
        raise InputError(f"{source}: no frames to ingest")

    extra["capture"] = {"kind": kind, "source": str(source), "fps": params.fps if kind == "video" else None,
                        "frames": frames, "frame_times_s": times, "panorama_size": pano_size,
                        "params": params.to_dict()}
    if rig is not None:
        extra["rig"] = rig.to_json()
        if params.drone_mask:  # the detection stage's explicit per-view form (splatscan.detect.drone)
            extra[DRONE_MASK_KEY] = {view_name(f, k): f"{DRONE_MASK_DIR}/c{k}.png"
                                     for f in frames for k in range(len(rig.views))}
    scan.meta.extra = {**(scan.meta.extra or {}), **extra}
    scan.save_meta()
    progress(1.0, f"{len(frames)} frames, {n_views} views")
    return {"kind": kind, "frames": len(frames), "views": n_views,
            "scan": str(scan.root), "seconds": round(elapsed, 3),
            "frames_per_s": round(len(frames) / max(elapsed, 1e-9), 3),
            "drone_mask": DRONE_MASK_KEY in extra}


def read_rig(scan: ScanDir) -> Rig | None:
    """The scan's rig (scan.json "rig"), or None for perspective input."""
    doc = (scan.meta.extra or {}).get("rig")
    return None if doc is None else Rig.from_json(doc, where=str(scan.path_scan_json))


def read_view_image(scan: ScanDir, image_name: str) -> np.ndarray:
    """[H, W, 3] uint8 of images/<image_name>."""
    return read_rgb(scan.images_dir / image_name)
