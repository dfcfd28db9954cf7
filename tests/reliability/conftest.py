"""Fixtures of the reliability suite: the service tests' PostgreSQL schema / API fixtures
(tests/services/fixtures.py), and the live stack (stack.py) for the fault and load tests."""

from __future__ import annotations

import sys
import uuid
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "services"))

from fixtures import *  # noqa: E402,F401,F403
from fixtures import PG_URL, free_port  # noqa: E402

import stack as stack_mod  # noqa: E402


@pytest.fixture(scope="session")
def live_stack(tmp_path_factory):
    """Stack with a detection and a codebook worker running, on a PostgreSQL schema of its
    own (so the watchdog sweeps only its jobs); everything stopped, the schema dropped, the
    Redis keys of this run removed and redis-server running again at teardown, even on failure."""
    from splatscan.infra.db import drop_schema, make_engine, migrate
    from splatscan.infra.settings import Settings, StorageSettings

    stack_mod.ensure_redis()
    schema = f"rel_{uuid.uuid4().hex[:10]}"
    engine = make_engine(PG_URL, schema)
    migrate(engine)
    base = tmp_path_factory.mktemp("stack")
    moto = stack_mod.MotoS3(free_port())
    moto.start()
    prefix = f"rel-{uuid.uuid4().hex[:8]}"
    settings = Settings(
        environment="test", database_url=PG_URL, database_schema=schema,
        storage=StorageSettings(backend="s3", endpoint=moto.endpoint, access_key="testing",
                                secret_key=f"rel-s3-secret-{uuid.uuid4().hex[:12]}",
                                bucket=f"rel-{uuid.uuid4().hex[:8]}", region="us-east-1"),
        broker_url=f"redis://127.0.0.1:6379/{stack_mod.REDIS_DB}", queue_prefix=prefix,
        visibility_timeout_s=stack_mod.VISIBILITY_S, work_dir=base / "api-work",
        api_key_pepper=f"rel-pepper-{uuid.uuid4().hex[:12]}",
        max_upload_bytes=64 * 1024 * 1024, rate_limit_per_s=1000.0, rate_limit_burst=1000, heartbeat_s=1.0)
    from splatscan.infra.db import make_session_factory

    st = stack_mod.Stack(settings, make_session_factory(engine), engine, moto, base)
    try:
        for stage in ("detection", "codebook"):
            st.start_worker(stage)
        yield st
    finally:
        st.stop_all()
        stack_mod.ensure_redis()
        st.clean_redis()
        moto.stop()
        engine.dispose()
        admin = make_engine(PG_URL)
        drop_schema(admin, schema)
        admin.dispose()


@pytest.fixture(scope="session")
def live_api(live_stack):
    """(TestClient, app) on the live stack: the real Celery enqueuer."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    app = create_app(live_stack.settings, sessions=live_stack.sessions)
    with TestClient(app) as client:
        yield client, app


@pytest.fixture
def live_auth(live_stack):
    from fixtures import new_key

    return new_key(live_stack.sessions, f"org-{uuid.uuid4().hex[:6]}", pepper=live_stack.settings.api_key_pepper)
