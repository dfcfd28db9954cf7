"""Fixtures of the service and infra tests (tests/infra imports them too): a PostgreSQL schema
of their own (migrated with Alembic, dropped at the end), an S3 endpoint (moto's server over
HTTP, reached through minio), a local object store, an API client with an API key."""

from __future__ import annotations

import contextlib
import socket
import sys
import uuid
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from splatscan.infra.db import drop_schema, make_engine, make_session_factory, migrate  # noqa: E402
from splatscan.infra.settings import Settings, StorageSettings  # noqa: E402

PG_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def served(app):
    """The app on a real uvicorn server on 127.0.0.1 (a free port), in a thread: yields its base URL."""
    import threading
    import time

    import uvicorn

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(30)


def drop_test_schema(engine, schema: str) -> None:
    """The end of a test schema: its engine closed, the schema dropped."""
    engine.dispose()
    admin = make_engine(PG_URL)
    drop_schema(admin, schema)
    admin.dispose()


@pytest.fixture(scope="session")
def pg_schema():
    """A fresh schema in the `test` database, migrated to head; dropped afterwards."""
    schema = f"t_{uuid.uuid4().hex[:10]}"
    engine = make_engine(PG_URL, schema)
    migrate(engine)
    yield engine, schema
    drop_test_schema(engine, schema)


@pytest.fixture(scope="session")
def sessions(pg_schema):
    return make_session_factory(pg_schema[0])


@pytest.fixture(scope="session")
def s3_endpoint():
    """moto in server mode on a free loopback port: a real HTTP S3 endpoint."""
    import logging

    from moto.server import ThreadedMotoServer

    logging.getLogger("werkzeug").setLevel(logging.WARNING)
    port = free_port()
    server = ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    yield f"127.0.0.1:{port}"
    server.stop()


@pytest.fixture
def s3_settings(s3_endpoint) -> StorageSettings:
    return StorageSettings(backend="s3", endpoint=s3_endpoint, access_key="testing", secret_key="testing",
                           bucket=f"b-{uuid.uuid4().hex[:8]}", region="us-east-1")


class RecordingEnqueuer:
    def __init__(self):
        self.sent: list[tuple[str, str]] = []
        self.revoked: list[str] = []

    def enqueue(self, stage: str, job_id: str) -> str:
        self.sent.append((stage, job_id))
        return f"{job_id}-{stage}"

    def revoke(self, task_id: str) -> None:
        self.revoked.append(task_id)


@pytest.fixture
def settings(pg_schema, tmp_path) -> Settings:
    return Settings(environment="test", database_url=PG_URL, database_schema=pg_schema[1],
                    storage=StorageSettings(backend="local", root=tmp_path / "objects"),
                    work_dir=tmp_path / "work", api_key_pepper="test-pepper", max_upload_bytes=4 * 1024 * 1024)


@pytest.fixture
def api(settings, sessions):
    """(TestClient, app) with a recording enqueuer, on the test schema and a local store."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    app = create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)
    with TestClient(app) as client:
        yield client, app


def new_key(sessions, org: str, pepper: str = "test-pepper") -> dict:
    from splatscan.infra.keys import create_key

    with sessions.begin() as s:
        _, token = create_key(s, org, pepper)
    return {"Authorization": f"Bearer {token}"}


@pytest.fixture
def auth(sessions) -> dict:
    return new_key(sessions, f"org-{uuid.uuid4().hex[:6]}")


def import_fabricated(client, auth: dict, root, name: str = "fab") -> str:
    """A new scan holding a fabricated reconstruction with masks (fabricate.make_scan)
    imported through the API; returns its id."""
    import fabricate
    from archives import tar_gz

    sid = client.post("/v1/scans", json={"name": name, "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    scan = fabricate.make_scan(root)
    r = client.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root), headers=auth)
    assert r.status_code == 200, r.text
    return sid


def import_with_inventory(client, app, auth: dict, root) -> tuple[str, str]:
    """A fabricated scan imported through the API (``import_fabricated``) whose current
    inventory is a fabricated codebook result of a succeeded codebook job: (scan id, job id)."""
    import fabricate

    root = Path(root)
    sid = import_fabricated(client, auth, root / "scan")
    scan = fabricate.make_scan(root / "scan2")
    fabricate.make_result(scan, root / "out")
    with app.state.sessions.begin() as s:
        job_id = publish_codebook_result(s, app.state.storage, sid, root / "out")
    return sid, job_id


def publish_codebook_result(s, storage, sid: str, out, params: dict | None = None) -> str:
    """A succeeded codebook job of scan ``sid`` (``params`` its job parameters) whose result is
    the directory ``out``: uploaded under the job's result prefix and recorded as its inventory,
    in the open session ``s``, as the inventory publisher does; its job id."""
    from splatscan import inventory
    from splatscan.infra import layout, records
    from splatscan.infra.db import Job
    from splatscan.infra.storage import put_tree

    job = Job(scan_id=sid, stages=["codebook"], params=params or {}, status="succeeded")
    s.add(job)
    s.flush()
    put_tree(storage, layout.result_prefix(sid, job.id), Path(out))
    records.replace_inventory(s, sid, job.id, inventory.read_inventory(out), {})
    return job.id
