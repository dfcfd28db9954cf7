"""`splatscan serve` and `splatscan keys create` as a user runs them: SQLite, a local folder,
in-process workers; a scan imported over HTTP gets its inventory."""

import os
import subprocess
import sys
import time

import fabricate
import httpx
from archives import tar_gz
from fixtures import free_port

from tests.timing import scaled

READY_S = 120  # the CLI imports torch and the pipeline before it listens: slow on a loaded machine
JOB_S = 300
REQUEST_S = 30  # one request; the stages run in a worker child, so the API itself answers fast


def _log_tail(path, n=4000) -> str:
    return path.read_text(errors="replace")[-n:] if path.exists() else ""


def _wait_ready(client: httpx.Client, server: subprocess.Popen, log_path) -> None:
    """Until GET /health answers 200; fails at once (with the server's log) if it exits."""
    deadline = time.monotonic() + READY_S
    while time.monotonic() < deadline:
        assert server.poll() is None, f"splatscan serve exited with {server.returncode}:\n{_log_tail(log_path)}"
        try:
            if client.get("/health", timeout=5).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise AssertionError(f"splatscan serve not ready after {READY_S} s:\n{_log_tail(log_path)}")


def test_serve_embedded(tmp_path):
    home = tmp_path / "home"
    env = {k: v for k, v in os.environ.items() if not k.startswith("SPLATSCAN_")}
    env.update(SPLATSCAN_DATABASE_URL=f"sqlite:///{home / 'splatscan.db'}", SPLATSCAN_API_KEY_PEPPER="serve-pepper")
    port = free_port()
    cli = [sys.executable, "-m", "splatscan"]
    key_out = subprocess.run(cli + ["keys", "create", "--org", "acme"], env=env, capture_output=True, text=True,
                             check=True, timeout=scaled(120)).stdout
    token = next(w for w in key_out.split() if w.startswith("ssk_"))
    log_path = tmp_path / "serve.log"
    log = open(log_path, "w")  # a file, not a pipe nobody reads while it runs (a full pipe blocks the server)
    server = subprocess.Popen(cli + ["serve", "--home", str(home), "--port", str(port)], env=env,
                              stdout=log, stderr=subprocess.STDOUT)
    try:
        c = httpx.Client(base_url=f"http://127.0.0.1:{port}", headers={"Authorization": f"Bearer {token}"},
                         timeout=REQUEST_S)
        _wait_ready(c, server, log_path)
        sid = c.post("/v1/scans", json={"name": "embedded", "classes": fabricate.CLASSES}).json()["id"]
        scan = fabricate.make_scan(tmp_path / "scan")
        assert c.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root)).status_code == 200
        job = c.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook"}).json()  # fabricated: no floor
        deadline = time.monotonic() + JOB_S
        while job["status"] in ("queued", "running"):
            assert time.monotonic() < deadline, f"job still {job['status']} after {JOB_S} s:\n{_log_tail(log_path)}"
            assert server.poll() is None, f"splatscan serve exited:\n{_log_tail(log_path)}"
            time.sleep(0.3)
            job = c.get(f"/v1/jobs/{job['id']}").json()
        assert job["status"] == "succeeded", job
        assets = c.get(f"/v1/scans/{sid}/assets").json()["items"]
        assert assets and {a["label"] for a in assets} <= set(fabricate.CLASSES)
        assert (home / "objects" / "scans" / sid / "results" / job["id"] / "codebook.json").is_file()
    finally:
        server.terminate()
        try:
            server.wait(timeout=scaled(60))
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        log.close()
    out = log_path.read_text(errors="replace")
    assert "keys create" in out  # the startup hint
    assert '"GET /health HTTP/1.1" 200' in out  # uvicorn's access log works (and holds no key)
    assert "Logging error" not in out and token not in out, out[-4000:]
