"""bench/gpu_check.py's plumbing, without a GPU: --cpu-smoke runs every part tiny on the CPU,
and a part that fails is recorded while the others still run."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from tests.timing import scaled

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "bench" / "gpu_check.py"
PARTS = ["gsplat_build", "prepare", "tests", "depth", "train", "detect"]


def _run(tmp_path, *args) -> dict:
    out = tmp_path / "gpu.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), "--work", str(tmp_path / "work"), *args],
                          capture_output=True, text=True, timeout=scaled(300), cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    doc = json.loads(out.read_text())
    assert list(doc["parts"]) == PARTS
    for p in doc["parts"].values():
        assert p["status"] in ("ok", "failed", "skipped") and p["seconds"] >= 0
        assert p["status"] == "ok" or p["error"]
    assert {"torch", "torch_cuda", "cuda_available", "nvidia_smi", "python"} <= set(doc["machine"])
    assert doc["total_seconds"] > 0 and doc["environment"]["how"]
    assert sum(doc["counts"].values()) == len(PARTS)
    for name in PARTS:
        assert name in proc.stdout  # the table
    return doc


@pytest.mark.slow
def test_cpu_smoke_runs_every_part_and_records_a_failure(tmp_path):
    doc = _run(tmp_path, "--cpu-smoke", "--fail-part", "depth")
    parts = doc["parts"]
    assert doc["mode"] == "cpu-smoke"
    assert parts["depth"]["status"] == "failed" and "injected" in parts["depth"]["error"]
    assert parts["gsplat_build"]["status"] == "skipped"
    assert all(parts[k]["status"] == "ok" for k in ("prepare", "tests", "train", "detect")), parts
    assert parts["tests"]["skipped"] >= 2 and parts["tests"]["failed"] == 0  # the CUDA tests, skipped on the CPU
    assert parts["train"]["iterations"] == 5 and parts["train"]["psnr"] > 0 and parts["train"]["iterations_per_s"] > 0
    assert set(parts["detect"]["batches"]) == {"1", "4", "8"}
    assert all(r["images_per_s"] > 0 for r in parts["detect"]["batches"].values())


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the machine without CUDA")
def test_without_cuda_every_part_is_skipped(tmp_path):
    doc = _run(tmp_path)
    assert all(p["status"] == "skipped" and p["error"] == "no CUDA" for p in doc["parts"].values())
