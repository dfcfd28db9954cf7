"""`splatscan serve` and `splatscan keys create` as a user runs them: SQLite, a local folder,
in-process workers; a scan imported over HTTP gets its inventory."""

import os
import subprocess
import sys
import time
from pathlib import Path

import httpx

import fabricate
from archives import tar_gz
from fixtures import free_port


def test_serve_embedded(tmp_path):
    home = tmp_path / "home"
    env = {k: v for k, v in os.environ.items() if not k.startswith("SPLATSCAN_")}
    env.update(SPLATSCAN_DATABASE_URL=f"sqlite:///{home / 'splatscan.db'}", SPLATSCAN_API_KEY_PEPPER="serve-pepper")
    port = free_port()
    cli = [sys.executable, "-m", "splatscan"]
    key_out = subprocess.run(cli + ["keys", "create", "--org", "acme"], env=env, capture_output=True, text=True,
                             check=True, timeout=120).stdout
    token = next(w for w in key_out.split() if w.startswith("ssk_"))
    server = subprocess.Popen(cli + ["serve", "--home", str(home), "--port", str(port)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        c = httpx.Client(base_url=f"http://127.0.0.1:{port}", headers={"Authorization": f"Bearer {token}"}, timeout=180)
        for _ in range(600):
            try:
                if c.get("/health").status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.2)
        sid = c.post("/v1/scans", json={"name": "embedded", "classes": fabricate.CLASSES}).json()["id"]
        scan = fabricate.make_scan(tmp_path / "scan")
        assert c.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root)).status_code == 200
        job = c.post(f"/v1/scans/{sid}/jobs", json={}).json()
        for _ in range(1200):
            job = c.get(f"/v1/jobs/{job['id']}").json()
            if job["status"] not in ("queued", "running"):
                break
            time.sleep(0.2)
        assert job["status"] == "succeeded", job
        assets = c.get(f"/v1/scans/{sid}/assets").json()["items"]
        assert assets and {a["label"] for a in assets} <= set(fabricate.CLASSES)
        assert (home / "objects" / "scans" / sid / "results" / job["id"] / "codebook.json").is_file()
    finally:
        server.terminate()
        try:
            out, _ = server.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            server.kill()
            out, _ = server.communicate()
    assert "keys create" in out  # the startup hint
