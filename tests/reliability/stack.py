"""The live stack of the fault and load tests: PostgreSQL (a schema of its own), the real
Redis (a database number and queue prefix of its own), an S3 endpoint (moto's server, which
the tests stop and start), real Celery worker processes per stage (``pause_worker.py``), and
the API in-process (TestClient, the real Celery enqueuer). Plus tiny fabricated scans."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tarfile
import time
import uuid
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import redis
from sqlalchemy import text

ROOT = Path(__file__).resolve().parents[2]
SERVICES_TESTS = ROOT / "tests" / "services"
if str(SERVICES_TESTS) not in sys.path:
    sys.path.insert(0, str(SERVICES_TESTS))

from fabricate import make_scan  # noqa: E402
from fixtures import PG_URL, drop_test_schema, free_port  # noqa: E402

from tests.timing import scaled  # noqa: E402

REDIS_DB = 11          # away from the default database other test runs use
VISIBILITY_S = 6       # short, so a killed worker's task comes back within seconds
REDIS_START = ["redis-server", "--daemonize", "yes", "--bind", "127.0.0.1", "--port", "6379",
               "--save", "", "--appendonly", "no"]


# -- fabricated scans --------------------------------------------------------------------------

def make_gt(root: Path) -> None:
    """Ground truth for a fabricated scan (what the simulated detector reads): object ids per
    instance, a constant depth, every view a test view."""
    from fabricate import OBJECTS

    from splatscan.scene import MaskRecord, ScanDir, ViewMasks

    scan = ScanDir(root)
    gt = root / "gt"
    (gt / "instances").mkdir(parents=True, exist_ok=True)
    (gt / "depth").mkdir(parents=True, exist_ok=True)
    (gt / "association").mkdir(parents=True, exist_ok=True)
    (gt / "objects.json").write_text(json.dumps([{"id": o[0], "label": o[1]} for o in OBJECTS]))
    (gt / "test_views.txt").write_text("\n".join(scan.view_names) + "\n")
    boxes = {}
    for view in scan.view_names:
        vm = scan.read_masks(view)
        ids = {o[1]: o[0] for o in OBJECTS}
        inst = ViewMasks(view, vm.width, vm.height, [MaskRecord(ids[m.label], m.label, m.rle, None) for m in vm.masks])
        inst.write(gt / "instances" / f"{view}.json")
        inst.write(gt / "association" / f"{view}.json")  # the input masks with their true ids
        boxes[view] = [{"label": m.label, "bbox": m.bbox, "object": m.id} for m in inst.masks]
        np.save(gt / "depth" / f"{view}.npy", np.full((vm.height, vm.width), 4.0, np.float32))
    (gt / "boxes.json").write_text(json.dumps(boxes))


def fabricated_archive(tmp: Path, *, with_masks: bool = True, with_gt: bool = False, seed: int = 0) -> bytes:
    root = tmp / f"fab-{uuid.uuid4().hex[:6]}"
    make_scan(root, n_views=4, seed=seed)
    if with_gt:
        make_gt(root)
    if not with_masks:
        shutil.rmtree(root / "masks")
    return tar_gz(root)


def tar_gz(root: Path, skip: tuple[str, ...] = ()) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for p in sorted(root.rglob("*")):
            rel = p.relative_to(root).as_posix()
            if p.is_file() and rel != "scan.json" and rel.split("/")[0] not in skip:
                tar.add(p, arcname=f"scan/{rel}")
    return buf.getvalue()


# -- Redis -------------------------------------------------------------------------------------

def redis_up(timeout: float = 0.5) -> bool:
    try:
        return bool(redis.Redis(host="127.0.0.1", port=6379, socket_timeout=timeout).ping())
    except redis.RedisError:
        return False


def ensure_redis() -> None:
    """Start the local redis-server when it is not answering (teardown of the restart test)."""
    if redis_up():
        return
    subprocess.run(REDIS_START, check=False, timeout=10)
    deadline = time.monotonic() + 10
    while not redis_up() and time.monotonic() < deadline:
        time.sleep(0.1)


def restart_redis() -> None:
    """Stop the local redis-server (it keeps nothing on disk: queued messages are lost) and
    start it again."""
    try:
        redis.Redis(host="127.0.0.1", port=6379).shutdown(nosave=True)
    except redis.ConnectionError:
        pass  # shutdown closes the connection under us
    deadline = time.monotonic() + 10
    while redis_up() and time.monotonic() < deadline:
        time.sleep(0.1)
    subprocess.run(REDIS_START, check=True, timeout=10)
    deadline = time.monotonic() + 10
    while not redis_up() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert redis_up(), "redis-server did not come back"


# -- S3 (moto) ---------------------------------------------------------------------------------

class MotoS3:
    """moto's threaded server on a fixed port; ``stop()``/``start()`` make the store
    unavailable and back (moto keeps its objects in this process meanwhile)."""

    def __init__(self, port: int):
        self.port, self.server = port, None

    @property
    def endpoint(self) -> str:
        return f"127.0.0.1:{self.port}"

    def start(self) -> None:
        from moto.server import ThreadedMotoServer

        self.server = ThreadedMotoServer(ip_address="127.0.0.1", port=self.port, verbose=False)
        self.server.start()

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None


# -- the stack ---------------------------------------------------------------------------------

@contextmanager
def own_stack(base: Path, tag: str, **overrides):
    """A Stack on a PostgreSQL schema, Redis queue prefix and moto S3 of its own (settings:
    ``overrides`` on top of the tests' defaults); at the end, even on failure, its workers are
    killed, Redis runs again without this run's keys, moto is stopped and the schema dropped."""
    from splatscan.infra.db import make_engine, make_session_factory, migrate
    from splatscan.infra.settings import Settings, StorageSettings

    ensure_redis()
    schema = f"{tag}_{uuid.uuid4().hex[:10]}"
    engine = make_engine(PG_URL, schema)
    migrate(engine)
    moto = MotoS3(free_port())
    moto.start()
    settings = Settings(**{
        "environment": "test", "database_url": PG_URL, "database_schema": schema,
        "storage": StorageSettings(backend="s3", endpoint=moto.endpoint, access_key="testing",
                                   secret_key=f"{tag}-s3-secret-{uuid.uuid4().hex[:12]}",
                                   bucket=f"{tag}-{uuid.uuid4().hex[:8]}", region="us-east-1"),
        "broker_url": f"redis://127.0.0.1:6379/{REDIS_DB}", "queue_prefix": f"{tag}-{uuid.uuid4().hex[:8]}",
        "visibility_timeout_s": VISIBILITY_S, "work_dir": base / "api-work",
        "api_key_pepper": f"{tag}-pepper-{uuid.uuid4().hex[:12]}", "rate_limit_per_s": 1000.0,
        "rate_limit_burst": 1000, "heartbeat_s": 1.0, **overrides})
    st = Stack(settings, make_session_factory(engine), engine, moto, base)
    try:
        yield st
    finally:
        st.stop_all()
        ensure_redis()
        st.clean_redis()
        moto.stop()
        drop_test_schema(engine, schema)


class Stack:
    def __init__(self, settings, sessions, engine, moto: MotoS3, base: Path):
        self.settings, self.sessions, self.engine, self.moto, self.base = settings, sessions, engine, moto, base
        self.control = base / "control"
        self.control.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}

    # workers
    def env(self, stage: str) -> dict:
        s, st = self.settings, self.settings.storage
        env = {k: v for k, v in os.environ.items() if not k.startswith("SPLATSCAN_")}
        env.update({
            "SPLATSCAN_ENVIRONMENT": "test", "SPLATSCAN_DATABASE_URL": s.database_url,
            "SPLATSCAN_DATABASE_SCHEMA": s.database_schema, "SPLATSCAN_BROKER_URL": s.broker_url,
            "SPLATSCAN_QUEUE_PREFIX": s.queue_prefix, "SPLATSCAN_API_KEY_PEPPER": s.api_key_pepper,
            "SPLATSCAN_WORK_DIR": str(self.base / f"work-{stage}"), "SPLATSCAN_STORAGE__BACKEND": "s3",
            "SPLATSCAN_STORAGE__ENDPOINT": st.endpoint, "SPLATSCAN_STORAGE__ACCESS_KEY": st.access_key,
            "SPLATSCAN_STORAGE__SECRET_KEY": st.secret_key, "SPLATSCAN_STORAGE__BUCKET": st.bucket,
            "SPLATSCAN_STORAGE__REGION": st.region, "SPLATSCAN_VISIBILITY_TIMEOUT_S": str(s.visibility_timeout_s),
            "SPLATSCAN_HEARTBEAT_S": "1", "PGAPPNAME": self.app_name(stage), "RELIABILITY_DIR": str(self.control),
            "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"})
        return env

    def app_name(self, stage: str) -> str:
        return f"rel-{stage}-{self.settings.queue_prefix}"[:63]

    def start_worker(self, stage: str, *, name: str | None = None, command: list[str] | None = None,
                     env: dict | None = None) -> None:
        """A worker of ``stage`` under ``name`` (default: the stage), logged to base/<name>.log: the
        pause hook's (``pause_worker.py``), or ``command`` with ``env`` on top of ``env(stage)``."""
        name = name or stage
        log = self.base / f"{name}.log"
        self.logs[name] = log
        command = command or [sys.executable, str(Path(__file__).with_name("pause_worker.py")), stage, "--pool", "solo"]
        with open(log, "a") as f:
            self.procs[name] = subprocess.Popen(command, cwd=ROOT, env={**self.env(stage), **(env or {})}, stdout=f,
                                                stderr=subprocess.STDOUT, start_new_session=True)

    def kill_worker(self, stage: str) -> None:
        p = self.procs.pop(stage)
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=10)

    def stop_all(self) -> None:
        for stage in list(self.procs):
            p = self.procs.pop(stage)
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)

    def log_tail(self, n: int = 3000) -> str:
        return "\n".join(f"--- {s} ---\n{p.read_text()[-n:]}" for s, p in self.logs.items() if p.exists())

    # the pause hook (pause_worker.py)
    def arm(self, stage: str) -> None:
        (self.control / f"arm-{stage}").write_text("")

    def wait_paused(self, stage: str, timeout: float = 90) -> int:
        path = self.control / f"paused-{stage}"
        timeout = scaled(timeout)
        deadline = time.monotonic() + timeout
        while not path.exists():
            if time.monotonic() > deadline:
                raise AssertionError(f"{stage} never paused\n{self.log_tail()}")
            time.sleep(0.1)
        time.sleep(0.05)
        return int(path.read_text().split()[0])

    def forget_pause(self, stage: str) -> None:
        """After the paused worker was killed: its marker goes, no release is left lying."""
        (self.control / f"paused-{stage}").unlink(missing_ok=True)
        (self.control / f"release-{stage}").unlink(missing_ok=True)

    def release(self, stage: str) -> None:
        (self.control / f"release-{stage}").write_text("")

    # database
    def terminate_worker_connections(self, stage: str) -> int:
        with self.engine.begin() as conn:
            return len(conn.execute(text("SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                                         "WHERE application_name = :n"), {"n": self.app_name(stage)}).all())

    def clean_redis(self) -> None:
        try:
            r = redis.Redis.from_url(self.settings.broker_url)
            for key in r.scan_iter(f"*{self.settings.queue_prefix}*"):
                r.delete(key)
            for key in r.scan_iter("_kombu.binding*"):  # the exchange tables name our queues too
                if r.type(key) == b"set":
                    gone = [m for m in r.smembers(key) if self.settings.queue_prefix.encode() in m]
                    if gone:
                        r.srem(key, *gone)
        except redis.RedisError:
            pass

    # jobs
    def wait_job(self, client, job_id: str, auth: dict, timeout: float = 120, until=("succeeded", "failed",
                                                                                   "cancelled")) -> dict:
        timeout = scaled(timeout)
        deadline = time.monotonic() + timeout
        job = None
        while time.monotonic() < deadline:
            r = client.get(f"/v1/jobs/{job_id}", headers=auth)
            if r.status_code == 200:
                job = r.json()
                if job["status"] in until:
                    return job
            time.sleep(0.3)
        raise AssertionError(f"job {job_id} still {job and job['status']} after {timeout}s: "
                             f"{job and job['stage_runs']}\n{self.log_tail()}")

    def wait_stage(self, client, job_id: str, auth: dict, stage: str, status: str, timeout: float = 90) -> dict:
        timeout = scaled(timeout)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            job = client.get(f"/v1/jobs/{job_id}", headers=auth).json()
            run = next(r for r in job["stage_runs"] if r["stage"] == stage)
            if run["status"] == status:
                return job
            time.sleep(0.2)
        raise AssertionError(f"{stage} of {job_id} never {status}: {job['stage_runs']}\n{self.log_tail()}")


def new_scan(client, auth: dict, archive: bytes, name: str = "rel") -> str:
    from fabricate import CLASSES

    r = client.post("/v1/scans", json={"name": name, "classes": CLASSES}, headers=auth)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    r = client.put(f"/v1/scans/{sid}/reconstruction", content=archive, headers=auth)
    assert r.status_code == 200, r.text
    return sid


def all_assets(client, sid: str, auth: dict) -> list[dict]:
    items, cursor = [], None
    while True:
        page = client.get(f"/v1/scans/{sid}/assets", headers=auth,
                          params={"sort": "id", "limit": 50, **({"cursor": cursor} if cursor else {})}).json()
        items += page["items"]
        if not (cursor := page["next_cursor"]):
            return items


def result_objects(client, sid: str, auth: dict) -> tuple[list[dict], list[str]]:
    """codebook.json's objects from the result archive, and the archive's member names."""
    res = client.get(f"/v1/scans/{sid}/result", headers=auth)
    assert res.status_code == 200, res.text
    with tarfile.open(fileobj=io.BytesIO(res.content)) as t:
        return json.load(t.extractfile("result/codebook.json"))["objects"], t.getnames()


def assert_one_complete_inventory(stack: Stack, client, sid: str, job_id: str, auth: dict) -> list[dict]:
    """The scan lists exactly the codebook of ``job_id``: one asset per codebook object, every
    object once, one result prefix in the store and no half-written objects."""
    from splatscan.infra import layout
    from splatscan.infra.storage import make_storage

    items = all_assets(client, sid, auth)
    objects, names = result_objects(client, sid, auth)
    assert objects, "the codebook found no objects"
    assert [(a["id"], a["label"], a["center"]) for a in items] == [(o["id"], o["label"], o["center"]) for o in objects]
    assert len({a["id"] for a in items}) == len(items)
    summary = client.get(f"/v1/scans/{sid}/assets/summary", headers=auth).json()
    assert summary["job_id"] == job_id and summary["total"] == len(objects)
    storage = make_storage(stack.settings)
    keys = [o.key for o in storage.list(f"scans/{sid}/results")]
    assert {k.split("/")[3] for k in keys} == {job_id}, keys
    assert not [k for k in storage.list(layout.scan_prefix(sid)) if k.key.endswith((".part", ".tmp"))]
    return items
