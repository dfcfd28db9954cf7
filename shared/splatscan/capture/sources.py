"""Frame sources for ingestion: a 360° video (PyAV), or a folder of equirectangular or of
perspective images. Every source streams one frame at a time (memory stays bounded)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Protocol, cast

import numpy as np

from splatscan.errors import InputError

VIDEO_EXTENSIONS = (".mp4", ".mov", ".mkv", ".avi", ".insv", ".webm", ".m4v")
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp")
EQUIRECT_ASPECT_TOL = 0.01  # |w/h - 2| / 2


@dataclass(frozen=True)
class SourceFrame:
    name: str  # frame name, e.g. "f00012" (video) or the file stem (folder)
    rgb: np.ndarray  # [H, W, 3] uint8
    time_s: float | None  # presentation time in the video; None for images


def is_equirect(width: int, height: int) -> bool:
    return height > 0 and abs(width / height - 2.0) <= 2.0 * EQUIRECT_ASPECT_TOL


def frame_name(index: int) -> str:
    return f"f{index:05d}"


class StreamedVideo(Protocol):
    """A video read without a local file (the object store's ranged reader): its ``name``
    (e.g. ``video.mp4``), ``size`` in bytes and a seekable binary file object from ``open()``;
    ``str()`` names it in messages."""

    name: str
    size: int

    def open(self) -> BinaryIO: ...


def is_streamed(source: object) -> bool:
    return not isinstance(source, (str, Path)) and callable(getattr(source, "open", None))


def as_streamed(source: object) -> StreamedVideo | None:
    """``source`` when it is a ``StreamedVideo`` (``is_streamed``), else None."""
    return cast(StreamedVideo, source) if is_streamed(source) else None


class VideoSource:
    """Equirectangular frames of a video, chosen by timestamp at ``fps`` (robust to variable
    frame rate): the first decoded frame at or after each tick k / fps is kept. The video is a
    file, or a ``StreamedVideo`` decoded as it is read (no local copy)."""

    def __init__(self, path: str | Path | StreamedVideo, fps: float):
        import av

        video = as_streamed(path)
        streamed = video is not None
        self.path = Path(str(path))
        if fps <= 0:
            raise InputError(f"--fps must be positive, got {fps}")
        self.fps = float(fps)
        if not streamed and not self.path.is_file():
            raise InputError(f"{self.path}: video file not found")
        if (video.size if video is not None else self.path.stat().st_size) == 0:
            raise InputError(f"{self.path}: the file is empty (0 bytes)")
        try:
            self._file = video.open() if video is not None else None  # closed with the container
            self._container = av.open(self._file if streamed else str(self.path), "r")
        except (av.FFmpegError, OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{self.path}: not a readable video ({exc})") from exc
        if not self._container.streams.video:
            self._container.close()
            raise InputError(f"{self.path}: the file has no video stream")
        self._stream = self._container.streams.video[0]
        self.width = int(self._stream.codec_context.width)
        self.height = int(self._stream.codec_context.height)
        if not is_equirect(self.width, self.height):
            self._container.close()
            raise InputError(f"{self.path}: video is {self.width}x{self.height}, not a 2:1 equirectangular "
                             "360° video (export the stitched equirectangular MP4 from the camera's app)")
        dur = None
        if self._stream.duration is not None and self._stream.time_base is not None:
            dur = float(self._stream.duration * self._stream.time_base)
        elif self._container.duration is not None:
            dur = self._container.duration / 1e6
        self.duration_s = dur
        rate = self._stream.average_rate
        self.source_fps = float(rate) if rate else None

    def estimated_count(self) -> int | None:
        return None if self.duration_s is None else int(np.floor(self.duration_s * self.fps + 1e-6)) + 1

    def __iter__(self) -> Iterator[SourceFrame]:
        import av

        self._stream.thread_type = "AUTO"
        step = 1.0 / self.fps
        # half a source frame of slack, so a 3 fps pick from 30 fps lands on the nearest frame
        slack = 0.5 / self.source_fps if self.source_fps else 1e-6
        next_tick, index, first_time, decoded = 0.0, 0, None, 0
        try:
            for frame in self._container.decode(self._stream):
                decoded += 1
                if frame.time is None:
                    continue
                if first_time is None:
                    first_time = float(frame.time)
                t = float(frame.time) - first_time
                if t + slack < next_tick:
                    continue
                yield SourceFrame(frame_name(index), frame.to_ndarray(format="rgb24"), t)
                index += 1
                while next_tick <= t + slack:
                    next_tick += step
        except av.FFmpegError as exc:
            raise InputError(f"{self.path}: decoding failed after {decoded} frame(s) ({exc})") from exc
        finally:
            self._container.close()
            if self._file is not None:
                self._file.close()
        if index == 0:
            raise InputError(f"{self.path}: the video has no decodable frames")


_SAFE = re.compile(r"[^A-Za-z0-9_.\-]+")


def _image_files(folder: Path) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS)
    if not files:
        raise InputError(f"{folder}: no images found (looked for {', '.join(IMAGE_EXTENSIONS)})")
    return files


def read_rgb(path: Path) -> np.ndarray:
    """An image file as [H, W, 3] uint8 RGB, or InputError naming the file."""
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{path}: not a readable image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def safe_stem(path: Path) -> str:
    stem = _SAFE.sub("_", path.stem).strip("._") or "img"
    return stem


def image_size(path: Path) -> tuple[int, int]:
    from PIL import Image

    try:
        with Image.open(path) as im:
            return im.size
    except Exception as exc:  # PIL raises several types for broken files
        raise InputError(f"{path}: not a readable image ({exc})") from exc


def folder_kind(folder: Path) -> str:
    """'equirect' when every image is 2:1, 'perspective' when none is; refuses a mix."""
    files = _image_files(folder)
    flags = [is_equirect(*image_size(p)) for p in files]
    if all(flags):
        return "equirect"
    if not any(flags):
        return "perspective"
    bad = files[flags.index(False)] if flags[0] else files[flags.index(True)]
    raise InputError(f"{folder}: mixes equirectangular (2:1) and perspective images (e.g. {bad.name}); "
                     "put each kind in its own folder")


class ImageFolderSource:
    """The images of a folder in name order, one at a time. Frame names are the sanitised
    file stems (unique)."""

    def __init__(self, folder: str | Path, kind: str):
        self.folder = Path(folder)
        self.kind = kind
        self.files = _image_files(self.folder)
        names = [safe_stem(p) for p in self.files]
        dupes = {n for n in names if names.count(n) > 1}
        if dupes:
            raise InputError(f"{self.folder}: several images map to the frame name '{sorted(dupes)[0]}' "
                             "(same stem, different extension?)")
        self.names = names

    def estimated_count(self) -> int:
        return len(self.files)

    def __iter__(self) -> Iterator[SourceFrame]:
        for path, name in zip(self.files, self.names, strict=False):
            rgb = read_rgb(path)
            h, w = rgb.shape[:2]
            if self.kind == "equirect" and not is_equirect(w, h):
                raise InputError(f"{path}: {w}x{h} is not a 2:1 equirectangular image")
            yield SourceFrame(name, rgb, None)
