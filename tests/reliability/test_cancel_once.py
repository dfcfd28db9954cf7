"""A cancel is one transition, on the embedded server's SQLite as on PostgreSQL: concurrent
cancels give one end event and one webhook, and a cancel racing the publish of an inventory
leaves the job `succeeded` (the inventory is out), never `cancelled` beside a published result."""

from __future__ import annotations

import threading
import uuid

import pytest
from fastapi.testclient import TestClient
from fixtures import RecordingEnqueuer, import_fabricated, new_key
from sqlalchemy import select

from splatscan.infra import jobs as job_ops
from splatscan.infra import publish
from splatscan.infra.db import Job, JobEvent, Scan, Webhook, WebhookDelivery
from splatscan.infra.worker import WorkerContext, process_stage
from tests.timing import scaled


@pytest.fixture
def embedded(tmp_path):
    """The API on SQLite and a local folder, as `splatscan serve` runs it."""
    from services.api.app import create_app
    from splatscan.infra.db import make_engine, make_session_factory, migrate
    from splatscan.infra.settings import Settings, StorageSettings

    settings = Settings(environment="test", database_url=f"sqlite:///{tmp_path / 'splatscan.db'}",
                        database_schema=None, storage=StorageSettings(backend="local", root=tmp_path / "objects"),
                        work_dir=tmp_path / "work", api_key_pepper="test-pepper")
    engine = make_engine(settings.database_url)
    migrate(engine)
    sessions = make_session_factory(engine)
    auth = new_key(sessions, f"org-{uuid.uuid4().hex[:6]}")
    app = create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)
    with TestClient(app) as client:
        yield client, app, sessions, settings, auth
    engine.dispose()


def _subscribe(sessions, scan_id: str) -> None:
    with sessions.begin() as s:
        org_id = s.get(Scan, scan_id).org_id
        s.add(Webhook(org_id=org_id, url="https://hooks.example.com/in", secret="s" * 32,
                      events=["job.cancelled", "job.succeeded", "job.failed"]))


def _ends(sessions, job_id: str) -> tuple[list[str], list[str]]:
    """(the statuses of the job's end events, the types of its job webhooks)."""
    with sessions() as s:
        ends = [e.data["status"] for e in s.scalars(select(JobEvent).where(JobEvent.job_id == job_id,
                                                                            JobEvent.kind == "end"))]
        hooks = [d.event_type for d in s.scalars(select(WebhookDelivery)) if job_id in d.body]
    return ends, hooks


def _running_job(client, sessions, auth, sid: str) -> str:
    r = client.post(f"/v1/scans/{sid}/jobs", json={"from_stage": "codebook", "to_stage": "codebook"}, headers=auth)
    assert r.status_code == 202, r.text
    with sessions.begin() as s:
        job = s.get(Job, r.json()["id"])
        job.status = job.stage_runs[0].status = "running"
    return job.id


def _cancel(sessions, job_id: str, barrier: threading.Barrier | None = None) -> None:
    with sessions.begin() as s:
        job = s.get(Job, job_id)
        _ = [r.status for r in job.stage_runs]  # loaded first, as the route's JobDep does
        if barrier is not None:
            barrier.wait(timeout=scaled(30))
        job_ops.cancel_job(s, job)


def test_three_concurrent_cancels_give_one_end_and_one_webhook(embedded, tmp_path):
    client, app, sessions, settings, auth = embedded
    sid = import_fabricated(client, auth, tmp_path / "scan")
    _subscribe(sessions, sid)
    for _ in range(4):  # a few rounds: the race lost once is enough to fail
        job_id = _running_job(client, sessions, auth, sid)
        barrier = threading.Barrier(3)
        threads = [threading.Thread(target=_cancel, args=(sessions, job_id, barrier)) for _ in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=scaled(60))
        assert _ends(sessions, job_id) == (["cancelled"], ["job.cancelled"])
        got = client.get(f"/v1/jobs/{job_id}", headers=auth).json()
        assert got["status"] == "cancelled" and got["stage_runs"][0]["status"] == "cancelled"


def test_a_cancel_racing_the_publish_leaves_the_job_succeeded(embedded, tmp_path, monkeypatch):
    """The cancel arrives after the worker decided the job was still active and before its
    publish wrote anything: it waits for the publish, then finds the job ended."""
    client, app, sessions, settings, auth = embedded
    sid = import_fabricated(client, auth, tmp_path / "scan")
    _subscribe(sessions, sid)
    r = client.post(f"/v1/scans/{sid}/jobs", json={"from_stage": "codebook", "to_stage": "codebook"}, headers=auth)
    job_id = r.json()["id"]
    real = publish.records.replace_views
    racer = {}

    def publish_with_a_cancel_racing(s, *args, **kw):
        if "thread" not in racer:
            racer["thread"] = threading.Thread(target=_cancel, args=(sessions, job_id))
            racer["thread"].start()
            racer["thread"].join(timeout=2)  # done at once when nothing holds the job
        return real(s, *args, **kw)

    monkeypatch.setattr(publish.records, "replace_views", publish_with_a_cancel_racing)
    ctx = WorkerContext(sessions, app.state.storage, settings.work_dir, heartbeat_s=1.0)
    process_stage(ctx, job_id, "codebook", f"{job_id}-codebook")
    racer["thread"].join(timeout=scaled(60))
    got = client.get(f"/v1/jobs/{job_id}", headers=auth).json()
    assert (got["status"], got["stage_runs"][0]["status"]) == ("succeeded", "succeeded"), got
    assert client.get(f"/v1/scans/{sid}", headers=auth).json()["inventory_job_id"] == job_id
    assert _ends(sessions, job_id) == (["succeeded"], ["job.succeeded"])
