"""Procedural indoor scans with exact ground truth: scenes built from primitives, rendered by
exact ray casting, Gaussians sampled on the surfaces, and a seeded noisy 2D detector.

Public entries: ``generate_scan`` (a whole scan directory), ``scenes.build_scene`` (the scene,
its cameras and ``cast_rays``), ``detector_noise.NOISE_LEVELS``.
"""

from splatscan.synthetic.generate import generate_scan
from splatscan.synthetic.scenes import PRESETS, SIZES, SyntheticScene, build_scene

__all__ = ["PRESETS", "SIZES", "SyntheticScene", "build_scene", "generate_scan"]
