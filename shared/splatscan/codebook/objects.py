"""The records the codebook steps pass between them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class MaskEntry:
    """One input mask after step 2A (or GAGA's selection)."""

    view: str
    mask_id: int  # the id in masks/<view>.json
    label: str
    score: float  # mask confidence c_m
    mean_depth: float  # mean of the mask's depth pixels (NaN: no valid depth)
    gaussians: np.ndarray  # [k] int32 sorted unique Gaussian indices G(m)
    rle: dict[str, Any] | None = None  # the input mask, kept to write the relabelled masks
    rim: np.ndarray | None = None  # [r] int32 inliers of the mask's boundary band, not in gaussians (mask_core)

    @property
    def weight(self) -> float:
        """The paper's mask weight (§3.2, 2C): confidence / mean depth; 0 without depth."""
        if not np.isfinite(self.mean_depth) or self.mean_depth <= 0:
            return 0.0
        return float(self.score) / float(self.mean_depth)


@dataclass
class CodebookObject:
    """One codebook entry: its label, its masks (indices into the MaskEntry list) and its
    Gaussians (sorted int64 indices into gaussians.ply)."""

    label: str
    masks: list[int]
    gaussians: np.ndarray  # [k] int64 sorted
    label_scores: dict[str, float] = field(default_factory=dict)
    confidence: float = 0.0
