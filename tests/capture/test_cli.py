"""`splatscan ingest` from the command line: a clear refusal (exit 2) and a working run."""

import json
import subprocess
import sys

import numpy as np

from splatscan.capture.synthetic_video import write_video


def _run(*args):
    return subprocess.run([sys.executable, "-m", "splatscan", *args], capture_output=True, text=True, timeout=120)


def test_ingest_cli_refuses_and_ingests(tmp_path):
    rng = np.random.default_rng(0)
    flat = write_video((rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(2)), tmp_path / "flat.mp4")
    r = _run("ingest", str(flat), "--out", str(tmp_path / "s1"))
    assert r.returncode == 2 and "not a 2:1 equirectangular" in r.stderr and "Traceback" not in r.stderr
    pano = write_video((rng.integers(0, 255, (32, 64, 3), dtype=np.uint8) for _ in range(3)), tmp_path / "p.mp4",
                       fps=3)
    (tmp_path / "classes.txt").write_text("door\nexit sign\n")
    r = _run("ingest", str(pano), "--out", str(tmp_path / "s2"), "--size", "24", "--classes",
             str(tmp_path / "classes.txt"), "--name", "demo")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout[r.stdout.index("{"):])
    assert summary["frames"] == 3 and summary["views"] == 24
    doc = json.loads((tmp_path / "s2" / "scan.json").read_text())
    assert doc["name"] == "demo" and doc["classes"] == ["door", "exit sign"] and len(doc["rig"]["views"]) == 8
