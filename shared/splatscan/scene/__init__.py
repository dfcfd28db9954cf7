"""Scene data: Gaussians (INRIA PLY), cameras (COLMAP), scan directories (docs/formats.md)."""

from splatscan.scene.cameras import Camera, read_colmap_model, write_colmap_model
from splatscan.scene.gaussians import SH_C0, GaussianScene, read_ply, write_ply
from splatscan.scene.masks import MaskRecord, ViewMasks, decode_rle, encode_rle
from splatscan.scene.scandir import GroundTruth, ScanDir

__all__ = [
    "SH_C0", "Camera", "GaussianScene", "GroundTruth", "MaskRecord", "ScanDir", "ViewMasks",
    "decode_rle", "encode_rle", "read_colmap_model", "read_ply", "write_colmap_model", "write_ply",
]
