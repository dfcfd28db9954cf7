"""`splatscan run SCAN`: the embedded pipeline from the first missing stage, its printout,
CSV and report."""

import csv
import json
import subprocess
import sys

import fabricate

from tests.timing import scaled


def test_run_on_a_scan_directory(tmp_path):
    scan = fabricate.make_scan(tmp_path / "scan")
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "splatscan", "run", str(scan.root), "--out", str(out),
                           "--param", "codebook.tau_object=0.8", "--to", "codebook"],  # fabricated: no floor
                          capture_output=True, text=True, timeout=scaled(300))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "Asset inventory" in proc.stdout and "report:" in proc.stdout
    codebook = json.loads((out / "result" / "codebook.json").read_text())
    rows = list(csv.DictReader((out / "inventory.csv").open()))
    assert [int(r["asset_id"]) for r in rows] == [o["id"] for o in codebook["objects"]]
    assert (out / "report.html").stat().st_size > 10_000


def test_run_refuses_unclear_arguments(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "splatscan", "run"], capture_output=True, text=True,
                          timeout=scaled(120))
    assert proc.returncode == 2 and "--demo" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "splatscan", "run", str(tmp_path), "--param", "nodot=1"],
                          capture_output=True, text=True, timeout=scaled(120))
    assert proc.returncode == 2 and "STAGE.NAME=VALUE" in proc.stderr
