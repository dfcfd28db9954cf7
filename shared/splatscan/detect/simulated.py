"""The simulated detector: noisy masks made from a synthetic scan's true instance masks.

It needs no pixels: it reads ``gt/instances/<view>.json`` and ``gt/depth/<view>.npy`` and
applies the seeded failure modes of ``splatscan.synthetic.detector_noise`` (the same code the
``splatscan synth`` command uses, so ``SimulatedDetector(scan, noise, seed)`` reproduces the
masks that ``synth --noise <noise> --seed <seed>`` wrote).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatscan.errors import InputError
from splatscan.scene import ScanDir, ViewMasks
from splatscan.synthetic.detector_noise import Instance, NoiseConfig, noise_config, noisy_masks, view_rng


class SimulatedDetector:
    """Implements ``splatscan.detect.base.Detector`` for scans with ground truth."""

    def __init__(self, scan_root: str | Path | ScanDir, noise: str | NoiseConfig = "paper", seed: int = 0):
        self.scan = scan_root if isinstance(scan_root, ScanDir) else ScanDir(scan_root)
        if not self.scan.has_gt:
            raise InputError(f"{self.scan.root}: the simulated detector needs ground truth (gt/objects.json, "
                             "gt/instances/); make the scan with `splatscan synth`")
        self.cfg = noise_config(noise)
        self.seed = int(seed)
        self.name = f"simulated-{self.cfg.name}-s{self.seed}"
        self.last_association: ViewMasks | None = None

    def detect(self, view: str, image: np.ndarray | None = None, classes: list[str] | None = None) -> ViewMasks:
        classes = list(classes) if classes else self.scan.classes
        gt = self.scan.gt.instances(view)
        depth = self.scan.gt.depth(view)
        if depth is None:
            raise InputError(f"{self.scan.root}: gt/depth/{view}.npy is missing; the simulated detector needs it")
        insts = [Instance(m.id, m.label, m.decode()) for m in gt.masks]
        res = noisy_masks(view, insts, depth, self.scan.classes, self.cfg, view_rng(self.seed, view, self.cfg.name))
        self.last_association = res.association
        if set(classes) != set(self.scan.classes):  # asked for fewer classes: drop the others
            keep = set(classes)
            res.masks.masks = [m for m in res.masks.masks if m.label in keep]
        return res.masks
