"""Structure from motion with pycolmap (CPU): SIFT with the drone mask, the panorama rig
(all views of a frame share one pose), sequential or exhaustive matching, incremental or
global mapping. Writes ``SCAN/sparse/0`` with image names ``<view>.png``.

COLMAP groups rig images into frames by file name after the camera's prefix, so pycolmap
works on a workspace ``SCAN/colmap/`` whose ``images/c<k>/<frame>.png`` link to the scan's
``images/<frame>_c<k>.png``; the model is renamed back before it is written.
Everything runs offline: no loop detection or vocabulary tree (they download a file).
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from splatscan.capture.ingest import read_rig
from splatscan.capture.rig import Rig
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene.scandir import ScanDir

WORKSPACE = "colmap"
_IMAGE_EXT = (".png", ".jpg", ".jpeg")


@dataclass(frozen=True)
class SfmParams:
    matcher: str = "sequential"  # sequential | exhaustive
    mapper: str = "incremental"  # incremental | global
    overlap: int = 3  # sequential: frames matched after each frame (all views of both frames)
    max_num_features: int = 8192  # COLMAP's SIFT default
    max_image_size: int = 3200  # COLMAP's SIFT default
    peak_threshold: float = 0.0067  # COLMAP's SIFT default; lower it for low-contrast texture
    num_threads: int = -1  # -1: all cores
    min_model_size: int = 3  # registered frames (global) or images (incremental) to keep a model
    seed: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


def _link(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.symlink(os.path.relpath(src, dst.parent), dst)
    except OSError:  # filesystems without symlinks
        shutil.copyfile(src, dst)


def scan_images(scan: ScanDir) -> list[Path]:
    if not scan.images_dir.is_dir():
        raise InputError(f"{scan.root}: no images/ folder; run `splatscan ingest` first")
    files = sorted(p for p in scan.images_dir.rglob("*") if p.is_file() and p.suffix.lower() in _IMAGE_EXT)
    if not files:
        raise InputError(f"{scan.images_dir}: no .png/.jpg images")
    return files


def prepare_workspace(scan: ScanDir, rig: Rig | None) -> tuple[Path, dict[str, str], Path | None]:
    """Fill SCAN/colmap/images (and masks/). Returns (workspace, workspace name -> scan image
    name, mask folder or None)."""
    import cv2

    ws = scan.root / WORKSPACE
    if ws.exists():
        shutil.rmtree(ws)
    (ws / "images").mkdir(parents=True)
    names: dict[str, str] = {}
    drones = None
    if (scan.meta.extra or {}).get("drone_mask"):
        from splatscan.detect.drone import DroneMasks  # the scan.json "drone_mask" reader

        drones = DroneMasks(scan)
    mask_dir = ws / "masks" if drones is not None else None
    n_views = len(rig.views) if rig is not None else 0
    for path in scan_images(scan):
        rel = path.relative_to(scan.images_dir).as_posix()
        stem, ext = rel.rsplit(".", 1)
        if rig is not None:
            if "_c" not in stem or not stem.rsplit("_c", 1)[1].isdigit():
                raise InputError(f"{path}: not a rig view name '<frame>_c<k>' (the scan has a rig in scan.json)")
            frame, k = stem.rsplit("_c", 1)
            if int(k) >= n_views:
                raise InputError(f"{path}: view index {k} but the rig has {n_views} views")
            ws_name = f"c{int(k)}/{frame}.{ext}"
        else:
            ws_name = rel
        _link(path, ws / "images" / ws_name)
        names[ws_name] = rel
        drone = drones.path(stem) if drones is not None else None
        if drone is not None and mask_dir is not None:  # mask_dir is set when there are drone masks
            mask = cv2.imread(str(drone), cv2.IMREAD_GRAYSCALE)
            if mask is None:
                raise InputError(f"{drone}: drone mask unreadable")
            # COLMAP extracts features only where the mask is non-zero: invert "non-zero = drone"
            out = mask_dir / f"{ws_name}.png"
            out.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(out), np.where(mask > 0, 0, 255).astype(np.uint8))
    return ws, names, mask_dir


def _image_sizes(image_dir: Path, names) -> set[tuple[int, int]]:
    from PIL import Image

    sizes = set()
    for n in names:
        with Image.open(image_dir / n) as im:
            sizes.add(im.size)
    return sizes


def rig_config(rig: Rig):
    import pycolmap

    R0 = np.asarray(rig.views[0].cam_from_pano)
    cams = []
    for v in rig.views:
        cfg = pycolmap.RigConfigCamera()
        cfg.ref_sensor = v.index == 0
        cfg.image_prefix = f"c{v.index}/"
        if v.index != 0:
            rel = np.asarray(v.cam_from_pano) @ R0.T  # cam_k_from_cam_0 (pure rotation)
            cfg.cam_from_rig = pycolmap.Rigid3d(pycolmap.Rotation3d(rel), np.zeros(3))
        cams.append(cfg)
    config = pycolmap.RigConfig()
    config.cameras = cams
    return config


def _frame_pairs(db_path: Path, overlap: int) -> list[tuple[str, str]]:
    """Image-name pairs of every two frames at most ``overlap`` apart (frames in name order),
    all views of one against all views of the other."""
    import pycolmap

    with pycolmap.Database.open(str(db_path)) as db:
        names = [im.name for im in db.read_all_images()]
    by_frame: dict[str, list[str]] = {}
    for n in names:
        by_frame.setdefault(n.split("/", 1)[-1], []).append(n)
    frames = sorted(by_frame)
    pairs: list[tuple[str, str]] = []
    for i, fa in enumerate(frames):
        for fb in frames[i + 1:i + 1 + overlap]:
            pairs.extend((a, b) for a in by_frame[fa] for b in by_frame[fb])
    return pairs


def run_sfm(scan: ScanDir, params: SfmParams = SfmParams(), progress: ProgressFn = no_progress) -> dict:
    """SIFT -> matching -> mapping; writes sparse/0. Returns a summary dict."""
    if params.matcher not in ("sequential", "exhaustive"):
        raise InputError(f"--matcher {params.matcher!r}: expected sequential or exhaustive")
    if params.mapper not in ("incremental", "global"):
        raise InputError(f"--mapper {params.mapper!r}: expected incremental or global")
    rig = read_rig(scan)
    timings: dict[str, float] = {}
    t = time.perf_counter()
    ws, names, mask_dir = prepare_workspace(scan, rig)
    db_path = ws / "database.db"
    image_dir = ws / "images"
    progress(0.02, "extracting SIFT features")
    _extract_features(db_path, image_dir, names, mask_dir, rig, params)
    timings["features_s"] = time.perf_counter() - t

    t = time.perf_counter()
    progress(0.3, f"{params.matcher} matching")
    _match(ws, db_path, rig, params)
    timings["matching_s"] = time.perf_counter() - t

    t = time.perf_counter()
    progress(0.6, f"{params.mapper} mapping")
    recs = _map(ws, db_path, image_dir, rig, params)
    timings["mapping_s"] = time.perf_counter() - t
    if not recs:
        raise InputError(f"{scan.root}: SfM registered no model (too few matches: check the images' "
                         "texture and overlap, or try --matcher exhaustive)")
    rec = max(recs.values(), key=lambda r: r.num_reg_images())
    summary = write_model(scan, rec, names)
    summary.update({"models": len(recs), "views_total": len(names),
                    "timings_s": {k: round(v, 2) for k, v in timings.items()}, "params": params.to_dict()})
    summary["registered_fraction"] = round(summary["registered_views"] / max(len(names), 1), 4)
    progress(1.0, f"{summary['registered_views']}/{len(names)} views registered")
    return summary


def _extract_features(db_path: Path, image_dir: Path, names: dict[str, str], mask_dir: Path | None, rig: Rig | None,
                      params: SfmParams) -> None:
    """SIFT features of every workspace image into the database (the rig's views as its cameras)."""
    import pycolmap

    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = "PINHOLE"
    if rig is not None:
        f, cx, cy = rig.intrinsics
        reader.camera_params = f"{f},{f},{cx},{cy}"
    if mask_dir is not None:
        reader.mask_path = str(mask_dir)
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = params.num_threads
    extraction.max_image_size = params.max_image_size
    extraction.sift.max_num_features = params.max_num_features
    extraction.sift.peak_threshold = params.peak_threshold
    if rig is not None:
        mode = pycolmap.CameraMode.PER_FOLDER  # one camera per rig view (c<k>/)
    else:  # perspective images: one shared camera when they all have one size
        mode = pycolmap.CameraMode.SINGLE if len(_image_sizes(image_dir, names)) == 1 else pycolmap.CameraMode.AUTO
    pycolmap.extract_features(str(db_path), str(image_dir), camera_mode=mode,
                              reader_options=reader, extraction_options=extraction, device=pycolmap.Device.cpu)
    if rig is not None:
        with pycolmap.Database.open(str(db_path)) as db:
            pycolmap.apply_rig_config([rig_config(rig)], db)


def _match(ws: Path, db_path: Path, rig: Rig | None, params: SfmParams) -> None:
    """Exhaustive or sequential matching (a rig's sequence is one of frames, not images)."""
    import pycolmap

    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = params.num_threads
    if rig is not None:
        matching.rig_verification = True
        matching.skip_image_pairs_in_same_frame = True
    if params.matcher == "exhaustive":
        pycolmap.match_exhaustive(str(db_path), matching_options=matching, device=pycolmap.Device.cpu)
    elif rig is not None:
        # frames, not images, are the unit of the sequence: all views of nearby frames
        pairs_file = ws / "pairs.txt"
        pairs_file.write_text("".join(f"{a} {b}\n" for a, b in _frame_pairs(db_path, params.overlap)))
        pairing = pycolmap.ImportedPairingOptions()
        pairing.match_list_path = str(pairs_file)
        pycolmap.match_image_pairs(str(db_path), matching_options=matching, pairing_options=pairing,
                                   device=pycolmap.Device.cpu)
    else:
        sequential = pycolmap.SequentialPairingOptions()
        sequential.overlap = params.overlap
        sequential.loop_detection = False  # needs a vocabulary tree download
        pycolmap.match_sequential(str(db_path), matching_options=matching, pairing_options=sequential,
                                  device=pycolmap.Device.cpu)


def _map(ws: Path, db_path: Path, image_dir: Path, rig: Rig | None, params: SfmParams) -> dict:
    """Incremental or global mapping: {index: pycolmap.Reconstruction} (empty when none registered)."""
    import pycolmap

    out = ws / "models"
    out.mkdir(exist_ok=True)
    if params.mapper == "incremental":
        opts = pycolmap.IncrementalPipelineOptions()
        opts.num_threads = params.num_threads
        opts.random_seed = params.seed
        opts.min_model_size = params.min_model_size
        if rig is not None:
            opts.ba_refine_sensor_from_rig = False
            opts.ba_refine_focal_length = False
            opts.ba_refine_principal_point = False
            opts.ba_refine_extra_params = False
        return pycolmap.incremental_mapping(str(db_path), str(image_dir), str(out), opts)
    gopts = pycolmap.GlobalPipelineOptions()
    gopts.num_threads = params.num_threads
    gopts.random_seed = params.seed
    gopts.min_model_size = params.min_model_size
    if rig is not None:  # the virtual rig and intrinsics are exact
        m = gopts.mapper
        m.refine_sensor_from_rig = False
        m.rotation_averaging.refine_sensor_from_rig = False
        m.global_positioning.refine_sensor_from_rig = False
        m.bundle_adjustment.refine_sensor_from_rig = False
        m.bundle_adjustment.refine_focal_length = False
        m.bundle_adjustment.refine_extra_params = False
    gopts.mapper.global_positioning.use_gpu = False  # CPU wheels: avoid the GPU-fallback warnings
    gopts.mapper.bundle_adjustment.ceres.use_gpu = False
    return pycolmap.global_mapping(str(db_path), str(image_dir), str(out), gopts)


def write_model(scan: ScanDir, rec, names: dict[str, str]) -> dict:
    """Rename workspace images back to scan names, write sparse/0 and summarise."""
    import pycolmap

    for image in rec.images.values():
        image.name = names.get(image.name, image.name)
    sparse = scan.path_sparse
    if sparse.exists():
        shutil.rmtree(sparse)
    sparse.mkdir(parents=True)
    rec.write_binary(str(sparse))
    scan.__dict__.pop("cameras", None)
    frames = {im.name.rsplit("_c", 1)[0] for im in rec.images.values() if im.has_pose}
    return {"registered_views": int(rec.num_reg_images()), "registered_frames": len(frames),
            "points3D": int(rec.num_points3D()),
            "mean_reprojection_error_px": round(float(rec.compute_mean_reprojection_error()), 4),
            "mean_track_length": round(float(rec.compute_mean_track_length()), 3),
            "pycolmap": pycolmap.__version__}
