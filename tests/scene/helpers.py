"""Tiny scan directories built by hand, for the scene tests."""

import numpy as np

from splatscan.scene import Camera, MaskRecord, ScanDir, ViewMasks


def tiny_cameras(n=3, w=32, h=24):
    return [Camera(f"f{i:04d}_c0", w, h, 30.0, 30.0, w / 2, h / 2, np.eye(3), np.array([0.1 * i, 0, 0]))
            for i in range(n)]


def tiny_scan(root, classes=("door", "window"), n=3):
    scan = ScanDir.create(root, "tiny", list(classes))
    scan.write_cameras(tiny_cameras(n), points=np.zeros((2, 3)))
    return scan


def square_mask(w=32, h=24, x0=4, y0=4, size=8):
    m = np.zeros((h, w), bool)
    m[y0:y0 + size, x0:x0 + size] = True
    return m


def masks_for(view, w=32, h=24, label="door"):
    return ViewMasks(view, w, h, [MaskRecord.from_mask(1, label, square_mask(w, h), 0.7),
                                  MaskRecord.from_mask(2, "window", square_mask(w, h, 6, 6, 3), 0.4)])
