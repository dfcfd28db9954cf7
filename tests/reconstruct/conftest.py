import json

import pytest

from splatscan.capture.ingest import IngestParams, run_ingestion
from splatscan.capture.synthetic_video import TexturedRoom, make_synthetic_video
from splatscan.reconstruct.sfm import SfmParams, run_sfm
from splatscan.scene import ScanDir

N_FRAMES = 5


@pytest.fixture(scope="session")
def room_video(tmp_path_factory):
    """A 5-frame equirect MP4 of the analytic textured room, with its true poses."""
    root = tmp_path_factory.mktemp("room")
    make_synthetic_video(TexturedRoom(n_frames=N_FRAMES, seed=1), root / "room.mp4", width=512, fps=3.0)
    return root / "room.mp4", json.loads((root / "room.mp4.poses.json").read_text())


@pytest.fixture(scope="session")
def room_sfm(room_video, tmp_path_factory):
    """(scan, sfm summary, true poses): ingest at 160 px and pycolmap SfM with the rig."""
    video, poses = room_video
    root = tmp_path_factory.mktemp("room_scan") / "scan"
    run_ingestion(video, root, IngestParams(fps=3.0, size=160, name="room", classes=("door",)))
    scan = ScanDir(root)
    summary = run_sfm(scan, SfmParams(matcher="sequential", overlap=2, max_num_features=1024, num_threads=2))
    return ScanDir(root), summary, poses
