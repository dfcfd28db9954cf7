"""The job state machine (splatscan.infra.worker, watchdog.py, routes/jobs.py): one attempt
holds a stage, dead holders are capped, nothing is published after a cancel or a watchdog
failure, a cancel stops the stage, evaluation-only jobs read the scan's inventory job,
deterministic database errors fail at once, the one-active-job rule holds in the database,
and uploads hold no transaction. Each test failed before its fix (tests/reliability/README.md)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
import time
from datetime import timedelta

import fabricate
import pytest
from archives import tar_gz
from fixtures import PG_URL, RecordingEnqueuer, import_fabricated
from sqlalchemy import select, text
from stack import fabricated_archive

from services.api.inprocess import InProcessEnqueuer
from splatscan.infra import worker
from splatscan.infra.db import Asset, Job, StageRun, utcnow
from splatscan.infra.worker import StageBusy, WorkerContext, process_stage
from tests.timing import scaled


@pytest.fixture
def imported(api, auth, tmp_path):
    return import_fabricated(api[0], auth, tmp_path / "scan", "sm")


def _ctx(app, settings, **kw) -> WorkerContext:
    return WorkerContext(app.state.sessions, app.state.storage, settings.work_dir, heartbeat_s=1.0, **kw)


def _submit(client, auth, sid, body=None) -> str:
    body = dict(body or {})
    if body.get("from_stage") in (None, "ingestion", "reconstruction", "detection", "codebook"):
        body.setdefault("to_stage", "codebook")  # the fabricated scans have no floor for the register
    r = client.post(f"/v1/scans/{sid}/jobs", json=body, headers=auth)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def _set_run(app, job_id, stage, **values) -> None:
    with app.state.sessions.begin() as s:
        run = s.scalar(select(StageRun).where(StageRun.job_id == job_id, StageRun.stage == stage))
        for k, v in values.items():
            setattr(run, k, v)
        if values.get("status") == "running":
            s.get(Job, job_id).status = "running"


def _job(client, auth, job_id) -> dict:
    return client.get(f"/v1/jobs/{job_id}", headers=auth).json()


def _assets(app, sid) -> list:
    with app.state.sessions() as s:
        return s.scalars(select(Asset).where(Asset.scan_id == sid)).all()


# -- one holder, capped losses ---------------------------------------------------------------

def test_a_stage_held_by_a_live_attempt_is_not_run_twice(api, auth, imported, settings):
    client, app = api
    job_id = _submit(client, auth, imported)
    _set_run(app, job_id, "codebook", status="running", owner="other-attempt", attempts=1, heartbeat_at=utcnow())
    with pytest.raises(StageBusy) as busy:
        process_stage(_ctx(app, settings), job_id, "codebook", f"{job_id}-codebook")
    assert 0 < busy.value.retry_in_s <= 4.0
    run = _job(client, auth, job_id)["stage_runs"][0]
    assert run["attempts"] == 1 and run["status"] == "running"
    assert not (settings.work_dir / "scans").exists()  # nothing fetched, nothing run


def test_a_silent_holder_is_taken_over_and_dead_workers_are_capped(api, auth, imported, settings):
    client, app = api
    job_id = _submit(client, auth, imported)
    stale = utcnow() - timedelta(seconds=60)
    # one dead attempt (e.g. its pool child was killed for memory): the redelivery takes over
    _set_run(app, job_id, "codebook", status="running", owner="dead", attempts=1, heartbeat_at=stale)
    assert process_stage(_ctx(app, settings), job_id, "codebook", f"{job_id}-codebook") is None
    job = _job(client, auth, job_id)
    assert job["status"] == "succeeded" and job["stage_runs"][0]["attempts"] == 2

    # a stage whose worker died three times is failed, resumably, instead of running again
    job_id = _submit(client, auth, imported, {"from_stage": "codebook"})
    _set_run(app, job_id, "codebook", status="running", owner="dead", attempts=3, worker_losses=2, heartbeat_at=stale)
    assert process_stage(_ctx(app, settings), job_id, "codebook", f"{job_id}-codebook") is None
    job = _job(client, auth, job_id)
    assert job["status"] == "failed" and job["stage_runs"][0]["attempts"] == 3
    assert "died 3 times" in job["error"] and '"from_stage": "codebook"' in job["error"]
    assert _submit(client, auth, imported, {"from_stage": "codebook"})  # the resume is accepted


# -- nothing published after a cancel or a watchdog failure ----------------------------------

@pytest.mark.parametrize("ending", ["cancel", "watchdog"])
def test_a_stage_ending_after_its_job_ended_publishes_nothing(ending, api, auth, imported, settings, monkeypatch):
    client, app = api
    job_id = _submit(client, auth, imported)
    real = worker.pipeline.run_stage

    def stage_then_end_job(stage, **kw):
        out = real(stage, **kw)
        if ending == "cancel":
            assert client.post(f"/v1/jobs/{job_id}/cancel", headers=auth).json()["status"] == "cancelled"
        else:
            with app.state.sessions.begin() as s:
                s.get(Job, job_id).status = "failed"
        return out

    monkeypatch.setattr(worker.pipeline, "run_stage", stage_then_end_job)
    assert process_stage(_ctx(app, settings), job_id, "codebook", f"{job_id}-codebook") is None
    job = _job(client, auth, job_id)
    assert job["status"] == ("cancelled" if ending == "cancel" else "failed"), job
    assert job["stage_runs"][0]["status"] != "succeeded"
    assert _assets(app, imported) == []
    assert client.get(f"/v1/scans/{imported}", headers=auth).json()["inventory_job_id"] is None


# -- cancel stops the stage ------------------------------------------------------------------

def test_cancel_stops_a_running_stage_within_seconds(api, auth, imported, settings, monkeypatch):
    client, app = api
    job_id = _submit(client, auth, imported)
    started, ended = threading.Event(), {}

    def long_stage(stage, *, progress, **kw):  # a training loop: reports every step
        started.set()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60:
            progress(0.5, "step")
            time.sleep(0.01)
        return {}

    monkeypatch.setattr(worker.pipeline, "run_stage", long_stage)
    t = threading.Thread(target=lambda: ended.update(r=process_stage(_ctx(app, settings), job_id, "codebook",
                                                                       f"{job_id}-codebook")))
    t.start()
    assert started.wait(30)
    time.sleep(0.5)
    t0 = time.monotonic()
    assert client.post(f"/v1/jobs/{job_id}/cancel", headers=auth).json()["status"] == "cancelled"
    t.join(15)
    stopped_s = time.monotonic() - t0
    assert not t.is_alive() and stopped_s < 10, stopped_s
    job = _job(client, auth, job_id)
    assert job["status"] == "cancelled" and job["stage_runs"][0]["status"] == "cancelled"


def test_a_stage_ignoring_the_cancel_is_ended_with_its_process(api, auth, imported, settings):
    """Native code (SfM) never reports: the guard of a process worker ends the process
    ``cancel_grace_s`` after the cancel (a Celery pool child; ``splatscan serve``'s child)."""
    client, app = api
    job_id = _submit(client, auth, imported)
    _set_run(app, job_id, "codebook", status="running", owner="me", attempts=1, heartbeat_at=utcnow())
    with app.state.sessions() as s:
        run_id = s.scalar(select(StageRun.id).where(StageRun.job_id == job_id))
    child = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import time
        from splatscan.infra.db import make_engine, make_session_factory
        from splatscan.infra.watchdog import Heartbeat
        sessions = make_session_factory(make_engine({PG_URL!r}, {settings.database_schema!r}))
        Heartbeat(sessions, {run_id}, 1.0, owner="me", job_id={job_id!r}, grace_s=2.0, hard_stop=True).start()
        print("running", flush=True)
        time.sleep(120)  # a native call that never returns to Python
        """)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "running"
    t0 = time.monotonic()
    client.post(f"/v1/jobs/{job_id}/cancel", headers=auth)
    rc = child.wait(timeout=scaled(30))
    assert rc == 75 and time.monotonic() - t0 < 10


def test_the_embedded_worker_survives_a_stage_process_ending(settings, sessions, auth, tmp_path):
    """``splatscan serve``: after its worker child ended (the guard, or the kernel), the next
    job runs in a new child."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    runner = InProcessEnqueuer(settings=settings, backoff_s=0.01)
    try:
        app = create_app(settings, enqueuer=runner, sessions=sessions)
        with TestClient(app) as client:
            sid = client.post("/v1/scans", json={"name": "e", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
            scan = fabricate.make_scan(tmp_path / "scan")
            assert client.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root),
                              headers=auth).status_code == 200
            first = _submit(client, auth, sid)
            runner.join(180)
            assert _job(client, auth, first)["status"] == "succeeded"
            children = list(runner._pool._processes.values())
            assert children
            for p in children:
                p.kill()
                p.join(10)
            again = _submit(client, auth, sid, {"from_stage": "codebook"})
            runner.join(180)
            assert _job(client, auth, again)["status"] == "succeeded"
    finally:
        runner.close()


# -- inputs, errors, database rules ----------------------------------------------------------

def test_an_evaluation_only_job_reads_the_scans_inventory_job(api, auth, settings, tmp_path):
    client, app = api
    sid = client.post("/v1/scans", json={"name": "ev", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    assert client.put(f"/v1/scans/{sid}/reconstruction", content=fabricated_archive(tmp_path, with_gt=True),
                      headers=auth).status_code == 200
    runner = InProcessEnqueuer(_ctx(app, settings), backoff_s=0.01)
    app.state.enqueuer = runner
    first = _submit(client, auth, sid, {"to_stage": "codebook"})
    runner.join(120)
    assert _job(client, auth, first)["status"] == "succeeded"
    second = _submit(client, auth, sid, {"from_stage": "evaluation"})
    runner.join(120)
    job = _job(client, auth, second)
    assert job["stages"] == ["evaluation"] and job["status"] == "succeeded", job["error"]
    metrics = client.get(f"/v1/scans/{sid}/evaluation", headers=auth).json()
    assert metrics["job_id"] == second


def test_a_deterministic_database_error_fails_the_stage_at_once(api, auth, imported, settings, monkeypatch):
    from sqlalchemy.exc import IntegrityError

    client, app = api
    job_id = _submit(client, auth, imported)

    def violates(*a, **k):
        raise IntegrityError("INSERT INTO assets …", {}, Exception("duplicate key value violates unique constraint"))

    monkeypatch.setattr(worker.pipeline, "run_stage", violates)
    assert process_stage(_ctx(app, settings), job_id, "codebook", f"{job_id}-codebook") is None
    job = _job(client, auth, job_id)
    assert job["status"] == "failed" and job["stage_runs"][0]["attempts"] == 1
    assert "IntegrityError" in job["error"]
    assert worker.is_transient(worker.OperationalError("SELECT 1", {}, Exception("server closed the connection")))


def test_one_active_job_per_scan_is_held_by_the_database(api, auth, imported):
    """Two submissions that both passed the API's check: the database refuses the second."""
    from sqlalchemy.exc import IntegrityError

    client, app = api
    with app.state.sessions() as a, app.state.sessions() as b:
        a.add(Job(scan_id=imported, stages=["codebook"], params={}))
        b.add(Job(scan_id=imported, stages=["codebook"], params={}))
        a.commit()
        with pytest.raises(IntegrityError):
            b.commit()
    finished = Job(scan_id=imported, stages=["codebook"], params={}, status="succeeded")
    with app.state.sessions.begin() as s:
        s.add(finished)  # any number of finished ones


def test_an_upload_holds_no_database_transaction(api, auth, imported, settings):
    """Mid-transfer, another connection can take an exclusive lock on the scans table (an
    open transaction of the upload's request would hold a share lock on it)."""
    import asyncio

    client, app = api
    engine = app.state.sessions.kw["bind"]
    video = b"\0" * 64 * 1024  # not a video: refused after the transfer, which is all this test needs
    checks = []

    def lock_now() -> bool:
        with engine.connect() as conn:
            conn.execute(text("SET lock_timeout = '200ms'"))
            try:
                conn.execute(text("LOCK TABLE scans IN ACCESS EXCLUSIVE MODE"))
                return True
            except Exception:
                return False
            finally:
                conn.rollback()

    async def call():
        chunks = [video[i:i + 1024] for i in range(0, len(video), 1024)]
        sent = {"n": 0}

        async def receive():
            if sent["n"] == len(chunks) // 2:
                checks.append(await asyncio.to_thread(lock_now))
            i = sent["n"]
            sent["n"] += 1
            return {"type": "http.request", "body": chunks[i] if i < len(chunks) else b"",
                    "more_body": i + 1 < len(chunks)}

        async def send(message):
            pass

        token = auth["Authorization"].encode()
        scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "PUT",
                 "scheme": "http", "path": f"/v1/scans/{imported}/video", "raw_path": b"",
                 "query_string": b"filename=v.mp4", "root_path": "", "server": ("test", 80),
                 "client": ("127.0.0.1", 1234),
                 "headers": [(b"authorization", token), (b"content-type", b"video/mp4")]}
        await app(scope, receive, send)

    asyncio.run(call())
    assert checks == [True]


# -- the watchdog tells a long queue from a lost message -------------------------------------

def test_the_broker_is_asked_whether_a_waiting_stage_is_still_queued(settings):
    """CeleryEnqueuer.holds on the real Redis: a message sent to a queue no worker consumes is
    held (a long queue); once it is gone (lost), it is not."""
    import uuid

    import redis

    from splatscan.infra.queue import CeleryEnqueuer, make_celery, queue_name

    s = settings.model_copy(update={"broker_url": "redis://127.0.0.1:6379/11",
                                    "queue_prefix": f"sm-{uuid.uuid4().hex[:8]}"})
    enq = CeleryEnqueuer(make_celery(s), s.queue_prefix)
    job_id = uuid.uuid4().hex
    task_id = enq.enqueue("codebook", job_id)
    try:
        assert enq.holds("codebook", task_id) is True
        assert enq.holds("codebook", f"{uuid.uuid4().hex}-codebook") is False
        assert enq.holds("detection", task_id) is False
    finally:
        redis.Redis.from_url(s.broker_url).delete(queue_name("codebook", s.queue_prefix))
    assert enq.holds("codebook", task_id) is False


def test_a_stage_waiting_in_a_long_queue_is_neither_failed_nor_resent(api, auth, imported):
    from splatscan.infra.watchdog import WatchdogConfig, sweep

    client, app = api
    job_id = _submit(client, auth, imported)
    with app.state.sessions.begin() as s:
        s.get(Job, job_id).created_at = utcnow() - timedelta(hours=3)

    class Queued(RecordingEnqueuer):
        def holds(self, stage, task_id):
            return task_id == f"{job_id}-codebook"

    enq = Queued()
    report = sweep(app.state.sessions, enq, WatchdogConfig(queued_after_s=1800))
    assert (job_id, "codebook") in report.waiting and (job_id, "codebook") not in report.failed
    assert enq.sent == []
    job = _job(client, auth, job_id)
    assert job["status"] == "queued" and "waiting in the codebook queue" in job["stage_runs"][0]["message"]


# -- publishing switches a scan's files as a whole --------------------------------------------

def test_a_crash_midway_through_publishing_leaves_the_old_set(api, auth, settings, tmp_path, monkeypatch):
    """Detection's masks go up file by file; a store that fails half-way leaves the scan's
    manifest (and so every reader) on the complete old set, and the retry publishes the
    complete new one."""
    from splatscan.infra import scanstore
    from splatscan.infra.storage import TransientStorageError

    client, app = api
    storage = app.state.storage
    imported = client.post("/v1/scans", json={"name": "pub", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    assert client.put(f"/v1/scans/{imported}/reconstruction", headers=auth,
                      content=fabricated_archive(tmp_path, with_gt=True, with_masks=False)).status_code == 200
    before = scanstore.read_manifest(storage, imported)
    job_id = _submit(client, auth, imported, {"from_stage": "detection", "to_stage": "detection",
                                              "params": {"detection": {"detector": "simulated", "seed": 3}}})
    real_put, puts = storage.put_file, {"n": 0}

    def failing_put(key, path):
        puts["n"] += 1
        if "/files/" in key and puts["n"] == 3:
            raise TransientStorageError("store went away")
        return real_put(key, path)

    monkeypatch.setattr(storage, "put_file", failing_put)
    with pytest.raises(TransientStorageError):
        process_stage(_ctx(app, settings), job_id, "detection", f"{job_id}-detection")
    assert scanstore.read_manifest(storage, imported) == before  # every reader still sees the old set
    for rel, key in before.items():
        assert storage.stat(key) is not None, rel
    assert process_stage(_ctx(app, settings), job_id, "detection", f"{job_id}-detection") is None
    after = scanstore.read_manifest(storage, imported)
    assert _job(client, auth, job_id)["status"] == "succeeded"
    assert {k for k in after if k.startswith("masks/")} and after != before
    stored = {o.key for o in storage.list(f"scans/{imported}/files")}
    assert stored == set(after.values())  # the failed attempt's uploads and the old versions are gone


def test_a_same_size_replacement_is_fetched_again(tmp_path):
    """The worker's scan cache is keyed by object key, not size (cameras.bin and depth files
    of the same size stayed stale before)."""
    from splatscan.infra import scanstore
    from splatscan.infra.storage import LocalStorage

    storage, src, cache = LocalStorage(tmp_path / "objects"), tmp_path / "src", tmp_path / "cache"
    src.mkdir()
    (src / "sparse").mkdir()
    for content in (b"AAAA", b"BBBB"):
        (src / "sparse" / "cameras.bin").write_bytes(content)
        scanstore.switch(storage, scanstore.stage_files(storage, "s1", src, {"sparse/cameras.bin"}))
        scanstore.fetch(storage, "s1", cache)
        assert (cache / "sparse" / "cameras.bin").read_bytes() == content
    (cache / "stray.npy").write_bytes(b"x")  # left by a killed attempt: not in the set
    scanstore.fetch(storage, "s1", cache)
    assert not (cache / "stray.npy").exists()


def test_a_replaced_video_is_read_from_the_store_again(tmp_path):
    from types import SimpleNamespace

    from splatscan.infra.storage import LocalStorage

    storage = LocalStorage(tmp_path / "objects")
    ctx = WorkerContext(None, storage, tmp_path / "work")
    scan_root = tmp_path / "work" / "scans" / "s" / "scan"
    for content in (b"first video", b"second video"):
        storage.put_stream("scans/s/source/video.mp4", __import__("io").BytesIO(content), len(content))
        import hashlib

        scan = SimpleNamespace(id="s", video_key="scans/s/source/video.mp4",
                               video_sha256=hashlib.sha256(content).hexdigest())
        with worker._fetch_video(ctx, scan, scan_root).open() as f:  # read in ranges, no local copy
            assert f.read() == content


def test_a_video_uploaded_under_another_name_replaces_the_old_object(api, auth, imported, settings):
    from tests.services.test_api_scans import _tiny_video

    client, app = api
    body = _tiny_video(settings.work_dir.parent / "v.mp4")
    for name in ("flight.mp4", "flight.mov"):
        r = client.put(f"/v1/scans/{imported}/video?filename={name}", content=body, headers=auth)
        assert r.status_code == 200, r.text
    keys = {o.key for o in app.state.storage.list(f"scans/{imported}/source")}
    assert keys == {f"scans/{imported}/source/video.mov"}


def test_a_published_inventory_is_announced_to_the_api_processes(api, auth, imported, settings):
    client, app = api
    job_id = _submit(client, auth, imported)
    told = []
    assert process_stage(_ctx(app, settings, announce_inventory=told.append), job_id, "codebook",
                         f"{job_id}-codebook") is None
    assert told == [imported] and _job(client, auth, job_id)["status"] == "succeeded"


def test_a_presigned_uploads_checksum_is_checked_by_ingestion(api, auth, imported, settings):
    """/video/complete no longer hashes in the request; the ingestion stage does, while it
    reads the video: a mismatch fails readably, no claim records the computed checksum."""
    import hashlib
    import io

    from splatscan.errors import InputError
    from splatscan.infra.db import Scan

    client, app = api
    key = f"scans/{imported}/source/video.mp4"
    body = b"pretend video bytes"
    app.state.storage.put_stream(key, io.BytesIO(body), len(body))
    ctx = _ctx(app, settings)
    root = settings.work_dir / "scans" / imported / "scan"
    for claimed in ("0" * 64, None, hashlib.sha256(body).hexdigest()):
        with app.state.sessions.begin() as s:
            scan = s.get(Scan, imported)
            scan.video_key, scan.video_sha256, scan.video_verified = key, claimed, False
        with app.state.sessions() as s:
            scan = s.get(Scan, imported)
        video = worker._fetch_video(ctx, scan, root)
        if claimed == "0" * 64:
            with pytest.raises(InputError, match="transfer was corrupted"):
                worker._verify_video(ctx, scan, video)
            continue
        worker._verify_video(ctx, scan, video)
        with app.state.sessions() as s:
            scan = s.get(Scan, imported)
            assert scan.video_verified and scan.video_sha256 == hashlib.sha256(body).hexdigest()


# -- deleting a scan -------------------------------------------------------------------------

def test_a_job_started_while_the_scan_is_deleted_is_refused(api, auth, imported, monkeypatch):
    """The DELETE holds the scan's row until the scan is gone: a job submitted meanwhile waits
    and is then not found (before: both succeeded, and the job vanished under its worker)."""
    client, app = api
    real = app.state.storage.delete_prefix
    deleting = threading.Event()

    def slow_delete(prefix):
        deleting.set()
        time.sleep(1.0)
        return real(prefix)

    monkeypatch.setattr(app.state.storage, "delete_prefix", slow_delete)
    answers = {}
    t = threading.Thread(target=lambda: answers.setdefault("delete", client.delete(f"/v1/scans/{imported}",
                                                                                   headers=auth)))
    t.start()
    assert deleting.wait(30)
    r = client.post(f"/v1/scans/{imported}/jobs", json={"to_stage": "codebook"}, headers=auth)
    t.join(60)
    assert answers["delete"].status_code == 204, answers["delete"].text
    assert r.status_code == 404 and r.headers["content-type"].startswith("application/problem+json"), r.text
    assert app.state.enqueuer.sent == []
    with app.state.sessions() as s:
        assert s.scalars(select(Job).where(Job.scan_id == imported)).all() == []


def test_a_deleted_scans_local_copy_is_removed(api, auth, imported, settings, tmp_path):
    """The API's DELETE removes the copy in its own work folder (``splatscan serve``'s worker
    shares it); a worker elsewhere removes its copy after its next stage."""
    from splatscan.infra.layout import local_scan_dir
    from splatscan.infra.worker import prune_deleted_scans

    client, app = api
    job_id = _submit(client, auth, imported)
    assert process_stage(_ctx(app, settings), job_id, "codebook", f"{job_id}-codebook") is None
    copy = local_scan_dir(settings.work_dir, imported)
    assert any(copy.rglob("*.ply"))  # the worker's copy of the scan
    assert client.delete(f"/v1/scans/{imported}", headers=auth).status_code == 204
    assert not copy.exists()

    elsewhere = tmp_path / "other-worker"
    other = import_fabricated(client, auth, tmp_path / "other", "other")
    for sid in (imported, other):
        (local_scan_dir(elsewhere, sid) / "scan").mkdir(parents=True)
    ctx = WorkerContext(app.state.sessions, app.state.storage, elsewhere)
    assert prune_deleted_scans(ctx) == [imported]
    assert not local_scan_dir(elsewhere, imported).exists() and local_scan_dir(elsewhere, other).exists()
