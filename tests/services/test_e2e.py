"""End to end: a small synthetic scan submitted over REST, real Celery workers (one process
per stage, consuming their own queues on the real Redis), PostgreSQL, an S3 endpoint (moto)
reached through minio. The inventory the API lists must equal the codebook the workers wrote."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tarfile
import time
import uuid
from pathlib import Path

import pytest
import redis
from archives import tar_gz

from tests.timing import scaled

STAGES_RUN = ("detection", "codebook", "register", "checks", "evaluation")
ROOT = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def synthetic_scan(tmp_path_factory):
    from splatscan.synthetic import generate_scan

    root = tmp_path_factory.mktemp("e2e") / "scan"
    generate_scan(root, "corridor", "tiny", 0, "paper", contact_sheet=False)
    return root


@pytest.fixture
def e2e_settings(settings, s3_settings, tmp_path):
    prefix = f"e2e-{uuid.uuid4().hex[:8]}"
    return settings.model_copy(update={"storage": s3_settings, "queue_prefix": prefix,
                                       "broker_url": "redis://127.0.0.1:6379/0", "work_dir": tmp_path / "api-work",
                                       "max_upload_bytes": 256 * 1024 * 1024})


def _env(settings, work_dir: Path) -> dict:
    s = settings.storage
    env = {k: v for k, v in os.environ.items() if not k.startswith("SPLATSCAN_")}
    env.update({
        "SPLATSCAN_ENVIRONMENT": "test", "SPLATSCAN_DATABASE_URL": settings.database_url,
        "SPLATSCAN_DATABASE_SCHEMA": settings.database_schema, "SPLATSCAN_BROKER_URL": settings.broker_url,
        "SPLATSCAN_QUEUE_PREFIX": settings.queue_prefix, "SPLATSCAN_API_KEY_PEPPER": settings.api_key_pepper,
        "SPLATSCAN_WORK_DIR": str(work_dir), "SPLATSCAN_STORAGE__BACKEND": "s3",
        "SPLATSCAN_STORAGE__ENDPOINT": s.endpoint, "SPLATSCAN_STORAGE__ACCESS_KEY": s.access_key,
        "SPLATSCAN_STORAGE__SECRET_KEY": s.secret_key, "SPLATSCAN_STORAGE__BUCKET": s.bucket,
        "SPLATSCAN_STORAGE__REGION": s.region, "PYTHONUNBUFFERED": "1"})
    return env


@pytest.fixture
def workers(e2e_settings, tmp_path):
    """One worker process per stage, killed at teardown; their queues are removed from Redis."""
    procs, logs = [], []
    for stage in STAGES_RUN:
        log = open(tmp_path / f"{stage}.log", "w")
        logs.append(log)
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "splatscan", "worker", "--stage", stage, "--pool", "solo"], cwd=ROOT,
            env=_env(e2e_settings, tmp_path / f"work-{stage}"), stdout=log, stderr=subprocess.STDOUT))
    yield {s: tmp_path / f"{s}.log" for s in STAGES_RUN}
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=scaled(15))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    for log in logs:
        log.close()
    r = redis.Redis.from_url(e2e_settings.broker_url)
    for key in r.scan_iter(f"*{e2e_settings.queue_prefix}*"):
        r.delete(key)


def _wait_job(client, job_id, auth, logs, timeout=240):
    timeout = scaled(timeout)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{job_id}", headers=auth).json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return job
        time.sleep(1.0)
    tails = {s: p.read_text()[-2000:] for s, p in logs.items()}
    raise AssertionError(f"job still {job['status']} after {timeout}s: {job['stage_runs']}\n{tails}")


def test_synthetic_scan_through_rest_and_celery_workers(e2e_settings, sessions, synthetic_scan, workers, auth):
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    app = create_app(e2e_settings, sessions=sessions)  # the real Celery enqueuer (send_task by name)
    client = TestClient(app)
    meta = json.loads((synthetic_scan / "scan.json").read_text())
    sid = client.post("/v1/scans", json={"name": "e2e", "classes": meta["classes"]}, headers=auth).json()["id"]
    archive = tar_gz(synthetic_scan, only=("sparse", "gaussians.ply", "images", "gt"))
    r = client.put(f"/v1/scans/{sid}/reconstruction", content=archive, headers=auth)
    assert r.status_code == 200, r.text
    assert r.json()["has_gt"] and r.json()["masks"] == 0

    r = client.post(f"/v1/scans/{sid}/jobs", headers=auth,
                    json={"params": {"detection": {"detector": "simulated", "seed": 3}}})
    assert r.status_code == 202, r.text
    job = _wait_job(client, r.json()["id"], auth, workers)
    assert job["status"] == "succeeded", (job["error"], job["stage_runs"])
    assert [s["stage"] for s in job["stage_runs"]] == list(STAGES_RUN)
    assert all(s["status"] == "succeeded" and s["progress"] == 1.0 and s["duration_s"] > 0 for s in job["stage_runs"])
    repro = job["reproducibility"]["stages"]
    assert repro["detection"]["params"]["detector"] == "simulated" and repro["detection"]["seeds"]["seed"] == 3
    assert set(repro) == set(STAGES_RUN) and repro["codebook"]["packages"]["numpy"]

    # the inventory, page by page, equals the codebook.json in the result archive
    items, cursor = [], None
    while True:
        page = client.get(f"/v1/scans/{sid}/assets", headers=auth,
                          params={"sort": "id", "limit": 20, **({"cursor": cursor} if cursor else {})}).json()
        items += page["items"]
        if not (cursor := page["next_cursor"]):
            break
    res = client.get(f"/v1/scans/{sid}/result", headers=auth)
    with tarfile.open(fileobj=io.BytesIO(res.content)) as t:
        codebook = json.load(t.extractfile("result/codebook.json"))
        assert "result/metrics.json" in t.getnames()
    assert codebook["objects"], "the codebook found no objects"
    assert [(a["id"], a["label"], a["confidence"], a["center"]) for a in items] == \
        [(o["id"], o["label"], o["confidence"], o["center"]) for o in codebook["objects"]]
    metrics = client.get(f"/v1/scans/{sid}/evaluation", headers=auth).json()["metrics"]
    assert metrics["format"] == "splatscan-metrics/1" and "detection" in metrics
