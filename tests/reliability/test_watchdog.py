"""The watchdog (splatscan.infra.watchdog): stale running stages fail with a resumable
state, lost queued stages are re-sent then failed, heartbeats stamp, and a late redelivery
of a job the watchdog failed does not run."""

from __future__ import annotations

import time
import uuid
from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from fixtures import PG_URL, RecordingEnqueuer, new_key


@pytest.fixture(scope="module")
def wd_sessions():
    """A schema of its own: a sweep looks at every active job."""
    from splatscan.infra.db import drop_schema, make_engine, make_session_factory, migrate

    schema = f"wd_{uuid.uuid4().hex[:10]}"
    engine = make_engine(PG_URL, schema)
    migrate(engine)
    yield make_session_factory(engine), schema
    engine.dispose()
    admin = make_engine(PG_URL)
    drop_schema(admin, schema)
    admin.dispose()


def _job(sessions, stages=("detection", "codebook"), running: str | None = "detection", beat_age_s: float = 0.0):
    from splatscan.infra.db import Job, Organisation, Scan, StageRun, utcnow

    now = utcnow()
    with sessions.begin() as s:
        org = Organisation(name=f"wd-{uuid.uuid4().hex[:8]}")
        s.add(org)
        s.flush()
        scan = Scan(org_id=org.id, name="wd", classes=["door"], has_reconstruction=True)
        s.add(scan)
        s.flush()
        job = Job(scan_id=scan.id, stages=list(stages), params={}, status="running" if running else "queued",
                  created_at=now - timedelta(seconds=beat_age_s))
        job.stage_runs = [StageRun(stage=st, position=i) for i, st in enumerate(stages)]
        if running:
            run = job.stage_runs[list(stages).index(running)]
            run.status, run.attempts = "running", 1
            run.started_at = run.heartbeat_at = now - timedelta(seconds=beat_age_s)
        s.add(job)
        s.flush()
        return job.id, scan.id, org.name


def _get(sessions, job_id):
    from sqlalchemy import select
    from sqlalchemy.orm import selectinload

    from splatscan.infra.db import Job

    with sessions() as s:
        return s.scalar(select(Job).options(selectinload(Job.stage_runs)).where(Job.id == job_id))


def test_stale_running_stage_fails_resumably_and_fresh_one_is_left_alone(wd_sessions, settings):
    from services.api.app import create_app
    from splatscan.infra.watchdog import WatchdogConfig, sweep

    sessions, schema = wd_sessions
    stale, sid, org = _job(sessions, beat_age_s=120)
    fresh, *_ = _job(sessions, beat_age_s=1)
    report = sweep(sessions, RecordingEnqueuer(), WatchdogConfig(stale_after_s=30))
    assert report.failed == [(stale, "detection")] and report.requeued == []
    job = _get(sessions, stale)
    assert job.status == "failed" and [r.status for r in job.stage_runs] == ["failed", "skipped"]
    assert "no heartbeat for 120 s" in job.error and '"from_stage": "detection"' in job.error
    assert _get(sessions, fresh).status == "running"

    # the API shows it, and the suggested resume is accepted
    app = create_app(settings.model_copy(update={"database_schema": schema}), enqueuer=RecordingEnqueuer(),
                     sessions=sessions)
    client = TestClient(app)
    auth = new_key(sessions, org)
    shown = client.get(f"/v1/jobs/{stale}", headers=auth).json()
    assert shown["status"] == "failed" and "resume with" in shown["stage_runs"][0]["error"]
    r = client.post(f"/v1/scans/{sid}/jobs", json={"from_stage": "detection", "to_stage": "codebook",
                                                   "params": {"detection": {"detector": "simulated"}}}, headers=auth)
    assert r.status_code == 202, r.text
    assert app.state.enqueuer.sent == [("detection", r.json()["id"])]


def test_lost_queued_stage_is_resent_then_failed(wd_sessions):
    from splatscan.infra.watchdog import WatchdogConfig, sweep

    sessions, _ = wd_sessions
    job_id, *_ = _job(sessions, running=None, beat_age_s=100)
    enq = RecordingEnqueuer()
    cfg = WatchdogConfig(queued_after_s=0.3, max_requeues=1)
    mine = lambda pairs: [p for p in pairs if job_id in p]  # noqa: E731 (other tests' jobs are active too)
    assert mine(sweep(sessions, enq, cfg).requeued) == [(job_id, "detection")]
    assert mine(enq.sent) == [("detection", job_id)]
    run = _get(sessions, job_id).stage_runs[0]
    assert run.requeues == 1 and "re-sent by the watchdog" in run.message
    assert mine(sweep(sessions, enq, cfg).requeued) == []  # waits queued_after_s again
    time.sleep(0.4)
    report = sweep(sessions, enq, cfg)
    assert mine(report.failed) == [(job_id, "detection")] and len(mine(enq.sent)) == 1
    job = _get(sessions, job_id)
    assert job.status == "failed" and "never started" in job.error and "from_stage" in job.error


def test_heartbeat_stamps_while_the_stage_runs(wd_sessions):
    from splatscan.infra.db import StageRun
    from splatscan.infra.watchdog import Heartbeat

    sessions, _ = wd_sessions
    job_id, *_ = _job(sessions, beat_age_s=600)
    run_id = _get(sessions, job_id).stage_runs[0].id
    with sessions() as s:
        before = s.get(StageRun, run_id).heartbeat_at
    with Heartbeat(sessions, run_id, every_s=0.1):
        time.sleep(0.35)
    with sessions() as s:
        after = s.get(StageRun, run_id).heartbeat_at
    assert (after - before).total_seconds() > 590


def test_a_late_redelivery_of_a_failed_job_does_not_run(wd_sessions, tmp_path):
    from splatscan.infra.storage import LocalStorage
    from splatscan.infra.watchdog import WatchdogConfig, sweep
    from splatscan.infra.worker import WorkerContext, process_stage

    sessions, _ = wd_sessions
    job_id, *_ = _job(sessions, beat_age_s=100)
    sweep(sessions, None, WatchdogConfig(stale_after_s=10))
    ctx = WorkerContext(sessions, LocalStorage(tmp_path / "objects"), tmp_path / "work")
    assert process_stage(ctx, job_id, "detection", f"{job_id}-detection") is None
    job = _get(sessions, job_id)
    assert job.status == "failed" and job.stage_runs[0].attempts == 1
    assert not (tmp_path / "work").exists()  # nothing was fetched or run


def test_watchdog_cli_sweeps_once(wd_sessions, monkeypatch, capsys):
    from splatscan.cli.watchdog import watchdog

    sessions, schema = wd_sessions
    job_id, *_ = _job(sessions, beat_age_s=7200)
    monkeypatch.setenv("SPLATSCAN_DATABASE_URL", PG_URL)
    monkeypatch.setenv("SPLATSCAN_DATABASE_SCHEMA", schema)
    monkeypatch.setenv("SPLATSCAN_QUEUE_PREFIX", f"wd-{uuid.uuid4().hex[:6]}")
    watchdog(once=True, stale_after=3600, queued_after=1e9, interval=None)
    out = capsys.readouterr().out
    assert f"failed  {job_id} at detection" in out
    assert _get(sessions, job_id).status == "failed"


def test_a_restarted_embedded_server_enqueues_what_the_last_one_left_active(wd_sessions):
    """``splatscan serve`` at start-up: its queue died with the last process, so each active
    job's current stage (running, or the first pending one) is enqueued again."""
    from splatscan.infra.watchdog import resume_orphans

    sessions, _ = wd_sessions
    running, *_ = _job(sessions, beat_age_s=5)
    queued, *_ = _job(sessions, running=None)
    enqueuer = RecordingEnqueuer()
    resumed = resume_orphans(sessions, enqueuer)
    assert {(running, "detection"), (queued, "detection")} <= set(resumed)
    assert enqueuer.sent == [(stage, job) for job, stage in resumed]


def test_the_watchdog_thread_fails_a_silent_stage_within_its_stale_time(wd_sessions):
    from splatscan.infra.watchdog import WatchdogConfig, start_thread

    sessions, _ = wd_sessions
    job_id, *_ = _job(sessions, beat_age_s=0)
    t0 = time.monotonic()
    thread, stop = start_thread(sessions, RecordingEnqueuer(), WatchdogConfig(stale_after_s=2, interval_s=0.5))
    try:
        while _get(sessions, job_id).status == "running" and time.monotonic() - t0 < 30:
            time.sleep(0.2)
    finally:
        stop.set()
        thread.join(timeout=10)
    assert _get(sessions, job_id).status == "failed"
    assert time.monotonic() - t0 < 2 + 0.5 + 5  # the stale time, one interval, a loaded machine's slack
