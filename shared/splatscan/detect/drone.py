"""The drone-body region of each view (pixels showing the drone itself, set by ingestion),
which detection removes from every mask.

scan.json key ``"drone_mask"`` (optional), paths relative to the scan root:
- ``"drone_mask/all.png"``: one mask for every view (the drone sits at the same place in
  every perspective crop of the rig);
- ``"drone_mask/{view}.png"``: a template, ``{view}`` replaced by the view name; views whose
  file does not exist have no drone region;
- ``{"<view>": "path.png", ...}``: explicit files; views not listed have no drone region.
A mask PNG is single-channel (or RGB/RGBA, any channel counts) of the view's size; non-zero
pixels are drone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatscan.errors import FormatError
from splatscan.scene.scandir import ScanDir

KEY = "drone_mask"


class DroneMasks:
    def __init__(self, scan: ScanDir):
        self.scan = scan
        self.spec = (scan.meta.extra or {}).get(KEY)
        if self.spec is not None and not (isinstance(self.spec, str) or (
                isinstance(self.spec, dict) and all(isinstance(v, str) for v in self.spec.values()))):
            raise FormatError(scan.path_scan_json, f"is {self.spec!r}", field=KEY,
                              expected="a PNG path (may contain '{view}') or {view: PNG path}")
        self._cache: dict[Path, np.ndarray] = {}

    def path(self, view: str) -> Path | None:
        if self.spec is None:
            return None
        if isinstance(self.spec, dict):
            rel = self.spec.get(view)
            if rel is None:
                return None
            path = self.scan.root / rel
            if not path.is_file():
                raise FormatError(self.scan.path_scan_json, f"view '{view}' names {path}, which does not exist",
                                  field=f"{KEY}.{view}")
            return path
        if "{view}" in self.spec:
            path = self.scan.root / self.spec.replace("{view}", view)
            return path if path.is_file() else None
        path = self.scan.root / self.spec
        if not path.is_file():
            raise FormatError(self.scan.path_scan_json, f"names {path}, which does not exist", field=KEY)
        return path

    def get(self, view: str, width: int, height: int) -> np.ndarray | None:
        """bool [height, width] drone pixels of the view, or None when it has none."""
        path = self.path(view)
        if path is None:
            return None
        if path not in self._cache:
            from PIL import Image

            try:
                arr = np.asarray(Image.open(path))
            except Exception as exc:
                raise FormatError(path, f"cannot be read as an image ({exc})", expected="a mask PNG") from exc
            self._cache[path] = (arr.reshape(arr.shape[0], arr.shape[1], -1) != 0).any(axis=-1)
        mask = self._cache[path]
        if mask.shape != (height, width):
            raise FormatError(path, f"mask is {mask.shape[1]}x{mask.shape[0]}",
                              expected=f"view '{view}''s size {width}x{height}")
        return mask
