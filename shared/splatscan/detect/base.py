"""The Detector protocol every 2D detector implements, so later stages are agnostic of it."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from splatscan.scene.masks import ViewMasks


@runtime_checkable
class Detector(Protocol):
    """Produces the masks of one view. ``name`` goes into provenance records."""

    name: str

    def detect(self, view: str, image: np.ndarray | None, classes: list[str]) -> ViewMasks:
        """``image``: uint8 [H, W, 3] RGB (None for detectors that need no pixels, e.g. the
        simulated one). Returns masks whose labels are all in ``classes``."""
        ...


@runtime_checkable
class BatchDetector(Detector, Protocol):
    """A detector that also takes several views at once (one model pass for all of them)."""

    def detect_batch(self, views: list[str], images: list[np.ndarray],
                     classes: list[str] | None = None) -> list[ViewMasks]:
        """The masks of each of ``views``, whose uint8 [H, W, 3] RGB ``images`` are given."""
        ...
