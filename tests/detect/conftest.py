"""Tiny OWLv2/SAM checkpoints (random weights, saved the way the real ones are distributed) and a
small scan of 64-128 px views, built once per test session."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from splatscan.detect.tiny import blob_image, make_tiny_scan
from splatscan.scene.scandir import ScanDir

CLASSES = ["door", "window", "exit sign", "fire extinguisher"]
# (view, width, height): square and non-square views, sizes 64-128 px
VIEWS = [("f0000_c0", 96, 96), ("f0000_c1", 128, 80), ("f0001_c0", 64, 112)]


@pytest.fixture(scope="session")
def models(tmp_path_factory) -> dict[str, Path]:
    from splatscan.detect.tiny import make_tiny_owlv2, make_tiny_sam

    root = tmp_path_factory.mktemp("models")
    owl = make_tiny_owlv2(root / "owlv2-tiny")
    sam = make_tiny_sam(root / "sam" / "sam_tiny.pth")
    return {"owlv2": owl, "sam": sam}


def _image(w: int, h: int, seed: int) -> np.ndarray:
    return blob_image(w, h, seed)


def make_scan(root: Path, views=VIEWS, classes=CLASSES, extra: dict | None = None) -> ScanDir:
    return make_tiny_scan(root, views, classes, extra=extra)


@pytest.fixture(scope="session")
def base_scan(tmp_path_factory) -> Path:
    return make_scan(tmp_path_factory.mktemp("scan") / "scan").root


@pytest.fixture
def scan(base_scan, tmp_path) -> Path:
    dst = tmp_path / "scan"
    shutil.copytree(base_scan, dst)
    return dst
