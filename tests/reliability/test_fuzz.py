"""Fuzzing: schemathesis generates requests from the API's OpenAPI spec, for every operation,
bounded by the work (a few examples each, no per-example deadline and no wall-clock cap, so a
slow machine sends the same requests, only later),
authenticated with a real key and with paths that name a real scan half of the time. The raw
uploads (video, reconstruction and ground-truth archives) get generated bodies of their
declared media types too. No request may produce a 5xx, and every error is problem details."""

from __future__ import annotations

import uuid

import pytest
import schemathesis
from fixtures import RecordingEnqueuer, new_key
from hypothesis import HealthCheck
from hypothesis import settings as hsettings
from stack import fabricated_archive, new_scan

MAX_EXAMPLES = 6
# the uploads' media types: raw bytes, sent as they are (schemathesis knows octet-stream)
schemathesis.serializer.alias(["video/mp4", "application/gzip", "application/x-tar", "application/zip"],
                              "application/octet-stream")


def _is_problem(response) -> bool:
    types = response.headers.get("content-type") or response.headers.get("Content-Type") or ""
    types = [types] if isinstance(types, str) else types  # schemathesis' responses: lists of values
    return (any(t.startswith("application/problem+json") for t in types)
            and isinstance(response.json().get("detail"), str))


@pytest.fixture(scope="module")
def fuzz_world(pg_schema, tmp_path_factory):
    from fastapi.testclient import TestClient
    from fixtures import PG_URL

    from services.api.app import create_app
    from splatscan.infra.db import make_session_factory
    from splatscan.infra.settings import Settings, StorageSettings

    tmp = tmp_path_factory.mktemp("fuzz")
    sessions = make_session_factory(pg_schema[0])
    settings = Settings(environment="test", database_url=PG_URL, database_schema=pg_schema[1],
                        storage=StorageSettings(backend="local", root=tmp / "objects"), work_dir=tmp / "work",
                        api_key_pepper="test-pepper", max_upload_bytes=1024 * 1024,
                        rate_limit_per_s=10_000, rate_limit_burst=10_000)
    app = create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)
    auth = new_key(sessions, f"fuzz-{uuid.uuid4().hex[:6]}")
    sid = new_scan(TestClient(app), auth, fabricated_archive(tmp), name="fuzz")
    return {"app": app, "auth": auth, "scan": sid}


def test_no_generated_request_makes_the_api_fail(fuzz_world):
    """Every operation of the spec, MAX_EXAMPLES generated requests each (schemathesis +
    hypothesis, derandomized so a failure reproduces), however long the machine takes."""
    from hypothesis import given

    schema = schemathesis.openapi.from_asgi("/openapi.json", fuzz_world["app"])
    sent, failures, operations = [0], [], []
    uploads: dict[str, int] = {}  # PUT operation -> generated requests that carried a body
    not_problems = []
    for result in schema.get_all_operations():
        op = result.ok()
        operations.append(f"{op.method.upper()} {op.path}")
        if op.method.upper() == "PUT":
            uploads[op.path] = 0

        @given(case=op.as_strategy())
        @hsettings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True, database=None,
                   suppress_health_check=list(HealthCheck))
        def run(operation, case):  # this iteration's operation as an argument (@given refuses defaults)
            if case.path_parameters and "scan_id" in case.path_parameters and sent[0] % 2 == 0:
                case.path_parameters["scan_id"] = fuzz_world["scan"]
            sent[0] += 1
            if operation.method.upper() == "PUT" and case.body is not None:
                uploads[operation.path] += 1
            response = case.call(headers=fuzz_world["auth"])
            if response.status_code >= 400 and not _is_problem(response):
                not_problems.append((case.method, case.formatted_path, response.status_code, response.text[:200]))
            # 501 is the local store's deliberate answer to "give me a pre-signed URL"
            deliberate = response.status_code == 501 and operation.path.endswith("/upload-url")
            if response.status_code >= 500 and not deliberate:
                failures.append((case.method, case.formatted_path, case.query, response.status_code,
                                 response.text[:300]))

        run(op)
    assert len(operations) >= 15, operations
    assert sent[0] >= len(operations), f"only {sent[0]} requests were sent for {len(operations)} operations"
    assert not failures, failures[:5]
    assert not not_problems, not_problems[:5]
    assert {"/v1/scans/{scan_id}/video", "/v1/scans/{scan_id}/reconstruction",
            "/v1/scans/{scan_id}/ground-truth"} <= set(uploads), uploads
    assert all(uploads.values()), f"uploads without generated bodies: {uploads}"
