"""A tiny end-to-end SfM: synthetic 360° video -> ingest -> pycolmap with the rig."""

import numpy as np
import pycolmap
import pytest

from splatscan.capture.ingest import read_rig
from splatscan.errors import InputError
from splatscan.reconstruct.align import compare_to_true_poses
from splatscan.reconstruct.sfm import SfmParams, run_sfm
from splatscan.scene import ScanDir


def test_rig_sfm_registers_views_and_matches_true_poses(room_sfm):
    scan, summary, poses = room_sfm
    assert summary["views_total"] == 40
    assert summary["registered_fraction"] >= 0.9
    assert summary["mean_reprojection_error_px"] < 1.0
    cams = list(scan.cameras.values())
    assert all(c.name.rsplit("_c", 1)[1].isdigit() for c in cams)  # names "<frame>_c<k>"
    assert all(c.image_name == f"{c.name}.png" for c in cams)
    err = compare_to_true_poses(cams, poses, read_rig(scan))
    assert err["rotation_error_deg_max"] < 2.0
    assert err["position_error_max_rel"] < 0.05
    # the 8 views of a frame share one pose: their centres coincide
    by_frame = {}
    for c in cams:
        by_frame.setdefault(c.name.rsplit("_c", 1)[0], []).append(c.center)
    spread = max(np.ptp(np.stack(v), axis=0).max() for v in by_frame.values())
    assert spread < 1e-6 * max(1.0, err["trajectory_length"] / err["scale"])
    rec = pycolmap.Reconstruction(str(scan.path_sparse))
    assert rec.num_rigs() == 1 and {cam.model.name for cam in rec.cameras.values()} == {"PINHOLE"}


def test_sfm_refuses_bad_options_and_missing_images(tmp_path):
    scan = ScanDir.create(tmp_path / "s", "s", ["door"])
    with pytest.raises(InputError, match="matcher"):
        run_sfm(scan, SfmParams(matcher="vocabtree"))
    with pytest.raises(InputError, match="no images"):
        run_sfm(scan, SfmParams())


def test_exhaustive_matching_and_global_mapper(room_sfm, tmp_path):
    import shutil

    scan, _, poses = room_sfm
    root = tmp_path / "g"
    (root / "images").mkdir(parents=True)
    shutil.copy(scan.path_scan_json, root / "scan.json")
    for p in scan.images_dir.glob("f0000[0-3]_c*.png"):  # 4 frames, 32 views
        shutil.copy(p, root / "images" / p.name)
    g = ScanDir(root)
    summary = run_sfm(g, SfmParams(matcher="exhaustive", mapper="global", max_num_features=1024, num_threads=2))
    assert summary["registered_views"] >= 29
    err = compare_to_true_poses(list(g.cameras.values()), poses, read_rig(g))
    assert err["rotation_error_deg_max"] < 2.0 and err["position_error_max_rel"] < 0.05


def test_workspace_links_rig_views_and_inverts_the_drone_mask(tmp_path):
    import cv2

    from splatscan.capture.ingest import IngestParams, run_ingestion
    from splatscan.capture.synthetic_video import write_video
    from splatscan.reconstruct.sfm import prepare_workspace

    rng = np.random.default_rng(0)
    video = write_video((rng.integers(0, 255, (64, 128, 3), dtype=np.uint8) for _ in range(2)), tmp_path / "v.mp4",
                        fps=3)
    body = np.zeros((64, 128), np.uint8)
    body[56:] = 255
    cv2.imwrite(str(tmp_path / "drone.png"), body)
    run_ingestion(video, tmp_path / "s", IngestParams(size=32, drone_mask=str(tmp_path / "drone.png")))
    scan = ScanDir(tmp_path / "s")
    ws, names, mask_dir = prepare_workspace(scan, read_rig(scan))
    assert names["c3/f00001.png"] == "f00001_c3.png" and len(names) == 16
    assert (ws / "images" / "c3" / "f00001.png").resolve() == (scan.images_dir / "f00001_c3.png").resolve()
    sift_mask = cv2.imread(str(mask_dir / "c1" / "f00000.png.png"), cv2.IMREAD_GRAYSCALE)
    drone = cv2.imread(str(scan.root / "drone_mask" / "c1.png"), cv2.IMREAD_GRAYSCALE)
    assert drone.any() and np.array_equal(sift_mask == 0, drone > 0)  # no features on the drone
    with pytest.raises(InputError, match="rig view name"):
        cv2.imwrite(str(scan.images_dir / "stray.png"), np.zeros((32, 32, 3), np.uint8))
        prepare_workspace(scan, read_rig(scan))
