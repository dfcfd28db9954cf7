"""GET /v1/jobs/{id}/events (server-sent events) over the events the state machine records:
a job run by the in-process worker streams stage, progress and end in order and the stream
closes; Last-Event-ID resumes; a finished job replays; a live stream sends keep-alives, holds
no database connection while it waits and ends with the cancel; failures (the worker's and
the watchdog's) end it with the error; other organisations get 404."""

from __future__ import annotations

import threading
import time
from datetime import timedelta

import pytest
from fixtures import RecordingEnqueuer, import_fabricated, new_key
from sqlalchemy import select

from services.api.inprocess import InProcessEnqueuer
from splatscan.infra import jobs as job_ops
from splatscan.infra.db import Job, JobEvent, StageRun, utcnow
from splatscan.infra.watchdog import WatchdogConfig, sweep
from splatscan.infra.worker import WorkerContext, process_stage


@pytest.fixture
def sse_api(settings, sessions):
    """(TestClient, app) polling every 50 ms, keep-alive after 0.3 s of quiet."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    app = create_app(settings.model_copy(update={"events_poll_s": 0.05, "events_keepalive_s": 0.3}),
                     enqueuer=RecordingEnqueuer(), sessions=sessions)
    with TestClient(app) as client:
        yield client, app


@pytest.fixture
def imported(sse_api, auth, tmp_path):
    return import_fabricated(sse_api[0], auth, tmp_path / "scan", "ev")


def _lines(response, deadline_s: float = 120.0):
    """The stream's lines; fails the test when it runs past the deadline (keep-alives keep
    lines coming, so the check runs)."""
    until = time.monotonic() + deadline_s
    for line in response.iter_lines():
        assert time.monotonic() < until, "the event stream did not end"
        yield line


def _parse(lines):
    """(events as dicts of their fields, comment lines), in order."""
    import json

    events, comments, current = [], [], {}
    for line in lines:
        if line == "":
            if "data" in current:  # (a block with only "retry:" sets the reconnection delay)
                current["data"] = json.loads(current["data"])
                events.append(current)
            current = {}
        elif line.startswith(":"):
            comments.append(line)
        else:
            name, _, value = line.partition(":")
            current[name] = value[1:] if value.startswith(" ") else value
    return events, comments


def _stream(client, job_id, headers, **extra):
    with client.stream("GET", f"/v1/jobs/{job_id}/events", headers={**headers, **extra}) as r:
        assert r.status_code == 200, r.read()
        assert r.headers["content-type"].startswith("text/event-stream")
        return _parse(_lines(r))


def test_a_job_run_streams_stage_progress_and_end_in_order_then_replays_and_resumes(sse_api, auth, imported,
                                                                                     settings):
    client, app = sse_api
    runner = InProcessEnqueuer(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir),
                               backoff_s=0.01)
    app.state.enqueuer = runner
    job_id = client.post(f"/v1/scans/{imported}/jobs", json={"to_stage": "codebook"}, headers=auth).json()["id"]
    live, _ = _stream(client, job_id, auth)  # opened while the job is queued or running; ends with it
    runner.join(120)

    kinds = [e["event"] for e in live]
    assert kinds[0] == "stage" and kinds[-1] == "end" and "progress" in kinds, kinds
    assert live[0]["data"]["stage"] == "codebook" and live[0]["data"]["status"] == "running"
    assert live[0]["data"]["attempt"] == 1
    ended = [e for e in live if e["event"] == "stage"][-1]
    assert ended["data"]["status"] == "succeeded" and kinds.index("stage", 1) == len(kinds) - 2
    assert live[-1]["data"] == {"status": "succeeded", "error": None, "created_at": live[-1]["data"]["created_at"]}
    progress = [e["data"] for e in live if e["event"] == "progress"]
    assert all(p["stage"] == "codebook" for p in progress)
    assert all(0.0 <= p["progress"] <= 1.0 for p in progress)
    # throttled by the worker: at most one a second, except the end of the stage (1.0)
    from datetime import datetime
    at = [datetime.fromisoformat(p["created_at"]) for p in progress]
    assert all((b - a).total_seconds() >= 0.9
               for a, b, p in zip(at, at[1:], progress[1:], strict=False) if p["progress"] < 1.0)
    assert progress[-1] == {**progress[-1], "progress": 1.0, "message": "publishing"}
    ids = [int(e["id"]) for e in live]
    assert ids == list(range(1, len(live) + 1))  # per job, from 1, no gaps
    assert client.get(f"/v1/jobs/{job_id}", headers=auth).json()["status"] == "succeeded"

    # the finished job replays the same events, then closes
    replay, _ = _stream(client, job_id, auth)
    assert replay == live
    # a reconnect resumes after Last-Event-ID
    resumed, _ = _stream(client, job_id, auth, **{"Last-Event-ID": str(ids[1])})
    assert resumed == live[2:]
    # …and a client that has everything is told to stop reconnecting (204, per the SSE spec)
    assert client.get(f"/v1/jobs/{job_id}/events", headers={**auth, "Last-Event-ID": str(ids[-1])}).status_code == 204
    assert client.get(f"/v1/jobs/{job_id}/events", headers={**auth, "Last-Event-ID": "x"}).status_code == 422

    # organisation-scoped like the other job routes
    other = new_key(app.state.sessions, "org-events-other")
    assert client.get(f"/v1/jobs/{job_id}/events", headers=other).status_code == 404
    assert client.get(f"/v1/jobs/{job_id}/events").status_code == 401


def test_a_live_stream_keeps_alive_holds_no_connection_and_ends_with_the_cancel(sse_api, auth, imported):
    client, app = sse_api  # a recording enqueuer: the job stays queued until the cancel
    job_id = client.post(f"/v1/scans/{imported}/jobs", json={"to_stage": "codebook"}, headers=auth).json()["id"]
    engine = app.state.sessions.kw["bind"]
    checked_out, comments, events = [], [], []
    with client.stream("GET", f"/v1/jobs/{job_id}/events", headers=auth) as r:
        assert r.status_code == 200
        lines = _lines(r, 30)
        for line in lines:
            if line.startswith(": keep-alive"):
                comments.append(line)
                # between polls nothing is held (a route holding its request session would
                # show 1 here every time)
                checked_out += [engine.pool.checkedout() for _ in range(5)]
                if len(comments) == 3:
                    with app.state.sessions.begin() as s:
                        job_ops.cancel_job(s, s.get(Job, job_id))
            elif line == "" or line.startswith(("event:", "id:", "data:", "retry:")):
                events.append(line)
        assert events, "no event before the stream closed"
    parsed, _ = _parse(events)
    assert len(comments) >= 3
    assert [e["event"] for e in parsed] == ["end"]  # the job never started: no stage event, then its end
    assert parsed[0]["data"]["status"] == "cancelled" and parsed[0]["data"]["error"] == "cancelled by the user"
    assert checked_out.count(0) >= len(checked_out) // 2, checked_out


def test_failures_end_the_stream_with_the_error(sse_api, auth, imported, settings):
    """The worker's failure (fail_run from _begin/_finish) and the watchdog's (_fail) both record the stage's
    and the job's end."""
    client, app = sse_api
    sessions = app.state.sessions
    ctx = WorkerContext(sessions, app.state.storage, settings.work_dir)
    job_id = client.post(f"/v1/scans/{imported}/jobs", json={"to_stage": "codebook"}, headers=auth).json()["id"]
    with sessions.begin() as s:  # parameters the worker refuses (the API checks them at submit)
        s.get(Job, job_id).params = {"codebook": {"no_such_param": 1}}
    assert process_stage(ctx, job_id, "codebook") is None
    events, _ = _stream(client, job_id, auth)
    assert [(e["event"], e["data"].get("status")) for e in events] == [
        ("stage", "running"), ("stage", "failed"), ("end", "failed")]
    assert "no_such_param" in events[-1]["data"]["error"] and events[-1]["data"]["error"] == events[1]["data"]["error"]

    # a second job: running, its worker gone; the watchdog fails it
    job2 = client.post(f"/v1/scans/{imported}/jobs", json={"to_stage": "codebook"}, headers=auth).json()["id"]
    with sessions.begin() as s:
        s.get(Job, job2).status = "running"
        run = s.scalar(select(StageRun).where(StageRun.job_id == job2))
        run.status, run.attempts, run.heartbeat_at = "running", 1, utcnow() - timedelta(seconds=3600)
    report = sweep(sessions, None, WatchdogConfig(stale_after_s=600, queued_after_s=10**7))
    assert (job2, "codebook") in report.failed
    events, _ = _stream(client, job2, auth)
    assert [(e["event"], e["data"].get("status")) for e in events] == [("stage", "failed"), ("end", "failed")]
    assert "lost its worker" in events[-1]["data"]["error"]


def test_event_numbers_stay_in_order_under_concurrent_writers(sessions, imported):
    """Writers racing on one job (the progress writer and a cancel): seq is 1..n with no gaps
    or duplicates, in commit order."""
    from splatscan.infra import events as job_events

    with sessions.begin() as s:
        job = Job(scan_id=imported, stages=["codebook"], params={}, status="running")
        s.add(job)
        s.flush()
        job_id = job.id
    errors = []

    def write(n):
        try:
            for i in range(n):
                with sessions.begin() as s:
                    job_events.record(s, job_id, "progress", {"stage": "codebook", "progress": i / n, "message": ""})
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(15,)) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors, errors
    with sessions() as s:
        rows = s.execute(select(JobEvent.seq, JobEvent.id).where(JobEvent.job_id == job_id)
                         .order_by(JobEvent.id)).all()
    assert sorted(r.seq for r in rows) == list(range(1, 61))
    assert [r.seq for r in rows] == sorted(r.seq for r in rows)  # ids (insert order) follow seq
