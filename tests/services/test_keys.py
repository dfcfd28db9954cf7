"""Key listing (no secrets), revocation from the CLI and the API, and revocation that every
API process honours at once (two uvicorn workers, real Redis and PostgreSQL)."""

import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import httpx
from fixtures import PG_URL, free_port, new_key

from tests.timing import scaled

ROOT = Path(__file__).parents[2]
CLI = [sys.executable, "-m", "splatscan"]


def test_keys_are_listed_without_secrets_and_revoked_by_route(api, sessions):
    client, _ = api
    org = f"k-{uuid.uuid4().hex[:6]}"
    a, b = new_key(sessions, org), new_key(sessions, org)
    listed = client.get("/v1/keys", headers=a).json()["items"]
    assert len(listed) == 2 and all(set(k) == {"key_id", "name", "created_at", "revoked_at"} for k in listed)
    token_b = b["Authorization"].split()[1]
    assert token_b not in client.get("/v1/keys", headers=a).text
    key_b = token_b.split("_")[1]
    assert client.get("/v1/scans", headers=b).status_code == 200  # cached in this process now
    r = client.delete(f"/v1/keys/{key_b}", headers=a)
    assert r.status_code == 200 and r.json()["revoked_at"]
    assert client.get("/v1/scans", headers=b).status_code == 401
    other = new_key(sessions, f"k-{uuid.uuid4().hex[:6]}")
    assert client.delete(f"/v1/keys/{listed[0]['key_id']}", headers=other).status_code == 404


def test_a_revoked_key_is_refused_by_every_api_process_at_once(pg_schema, tmp_path):
    _, schema = pg_schema
    port = free_port()
    env = {**{k: v for k, v in os.environ.items() if not k.startswith("SPLATSCAN_")},
           "SPLATSCAN_ENVIRONMENT": "test", "SPLATSCAN_DATABASE_URL": PG_URL, "SPLATSCAN_DATABASE_SCHEMA": schema,
           "SPLATSCAN_BROKER_URL": "redis://127.0.0.1:6379/11", "SPLATSCAN_QUEUE_PREFIX": f"kr-{uuid.uuid4().hex[:8]}",
           "SPLATSCAN_STORAGE__ROOT": str(tmp_path / "objects"), "SPLATSCAN_WORK_DIR": str(tmp_path / "work"),
           "SPLATSCAN_API_KEY_PEPPER": "test-pepper", "SPLATSCAN_API_KEY_CACHE_S": "600"}
    made = subprocess.run(CLI + ["keys", "create", "--org", f"kr-{uuid.uuid4().hex[:6]}"], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=scaled(120))
    assert made.returncode == 0, made.stderr
    token = made.stdout.strip().splitlines()[-1]
    log = open(tmp_path / "uvicorn.log", "w")
    server = subprocess.Popen([sys.executable, "-m", "uvicorn", "services.api.app:app", "--host", "127.0.0.1",
                               "--port", str(port), "--workers", "2"], env=env, cwd=ROOT, stdout=log, stderr=log)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as client:
            deadline = time.monotonic() + 90
            while True:
                try:
                    if client.get("/health").status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                assert time.monotonic() < deadline, (tmp_path / "uvicorn.log").read_text()[-3000:]
                time.sleep(0.3)
            auth = {"Authorization": f"Bearer {token}"}
            # new connections spread over both processes; each caches the key for 600 s
            for _ in range(40):
                with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as fresh:
                    assert fresh.get("/v1/scans", headers=auth).status_code == 200
            time.sleep(1.0)  # both listeners subscribed
            revoked = subprocess.run(CLI + ["keys", "revoke", token.split("_")[1]], env=env, cwd=ROOT,
                                     capture_output=True, text=True, timeout=scaled(60))
            assert revoked.returncode == 0 and "did not answer" not in revoked.stdout, revoked.stdout + revoked.stderr
            time.sleep(0.3)
            codes = []
            for _ in range(15):  # under the per-address burst of refused keys (then 429s)
                with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as fresh:
                    codes.append(fresh.get("/v1/scans", headers=auth).status_code)
            assert set(codes) == {401}, codes
    finally:
        server.terminate()
        server.wait(20)
        log.close()
