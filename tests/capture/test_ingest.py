"""Ingestion: refusals, timestamp sampling, rig and drone mask written into the scan."""


import cv2
import numpy as np
import pytest

from splatscan.capture.ingest import IngestParams, run_ingestion
from splatscan.capture.rig import Rig
from splatscan.capture.synthetic_video import write_video
from splatscan.errors import InputError
from splatscan.scene import ScanDir

P = IngestParams(size=32)


def _frames(n, w=128, h=64):
    """Frames whose mean brightness encodes their index (10 * i + 20)."""
    rng = np.random.default_rng(0)
    for i in range(n):
        img = np.full((h, w, 3), 10 * i + 20, np.uint8)
        img[::8, ::8] = rng.integers(0, 255, (h // 8 + (h % 8 > 0), w // 8 + (w % 8 > 0), 3))
        yield img


def test_refuses_non_equirect_video(tmp_path):
    video = write_video(_frames(3, 96, 64), tmp_path / "flat.mp4", fps=5)
    with pytest.raises(InputError, match="not a 2:1 equirectangular"):
        run_ingestion(video, tmp_path / "scan", P)
    assert not (tmp_path / "scan").exists()


def test_refuses_unreadable_and_empty_files(tmp_path):
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    with pytest.raises(InputError, match="empty"):
        run_ingestion(empty, tmp_path / "s1", P)
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(np.random.default_rng(0).integers(0, 255, 4096, dtype=np.uint8).tobytes())
    with pytest.raises(InputError, match="not a readable video"):
        run_ingestion(junk, tmp_path / "s2", P)
    with pytest.raises(InputError, match="no such video"):
        run_ingestion(tmp_path / "missing.mp4", tmp_path / "s3", P)
    (tmp_path / "nothing").mkdir()
    with pytest.raises(InputError, match="no images"):
        run_ingestion(tmp_path / "nothing", tmp_path / "s4", P)
    assert not any((tmp_path / s).exists() for s in ("s1", "s2", "s3", "s4"))


def test_refuses_existing_scan_and_mixed_folder(tmp_path):
    video = write_video(_frames(2), tmp_path / "v.mp4", fps=2)
    run_ingestion(video, tmp_path / "scan", P)
    with pytest.raises(InputError, match="already holds"):
        run_ingestion(video, tmp_path / "scan", P)
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    cv2.imwrite(str(mixed / "a.png"), np.zeros((32, 64, 3), np.uint8))
    cv2.imwrite(str(mixed / "b.png"), np.zeros((32, 48, 3), np.uint8))
    with pytest.raises(InputError, match="mixes"):
        run_ingestion(mixed, tmp_path / "s5", P)


def test_video_frames_chosen_by_timestamp_with_rig_and_drone_mask(tmp_path):
    video = write_video(_frames(20), tmp_path / "pano.mp4", fps=10, crf=0)
    mask = np.zeros((64, 128), np.uint8)
    mask[56:] = 255  # the drone hangs below the camera: the bottom rows of the panorama
    cv2.imwrite(str(tmp_path / "drone.png"), mask)
    steps = []
    params = IngestParams(fps=2.5, size=32, drone_mask=str(tmp_path / "drone.png"), name="t", classes=("door",))
    summary = run_ingestion(video, tmp_path / "scan", params, lambda f, m="": steps.append(f))
    assert summary["frames"] == 5 and summary["views"] == 40 and summary["drone_mask"]
    scan = ScanDir(tmp_path / "scan")
    cap = scan.meta.extra["capture"]
    assert cap["frames"] == [f"f{i:05d}" for i in range(5)]
    assert np.allclose(cap["frame_times_s"], [0.0, 0.4, 0.8, 1.2, 1.6], atol=1e-6)
    # frame k is source frame 4k: its brightness says so
    for k in range(5):
        img = cv2.imread(str(scan.images_dir / f"f{k:05d}_c5.png"))
        assert img.shape == (32, 32, 3)
        assert abs(np.median(img) - (10 * 4 * k + 20)) <= 3
    rig = Rig.from_json(scan.meta.extra["rig"])
    assert len(rig.views) == 8 and rig.size == 32
    assert steps[-1] == 1.0 and all(a <= b for a, b in zip(steps, steps[1:], strict=False))
    # the mask lands in the downward views (pitch -35) and not in the upward ones
    from splatscan.detect.drone import DroneMasks

    drones = DroneMasks(scan)
    down = drones.get("f00003_c1", 32, 32)
    up = drones.get("f00003_c6", 32, 32)
    assert down is not None and down[-1, 12:20].all() and not down[:16].any()
    assert up is None or not up.any()


def test_folders_of_equirect_and_perspective_images(tmp_path):
    eq, persp = tmp_path / "eq", tmp_path / "persp"
    eq.mkdir()
    persp.mkdir()
    for i, img in enumerate(_frames(3)):
        cv2.imwrite(str(eq / f"pano {i}.jpg"), img)
        cv2.imwrite(str(persp / f"img{i}.png"), img[:, :48])
    s = run_ingestion(eq, tmp_path / "s_eq", P)
    assert s["kind"] == "equirect_folder" and s["views"] == 24
    assert (tmp_path / "s_eq" / "images" / "pano_0_c7.png").is_file()
    s = run_ingestion(persp, tmp_path / "s_p", P)
    assert s["kind"] == "perspective_folder" and s["views"] == 3
    scan = ScanDir(tmp_path / "s_p")
    assert "rig" not in scan.meta.extra
    assert cv2.imread(str(scan.images_dir / "img1.png")).shape == (64, 48, 3)
    with pytest.raises(InputError, match="equirectangular input only"):
        run_ingestion(persp, tmp_path / "s_p2", IngestParams(drone_mask=str(tmp_path / "x.png")))
