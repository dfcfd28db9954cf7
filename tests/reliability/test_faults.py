"""Faults on the live stack (real Redis, PostgreSQL, S3 endpoint, Celery worker processes):
a worker killed with SIGKILL half-way through detection and through codebook, Redis
restarted during a job, the workers' database connections terminated, the object store
down for a while. Each job ends succeeded with exactly one complete inventory, or failed
with a resumable state; none stays "running"."""

from __future__ import annotations

import time

import pytest
from stack import VISIBILITY_S, assert_one_complete_inventory, fabricated_archive, new_scan, restart_redis

pytestmark = pytest.mark.timeout(600)


def _start(client, auth, sid, **body) -> str:
    r = client.post(f"/v1/scans/{sid}/jobs", json=body, headers=auth)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def _nothing_finished(client, auth, sid, job_id, stage):
    """Mid-stage, the API shows the job running and no inventory (nothing half-made)."""
    job = client.get(f"/v1/jobs/{job_id}", headers=auth).json()
    assert job["status"] == "running"
    assert {r["stage"]: r["status"] for r in job["stage_runs"]}[stage] == "running"
    summary = client.get(f"/v1/scans/{sid}/assets/summary", headers=auth).json()
    assert summary["total"] == 0 and summary["job_id"] is None
    assert client.get(f"/v1/scans/{sid}/assets", headers=auth).json()["items"] == []
    assert client.get(f"/v1/scans/{sid}/result", headers=auth).status_code == 404


def _attempts(job, stage) -> int:
    return next(r["attempts"] for r in job["stage_runs"] if r["stage"] == stage)


@pytest.mark.parametrize("stage", ["detection", "codebook"])
def test_worker_killed_mid_stage_is_redelivered_and_completes_once(stage, live_stack, live_api, live_auth, tmp_path):
    client, _ = live_api
    with_masks = stage == "codebook"
    sid = new_scan(client, live_auth, fabricated_archive(tmp_path, with_masks=with_masks, with_gt=not with_masks))
    live_stack.arm(stage)
    body = {"to_stage": "codebook"} if with_masks else {
        "from_stage": "detection", "to_stage": "codebook",
        "params": {"detection": {"detector": "simulated", "seed": 1}}}
    job_id = _start(client, live_auth, sid, **body)
    live_stack.wait_paused(stage)
    paused_at = time.monotonic()
    _nothing_finished(client, live_auth, sid, job_id, stage)

    live_stack.kill_worker(stage)  # SIGKILL: no cleanup, no ack
    live_stack.forget_pause(stage)
    _nothing_finished(client, live_auth, sid, job_id, stage)
    # a supervisor restarts the worker; the unacknowledged task comes back after the
    # visibility timeout
    time.sleep(max(0.0, VISIBILITY_S + 0.5 - (time.monotonic() - paused_at)))
    live_stack.start_worker(stage)
    job = live_stack.wait_job(client, job_id, live_auth, timeout=150)
    assert job["status"] == "succeeded", (job["error"], job["stage_runs"])
    assert _attempts(job, stage) == 2, job["stage_runs"]
    assert_one_complete_inventory(live_stack, client, sid, job_id, live_auth)


def test_redis_restart_during_a_job(live_stack, live_api, live_auth, tmp_path):
    """A running stage finishes although the broker restarts under it; a queued message the
    restart lost (no persistence) is re-sent by the watchdog and its job completes too."""
    from splatscan.infra.watchdog import WatchdogConfig, sweep

    client, app = live_api
    sid_a = new_scan(client, live_auth, fabricated_archive(tmp_path, seed=1), "redis-a")
    sid_b = new_scan(client, live_auth, fabricated_archive(tmp_path, seed=2), "redis-b")
    live_stack.arm("codebook")
    job_a = _start(client, live_auth, sid_a, to_stage="codebook")
    live_stack.wait_paused("codebook")
    job_b = _start(client, live_auth, sid_b, to_stage="codebook")  # queued behind A: one codebook worker
    restart_redis()
    live_stack.release("codebook")
    a = live_stack.wait_job(client, job_a, live_auth, timeout=90)
    assert a["status"] == "succeeded", (a["error"], a["stage_runs"])
    assert_one_complete_inventory(live_stack, client, sid_a, job_a, live_auth)

    time.sleep(1.0)
    b = client.get(f"/v1/jobs/{job_b}", headers=live_auth).json()
    assert b["status"] == "queued", "job B's message should have been lost with the restart"
    report = sweep(live_stack.sessions, app.state.enqueuer, WatchdogConfig(queued_after_s=0.5))
    assert report.requeued == [(job_b, "codebook")] and report.failed == []
    b = live_stack.wait_job(client, job_b, live_auth, timeout=90)
    assert b["status"] == "succeeded", (b["error"], b["stage_runs"])
    assert_one_complete_inventory(live_stack, client, sid_b, job_b, live_auth)


def test_database_connections_dropped_mid_stage(live_stack, live_api, live_auth, tmp_path):
    client, _ = live_api
    sid = new_scan(client, live_auth, fabricated_archive(tmp_path, seed=3), "db-drop")
    live_stack.arm("codebook")
    job_id = _start(client, live_auth, sid, to_stage="codebook")
    live_stack.wait_paused("codebook")
    time.sleep(1.2)  # the heartbeat has a pooled connection open
    assert live_stack.terminate_worker_connections("codebook") >= 1
    live_stack.release("codebook")
    for _ in range(4):  # and again while it goes on
        live_stack.terminate_worker_connections("codebook")
        time.sleep(0.3)
    job = live_stack.wait_job(client, job_id, live_auth, timeout=90)
    assert job["status"] == "succeeded", (job["error"], job["stage_runs"])
    assert_one_complete_inventory(live_stack, client, sid, job_id, live_auth)


def test_object_store_down_for_a_while(live_stack, live_api, live_auth, tmp_path):
    """The store goes away before the stage publishes: the task is retried (transient
    error) until the store is back, then the job completes with one inventory."""
    client, _ = live_api
    sid = new_scan(client, live_auth, fabricated_archive(tmp_path, seed=4), "s3-down")
    live_stack.arm("codebook")
    job_id = _start(client, live_auth, sid, to_stage="codebook")
    live_stack.wait_paused("codebook")
    live_stack.moto.stop()
    try:
        live_stack.release("codebook")
        deadline = time.monotonic() + 60
        while True:  # a retry ran (and failed again) while the store was down
            job = client.get(f"/v1/jobs/{job_id}", headers=live_auth).json()
            if _attempts(job, "codebook") >= 2 or time.monotonic() > deadline:
                break
            time.sleep(0.3)
        assert _attempts(job, "codebook") >= 2, (job["stage_runs"], live_stack.log_tail())
        assert job["status"] == "running"
        assert client.get(f"/v1/scans/{sid}/assets/summary", headers=live_auth).json()["total"] == 0
    finally:
        live_stack.moto.start()
    job = live_stack.wait_job(client, job_id, live_auth, timeout=120)
    assert job["status"] == "succeeded", (job["error"], job["stage_runs"])
    assert_one_complete_inventory(live_stack, client, sid, job_id, live_auth)
