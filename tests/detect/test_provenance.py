"""Detection runs report the SHA-256 of the model files they used (the job's reproducibility
record takes them from the summary)."""

import hashlib

from splatscan.detect.provenance import checkpoint_hashes
from splatscan.detect.run import DetectParams, run_detection


def test_summary_carries_checkpoint_hashes(scan, models):
    params = DetectParams(owlv2=str(models["owlv2"]), sam=str(models["sam"]), box_threshold=0.3)
    summary = run_detection(scan, params)
    sam_sha = hashlib.sha256(models["sam"].read_bytes()).hexdigest()
    assert summary["checkpoints"]["sam"] == sam_sha
    assert summary["checkpoints"] == checkpoint_hashes(models["owlv2"], models["sam"])
    # resuming (every view done) still records which models the masks came from
    again = run_detection(scan, params)
    assert again["processed"] == 0 and again["checkpoints"] == summary["checkpoints"]


def test_owlv2_hash_changes_with_its_weights(tmp_path, models):
    import shutil

    copy = tmp_path / "owl"
    shutil.copytree(models["owlv2"], copy)
    before = checkpoint_hashes(copy, models["sam"])["owlv2"]
    weights = next(p for p in copy.iterdir() if p.name in ("model.safetensors", "pytorch_model.bin"))
    data = bytearray(weights.read_bytes())
    data[-1] ^= 0xFF
    weights.write_bytes(bytes(data))
    assert checkpoint_hashes(copy, models["sam"])["owlv2"] != before
