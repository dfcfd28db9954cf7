"""Synthetic 360° video: render equirect frames of a ray-castable scene and encode an MP4.

Any scene with ``.frames`` (each with ``name``, ``position`` [3], ``pano_from_world`` [3, 3])
and ``.cast_rays(origins [M, 3], dirs [M, 3]) -> {"rgb": [M, 3] float 0..1, ...}`` works:
``splatscan.synthetic.scenes.build_scene(...)`` or the small ``TexturedRoom`` below (an
analytic box room used by tests and benches). The true poses go to a JSON next to the video.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from splatscan.capture.rig import equirect_pixel_dirs


@dataclass(frozen=True)
class PanoFrame:
    name: str
    position: np.ndarray  # [3] world
    pano_from_world: np.ndarray  # [3, 3]


def _texture(rng: np.random.Generator, res: int = 256) -> np.ndarray:
    """Multi-scale colour noise [res, res, 3] in 0..1: corner-rich at every scale for SIFT."""
    import cv2

    tex = np.zeros((res, res, 3), np.float32)
    for cells, weight in ((4, 0.35), (16, 0.35), (64, 0.3)):
        small = rng.random((cells, cells, 3)).astype(np.float32)
        tex += weight * cv2.resize(small, (res, res), interpolation=cv2.INTER_CUBIC)
    return np.clip(tex, 0, 1)


class TexturedRoom:
    """An axis-aligned box room with textured walls and a few textured boxes inside, and a
    camera path along its length. World axes: x along the room, y down, z across."""

    def __init__(self, n_frames: int = 8, seed: int = 0, size=(8.0, 3.0, 4.0), step: float = 0.25,
                 n_boxes: int = 6, texels_per_m: float = 48.0):
        rng = np.random.default_rng(seed)
        half = np.asarray(size, np.float64) / 2
        # (lo, hi, texture index) per box; box 0 is the room itself, seen from inside
        self.boxes = [(-half, half)]
        for _ in range(n_boxes):
            c = rng.uniform(-half * [0.8, 0.2, 0.9], half * [0.8, 0.2, 0.9]) * [1, 0, 1] + [0, half[1] * 0.6, 0]
            c[2] = np.sign(c[2] or 1.0) * rng.uniform(0.55, 0.85) * half[2]
            e = rng.uniform(0.2, 0.45, 3)
            self.boxes.append((c - e, c + e))
        self.textures = [_texture(rng) for _ in range(6 * len(self.boxes))]
        self.texels_per_m = texels_per_m
        x0 = -step * (n_frames - 1) / 2
        # a gentle arc, not a line: a similarity alignment needs non-collinear centres
        self.frames = [PanoFrame(f"f{i:05d}", np.array([x0 + i * step, 0.2 * np.cos(0.5 * i), 0.5 * np.sin(0.6 * i)]),
                                 Rotation.from_euler("y", 5.0 * i, degrees=True).as_matrix())
                       for i in range(n_frames)]

    def _lookup(self, tex_ids: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
        res = self.textures[0].shape[0]
        out = np.zeros((len(s), 3), np.float32)
        si = np.mod(s * self.texels_per_m, res)
        ti = np.mod(t * self.texels_per_m, res)
        i0, j0 = np.floor(si).astype(int), np.floor(ti).astype(int)
        fs, ft = (si - i0)[:, None], (ti - j0)[:, None]
        i1, j1 = (i0 + 1) % res, (j0 + 1) % res
        for tid in np.unique(tex_ids):
            m = tex_ids == tid
            tx = self.textures[tid]
            a, b = tx[j0[m], i0[m]], tx[j0[m], i1[m]]
            c, d = tx[j1[m], i0[m]], tx[j1[m], i1[m]]
            out[m] = (a * (1 - fs[m]) + b * fs[m]) * (1 - ft[m]) + (c * (1 - fs[m]) + d * fs[m]) * ft[m]
        return out

    def cast_rays(self, origins: np.ndarray, dirs: np.ndarray) -> dict:
        o = np.asarray(origins, np.float64)
        d = np.asarray(dirs, np.float64)
        m = len(o)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / np.where(np.abs(d) < 1e-12, 1e-12, d)
            best_t = np.full(m, np.inf)
            best_obj = np.full(m, -1)
            best_axis = np.zeros(m, int)
            best_side = np.zeros(m, int)
            for b, (lo, hi) in enumerate(self.boxes):
                t1, t2 = (lo - o) * inv, (hi - o) * inv
                tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
                if b == 0:  # inside the room: exit face
                    t = tmax.min(axis=1)
                    axis = tmax.argmin(axis=1)
                else:
                    tn, tf = tmin.max(axis=1), tmax.min(axis=1)
                    t = np.where((tn <= tf) & (tn > 1e-6), tn, np.inf)
                    axis = tmin.argmax(axis=1)
                hit = t < best_t
                best_t[hit], best_obj[hit], best_axis[hit] = t[hit], b, axis[hit]
                best_side[hit] = (d[hit, axis[hit]] > 0).astype(int)
        p = o + best_t[:, None] * d
        uv_axes = np.array([[1, 2], [0, 2], [0, 1]])[best_axis]
        s = np.take_along_axis(p, uv_axes[:, :1], 1)[:, 0]
        t_ = np.take_along_axis(p, uv_axes[:, 1:], 1)[:, 0]
        tex_ids = best_obj * 6 + best_axis * 2 + best_side
        rgb = self._lookup(tex_ids, s, t_)
        return {"rgb": rgb, "t": best_t.astype(np.float32), "object_id": best_obj}


def render_equirect(scene, frame, width: int, chunk: int = 1 << 18) -> np.ndarray:
    """The equirect image [width/2, width, 3] uint8 of ``frame`` (pixel-centre rays)."""
    h = width // 2
    dirs_pano = equirect_pixel_dirs(width, h).reshape(-1, 3)
    dirs_world = dirs_pano @ np.asarray(frame.pano_from_world, np.float64)  # R^T d, row-wise
    origin = np.asarray(frame.position, np.float64)
    out = np.empty((len(dirs_world), 3), np.float32)
    for s in range(0, len(dirs_world), chunk):
        d = dirs_world[s:s + chunk]
        out[s:s + chunk] = scene.cast_rays(np.broadcast_to(origin, d.shape), d)["rgb"]
    return (np.clip(out, 0, 1) * 255 + 0.5).astype(np.uint8).reshape(h, width, 3)


def poses_json(frames) -> dict:
    """True poses keyed by the frame names ingestion gives video frame i ("f%05d")."""
    from splatscan.capture.sources import frame_name

    return {"frames": [{"index": i, "name": frame_name(i), "scene_name": f.name,
                        "position": np.asarray(f.position, float).tolist(),
                        "pano_from_world": np.asarray(f.pano_from_world, float).tolist()}
                       for i, f in enumerate(frames)]}


def write_video(frames_rgb, path: str | Path, fps: float = 3.0, codec: str = "libx264", crf: int = 12) -> Path:
    """Encode an iterable of [H, W, 3] uint8 frames as an MP4 with PyAV (one frame every 1/fps s)."""
    from fractions import Fraction

    import av

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), mode="w") as container:
        rate = Fraction(fps).limit_denominator(1000)
        stream: av.VideoStream | None = None
        for rgb in frames_rgb:
            if stream is None:
                h, w = rgb.shape[:2]
                added = container.add_stream(codec, rate=rate)
                assert isinstance(added, av.VideoStream), f"{codec} is not a video codec"
                stream = added
                stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
                if codec == "libx264":
                    stream.options = {"crf": str(crf), "preset": "fast"}
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")):
                container.mux(packet)
        if stream is not None:
            for packet in stream.encode():
                container.mux(packet)
    return path


def make_synthetic_video(scene, path: str | Path, width: int = 1024, fps: float = 3.0,
                         max_frames: int | None = None, progress=None) -> dict:
    """Render ``scene.frames`` as an equirect MP4 at ``path`` and write the true poses to
    ``<path>.poses.json`` (frame k of the video is ``scene.frames[k]``)."""
    frames = list(scene.frames)[:max_frames]

    def gen():
        for i, f in enumerate(frames):
            if progress:
                progress(i / len(frames), f.name)
            yield render_equirect(scene, f, width)

    write_video(gen(), path, fps=fps)
    poses_path = Path(str(path) + ".poses.json")
    doc = poses_json(frames)
    doc["fps"] = fps
    poses_path.write_text(json.dumps(doc))
    return {"video": str(path), "poses": str(poses_path), "frames": len(frames), "width": width}


def pad_mp4(path: str | Path, total_bytes: int, seed: int = 0) -> Path:
    """Grow an MP4 to ``total_bytes`` with a top-level ``free`` box (ISO/IEC 14496-12: free
    space every reader skips), so a tiny synthetic video spans several 5 MiB upload parts and
    still decodes exactly as before. The box holds seeded random bytes: parts swapped or lost
    on the way change the file's checksum."""
    path = Path(path)
    pad = total_bytes - path.stat().st_size
    if pad == 0:
        return path
    if pad < 8:
        raise ValueError(f"{path}: cannot pad by {pad} bytes (a box takes at least 8)")
    wide = pad > 0xFFFFFFFF
    header = (struct.pack(">I4sQ", 1, b"free", pad) if wide else struct.pack(">I4s", pad, b"free"))
    with open(path, "ab") as f:
        f.write(header)
        left, rng = pad - len(header), np.random.default_rng(seed)
        while left > 0:
            n = min(left, 8 << 20)
            f.write(rng.bytes(n))
            left -= n
    return path
