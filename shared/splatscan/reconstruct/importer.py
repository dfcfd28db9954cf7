"""Import a reconstruction made elsewhere (INRIA 3DGS, gsplat, nerfstudio exports): a COLMAP
model + an INRIA-layout PLY (+ the images) become a scan directory, validated through
splatscan.scene's readers."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from splatscan.errors import FormatError, InputError
from splatscan.scene import read_colmap_model, read_ply
from splatscan.scene.scandir import ScanDir

FRAME_TOLERANCE = 1.0  # PLY vs sparse points: median offset in units of the points' spread


def find_model_dir(path: Path) -> Path:
    """A COLMAP model folder: ``path`` itself, or ``path/sparse/0``, or ``path/0``."""
    for cand in (path, path / "sparse" / "0", path / "0", path / "sparse"):
        if cand.is_dir() and any((cand / f"cameras.{e}").is_file() for e in ("bin", "txt")):
            return cand
    raise FormatError(path, "no COLMAP model here", expected="cameras/images/points3D (.bin or .txt) in DIR, "
                      "DIR/sparse/0 or DIR/0")


def check_same_frame(means: np.ndarray, points: np.ndarray, ply: Path) -> float:
    """Offset of the Gaussians' median from the SfM points' median, in units of the points'
    spread; refuses a PLY that lives in another world frame (e.g. a normalised one)."""
    if len(points) < 10 or len(means) == 0:
        return 0.0
    spread = float(np.median(np.linalg.norm(points - np.median(points, 0), axis=1))) or 1.0
    offset = float(np.linalg.norm(np.median(means, 0) - np.median(points, 0)) / spread)
    size_ratio = float(np.median(np.linalg.norm(means - np.median(means, 0), axis=1)) / spread)
    if offset > FRAME_TOLERANCE or not (0.2 < size_ratio < 5.0):
        raise FormatError(ply, f"the Gaussians are not in the COLMAP model's world frame (median offset "
                          f"{offset:.2f} and size ratio {size_ratio:.2f} relative to the SfM points)",
                          hint="export the PLY in the SfM frame (gsplat: normalize_world_space=False; "
                               "nerfstudio: undo dataparser_transforms.json), or pass --no-frame-check")
    return offset


def import_reconstruction(colmap: str | Path, ply: str | Path, out: str | Path, *, name: str,
                          classes: list[str], images: str | Path | None = None,
                          frame_check: bool = True) -> dict:
    colmap, ply, out = Path(colmap), Path(ply), Path(out)
    model_dir = find_model_dir(colmap)
    cams = read_colmap_model(model_dir)  # validates camera models
    if not cams:
        raise FormatError(model_dir, "the model has no registered images")
    if not ply.is_file():
        raise InputError(f"--ply {ply}: file not found")
    scene = read_ply(ply)  # validates the INRIA layout
    import pycolmap

    rec = pycolmap.Reconstruction(str(model_dir))
    pts = np.array([p.xyz for p in rec.points3D.values()], np.float64).reshape(-1, 3)
    offset = check_same_frame(scene.means.astype(np.float64), pts, ply) if frame_check else None
    files = [c.image_name for c in cams if c.image_name is not None]  # read_colmap_model names every image
    if images is not None:
        images = Path(images)
        missing = [f for f in files if not (images / f).is_file()]
        if missing:
            raise InputError(f"--images {images}: {len(missing)} of {len(cams)} registered images are missing, "
                             f"e.g. '{missing[0]}'")
    if out.exists() and any(out.iterdir()):
        raise InputError(f"--out {out}: folder is not empty; choose a new scan folder")
    scan = ScanDir.create(out, name, classes, extra={"import": {"colmap": str(model_dir), "ply": str(ply),
                                                                "images": str(images) if images else None}})
    try:
        scan.path_sparse.mkdir(parents=True)
        rec.write_binary(str(scan.path_sparse))
        shutil.copyfile(ply, scan.path_gaussians)
        if images is not None:
            for f in files:
                dst = scan.images_dir / f
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(images / f, dst)
        scan = ScanDir(out)
        views = scan.view_names  # validates view names through ScanDir
        n = len(scan.gaussians())
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    return {"scan": str(out), "views": len(views), "gaussians": n, "sh_degree": scene.sh_degree,
            "points3D": int(len(pts)), "images": images is not None, "frame_offset": offset}
