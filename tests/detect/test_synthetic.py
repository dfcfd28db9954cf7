"""Both detectors on the synthetic tiny scan (48 views of 96 px), when the generator is present."""

from __future__ import annotations

import shutil

import pytest

from splatscan.detect.run import DetectParams, run_detection
from splatscan.errors import InputError
from splatscan.scene.scandir import ScanDir

synthetic = pytest.importorskip("splatscan.synthetic.generate")


@pytest.fixture(scope="module")
def synth_base(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth") / "scan"
    synthetic.generate_scan(root, "corridor", "tiny", seed=0, contact_sheet=False)
    return root


@pytest.fixture
def synth(synth_base, tmp_path):
    dst = tmp_path / "scan"
    shutil.copytree(synth_base, dst)
    return dst


def test_simulated_detector_reproduces_and_reseeds(synth):
    s = ScanDir(synth)
    views = s.view_names
    made = {v: s.mask_path(v).read_text() for v in views}
    assoc = lambda v: (synth / "gt" / "association" / f"{v}.json").read_text()  # noqa: E731
    assoc_before = {v: assoc(v) for v in s.gt.test_views}
    summary = run_detection(synth, DetectParams(detector="simulated", noise="paper", seed=0, overwrite=True))
    assert summary["processed"] == len(views)
    assert all(s.mask_path(v).read_text() == made[v] for v in views)  # same seed: synth's own masks
    assert all(assoc(v) == assoc_before[v] for v in s.gt.test_views)
    run_detection(synth, DetectParams(detector="simulated", noise="paper", seed=1, overwrite=True))
    assert any(s.mask_path(v).read_text() != made[v] for v in views)
    changed = 0
    for v in s.gt.test_views:  # the association ground truth follows the new masks: same RLEs
        rles = {m.rle["counts"] for m in s.read_masks(v).masks}
        assert {m.rle["counts"] for m in s.gt.association(v).masks} <= rles
        changed += assoc(v) != assoc_before[v]
    assert changed > 0


def test_resume_follows_synth_settings(synth):
    """synth's masks are the simulated detector's at the scan's noise and seed: resuming with
    those settings skips them, anything else must not be mixed in."""
    s = ScanDir(synth)
    s.mask_path(s.view_names[0]).unlink()
    summary = run_detection(synth, DetectParams(detector="simulated", noise="paper", seed=0))
    assert summary["processed"] == 1 and summary["skipped"] == len(s.view_names) - 1
    with pytest.raises(InputError, match="other settings"):
        run_detection(synth, DetectParams(detector="simulated", noise="paper", seed=1))
    with pytest.raises(InputError, match="overwrite"):
        run_detection(synth, DetectParams(owlv2="owl", sam="sam.pth"))  # refused before any model is loaded


def test_owlv2_sam_on_synthetic_scan(synth, models):
    s = ScanDir(synth)
    s.write_cameras(list(s.cameras.values())[::6])  # 8 of the 48 views keep the test short
    s = ScanDir(synth)
    summary = run_detection(synth, DetectParams(owlv2=str(models["owlv2"]), sam=str(models["sam"]),
                                                box_threshold=0.4, batch=8, overwrite=True))
    assert summary["processed"] == len(s.view_names) == 8 and summary["masks"] > 0
    for v in s.view_names:
        vm = s.read_masks(v)  # validates size, labels and RLE against the camera
        cam = s.cameras[v]
        assert all(m.score >= 0.1 and m.decode().shape == (cam.height, cam.width) for m in vm.masks)
