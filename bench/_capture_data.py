"""The synthetic 360° video shared by bench/ingest.py and bench/sfm.py: the first frames of the
corridor preset (splatscan.synthetic), rendered equirectangular and encoded with PyAV. Cached
under ~/.cache/splatscan/bench/ (rendering is the slow part)."""

from __future__ import annotations

import json
from pathlib import Path

CACHE = Path.home() / ".cache" / "splatscan" / "bench"


def corridor_video(frames: int = 50, width: int = 1024, seed: int = 0, fps: float = 3.0) -> tuple[Path, dict]:
    from splatscan.capture.synthetic_video import make_synthetic_video
    from splatscan.synthetic.scenes import build_scene

    path = CACHE / f"corridor_s{seed}_{frames}f_{width}.mp4"
    poses = Path(str(path) + ".poses.json")
    if not (path.is_file() and poses.is_file()):
        scene = build_scene("corridor", "medium", seed)
        if len(scene.frames) < frames:
            raise SystemExit(f"the corridor 'medium' preset has {len(scene.frames)} frames < {frames}")
        print(f"rendering {frames} equirect frames at {width}x{width // 2} -> {path}", flush=True)
        make_synthetic_video(scene, path, width=width, fps=fps, max_frames=frames)
    return path, json.loads(poses.read_text())
