"""`splatscan serve` killed with SIGKILL in the middle of a stage and started again on the same
home: the job the dead server left `running` does not stay so. The new server enqueues it
again (its stage is taken over once the dead holder's heartbeat is stale) and its watchdog
thread fails, resumably, whatever stays silent past ``watchdog_stale_s``."""

import os
import signal
import sqlite3
import subprocess
import sys
import time

import fabricate
import httpx
from archives import tar_gz
from fixtures import free_port

from tests.timing import scaled

READY_S = 120  # the CLI imports torch and the pipeline before it listens: slow on a loaded machine
HEARTBEAT_S, STALE_S = 1, 30
END_MARGIN_S = 90  # the resumed stage's own run time on a loaded machine (2 cores, 4 agents)


def _log_tail(path, n=4000) -> str:
    return path.read_text(errors="replace")[-n:] if path.exists() else ""


class Serve:
    def __init__(self, tmp_path, home, env, name: str):
        self.port, self.log_path = free_port(), tmp_path / f"{name}.log"
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen([sys.executable, "-m", "splatscan", "serve", "--home", str(home), "--port",
                                      str(self.port)], env=env, stdout=self._log, stderr=subprocess.STDOUT)

    def client(self, token: str) -> httpx.Client:
        c = httpx.Client(base_url=f"http://127.0.0.1:{self.port}", headers={"Authorization": f"Bearer {token}"},
                         timeout=scaled(30))
        deadline = time.monotonic() + READY_S
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"serve exited {self.proc.returncode}:\n{_log_tail(self.log_path)}"
            try:
                if c.get("/health", timeout=5).status_code == 200:
                    return c
            except httpx.HTTPError:
                pass
            time.sleep(0.3)
        raise AssertionError(f"serve not ready after {READY_S} s:\n{_log_tail(self.log_path)}")

    def stop(self, sig=signal.SIGTERM) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=scaled(60))
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()


def _stored_status(home, job_id: str) -> tuple[str, str]:
    with sqlite3.connect(home / "splatscan.db") as db:
        job = db.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()[0]
        run = db.execute("SELECT status FROM stage_runs WHERE job_id = ? AND stage = 'codebook'", (job_id,)).fetchone()
    return job, run[0]


def test_a_job_left_running_by_a_killed_server_ends_after_the_restart(tmp_path):
    home = tmp_path / "home"
    env = {k: v for k, v in os.environ.items() if not k.startswith("SPLATSCAN_")}
    env.update(SPLATSCAN_DATABASE_URL=f"sqlite:///{home / 'splatscan.db'}", SPLATSCAN_API_KEY_PEPPER="serve-pepper",
               SPLATSCAN_HEARTBEAT_S=str(HEARTBEAT_S), SPLATSCAN_WATCHDOG_STALE_S=str(STALE_S))
    out = subprocess.run([sys.executable, "-m", "splatscan", "keys", "create", "--org", "acme"], env=env,
                         capture_output=True, text=True, check=True, timeout=scaled(120)).stdout
    token = next(w for w in out.split() if w.startswith("ssk_"))
    first = Serve(tmp_path, home, env, "first")
    try:
        c = first.client(token)
        sid = c.post("/v1/scans", json={"name": "crash", "classes": fabricate.CLASSES}).json()["id"]
        assert c.put(f"/v1/scans/{sid}/reconstruction",
                     content=tar_gz(fabricate.make_scan(tmp_path / "scan").root)).status_code == 200
        job_id = c.post(f"/v1/scans/{sid}/jobs", json={"from_stage": "codebook", "to_stage": "codebook"}).json()["id"]
        deadline = time.monotonic() + READY_S
        while c.get(f"/v1/jobs/{job_id}").json()["stage_runs"][0]["status"] != "running":
            assert time.monotonic() < deadline, _log_tail(first.log_path)
            time.sleep(0.05)
    finally:
        first.stop(signal.SIGKILL)  # its worker child dies with it (PR_SET_PDEATHSIG)
    assert _stored_status(home, job_id) == ("running", "running"), "the stage ended before the kill"

    second = Serve(tmp_path, home, env, "second")
    try:
        c = second.client(token)
        ready = time.monotonic()
        job = c.get(f"/v1/jobs/{job_id}").json()
        while job["status"] in ("queued", "running"):
            assert time.monotonic() - ready < STALE_S + END_MARGIN_S, \
                f"job still {job['status']} {STALE_S + END_MARGIN_S} s after the restart:\n{_log_tail(second.log_path)}"
            time.sleep(0.5)
            job = c.get(f"/v1/jobs/{job_id}").json()
        took = time.monotonic() - ready
        print(f"job ended {job['status']} {took:.1f} s after the restart")
        if job["status"] == "failed":
            assert "from_stage" in job["error"], job["error"]  # resumable, and says how
        else:
            assert job["status"] == "succeeded", job
            assert c.get(f"/v1/scans/{sid}/assets").json()["items"]
        # the scan is free again: a new job is accepted (not 409)
        r = c.post(f"/v1/scans/{sid}/jobs", json={"from_stage": "codebook", "to_stage": "codebook"})
        assert r.status_code == 202, r.text
    finally:
        second.stop()
    assert "left active by an earlier server" in second.log_path.read_text(errors="replace")
