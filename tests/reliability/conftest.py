"""Fixtures of the reliability suite: the service tests' PostgreSQL schema / API fixtures
(tests/services/fixtures.py), and the live stack (stack.py) for the fault and load tests."""

from __future__ import annotations

import sys
import uuid
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "services"))

import stack as stack_mod  # noqa: E402
from fixtures import *  # noqa: E402,F401,F403


@pytest.fixture(scope="session")
def live_stack(tmp_path_factory):
    """Stack with a detection and a codebook worker running, on a PostgreSQL schema of its
    own (so the watchdog sweeps only its jobs); everything stopped, the schema dropped, the
    Redis keys of this run removed and redis-server running again at teardown, even on failure."""
    with stack_mod.own_stack(tmp_path_factory.mktemp("stack"), "rel", max_upload_bytes=64 * 1024 * 1024) as st:
        for stage in ("detection", "codebook"):
            st.start_worker(stage)
        yield st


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
