"""Security: hashed keys compared in constant time, organisation isolation of every route
(generated from the OpenAPI route list), pre-signed URL expiry, request size limits, per-key
rate limits, no keys or secrets in logs."""

from __future__ import annotations

import hashlib
import hmac
import logging
import re
import uuid
from datetime import UTC, datetime

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from fixtures import RecordingEnqueuer, new_key
from stack import fabricated_archive, new_scan

PUBLIC_ROUTES = {("GET", "/health")}  # the only routes that need no key
# the web app's page and an empty icon: static, no data, not API routes
WEB_PAGE = {("GET", "/"), ("GET", "/favicon.ico")}
# how the isolation test fills each path parameter; a route with a parameter not listed
# here fails the test until it is added (so no new route escapes the check)
PATH_PARAMS = {"scan_id": "scan", "job_id": "job", "object_id": "object", "fmt": "csv", "key_id": "key",
               "webhook_id": "webhook", "name": "checks_file", "room_id": "room", "comparison_id": "comparison",
               "view": "view", "upload_id": "upload", "number": "part", "storey": "storey",
               "edit_id": "edit"}
# routes a signature in the URL authorises, not a key (the local store's part uploads, as S3's
# pre-signed URLs): without a valid signature they answer 403 whoever asks
SIGNED_ROUTES = {("PUT", "/v1/scans/{scan_id}/video/uploads/{upload_id}/parts/{number}")}
JSON_BODIES = {("POST", "/v1/scans"): {"name": "b-scan", "classes": ["door"]},
               ("POST", "/v1/scans/{scan_id}/jobs"): {"to_stage": "codebook"},
               ("POST", "/v1/scans/{scan_id}/video/complete"): {}}


def _app(settings, sessions, **overrides):
    from services.api.app import create_app

    return create_app(settings.model_copy(update=overrides), enqueuer=RecordingEnqueuer(), sessions=sessions)


# -- keys -------------------------------------------------------------------------------------

def test_keys_are_stored_as_hmac_and_checked_in_constant_time(sessions, monkeypatch):
    from splatscan.infra import keys
    from splatscan.infra.db import ApiKey

    with sessions.begin() as s:
        row, token = keys.create_key(s, f"org-{uuid.uuid4().hex[:6]}", "pepper-1")
        row_id = row.id
    with sessions() as s:
        stored = s.get(ApiKey, row_id)
        assert stored.key_hash == hmac.new(b"pepper-1", token.encode(), hashlib.sha256).hexdigest()
        assert token.split("_", 2)[2] not in (stored.key_hash + stored.key_id + stored.name)
        calls = []
        real = hmac.compare_digest
        monkeypatch.setattr(keys.hmac, "compare_digest", lambda a, b: calls.append((a, b)) or real(a, b))
        assert keys.authenticate(s, token, "pepper-1").id == row_id
        wrong = token[:-2] + ("AA" if not token.endswith("AA") else "BB")
        assert keys.authenticate(s, wrong, "pepper-1") is None
        assert len(calls) == 2, "the stored hash must be compared with hmac.compare_digest"
        assert all(len(a) == len(b) == 64 for a, b in calls)  # digests, never raw tokens


# -- organisation isolation, from the OpenAPI route list ----------------------------------------

@pytest.fixture
def org_a_world(settings, sessions, tmp_path):
    """Org A with one of everything: a scan with an imported reconstruction, a job, an
    inventory with a thumbnail, a result directory, an evaluation and an inspector's edit."""
    from fabricate import make_result

    from splatscan import inventory
    from splatscan.infra import layout, records
    from splatscan.infra.storage import put_tree
    from splatscan.scene import ScanDir

    app = _app(settings, sessions)
    client = TestClient(app)
    auth_a = new_key(sessions, f"org-a-{uuid.uuid4().hex[:6]}")
    sid = new_scan(client, auth_a, fabricated_archive(tmp_path, with_gt=True), name="secret-scan-of-org-a")
    job = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook"}, headers=auth_a).json()["id"]
    root = tmp_path / "a-scan"
    from fabricate import make_scan
    make_scan(root)
    out = tmp_path / "a-result"
    make_result(ScanDir(root), out)
    storage = app.state.storage
    put_tree(storage, layout.result_prefix(sid, job), out)
    thumb = f"{layout.result_prefix(sid, job)}/thumbnails/1.jpg"
    storage.put_stream(thumb, __import__("io").BytesIO(b"\xff\xd8jpeg"))
    with sessions.begin() as s:
        records.replace_inventory(s, sid, job, inventory.read_inventory(out), {1: thumb})
        records.record_evaluation(s, sid, job, {"format": "splatscan-metrics/1", "secret": "org-a-metric"})
        # a comparison of the scan with itself, as the compare stage records it
        from splatscan.infra.db import Comparison

        comparison = Comparison(scan_id=sid, baseline_scan_id=sid, baseline_job_id=job, result_job_id=job, job_id=job)
        s.add(comparison)
        s.flush()
        records.record_comparison(s, comparison.id, sid, job, {"format": "splatscan-changes/1", "changes": [],
                                                               "summary": {"unchanged": 0}})
        comparison_id = comparison.id
    view = ScanDir(root).view_names[0]
    upload = client.post(f"/v1/scans/{sid}/video/uploads", json={"filename": "site.mp4", "size": 1024**2},
                         headers=auth_a)
    assert upload.status_code == 201, upload.text
    edited = client.patch(f"/v1/scans/{sid}/assets/1", json={"attributes": {"tag": "A-1"}}, headers=auth_a)
    assert edited.status_code == 200, edited.text
    return {"app": app, "client": client, "auth_a": auth_a, "scan": sid, "job": job, "object": 1, "csv": "csv",
            "edit": edited.headers["X-Edit-Ids"].split(",")[0],
            "upload": upload.json()["upload_id"], "part": 1,
            "comparison": comparison_id, "view": view, "checks_file": "floorplan.png", "storey": "L0", "room": "L0-R01",
            "key": auth_a["Authorization"].split("_")[1], "webhook": _webhook(client, auth_a)}


def _webhook(client, auth) -> str:
    r = client.post("/v1/webhooks", json={"url": "https://8.8.8.8/hook-of-org-a", "events": ["job.failed"]},
                    headers=auth)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _routes(app):
    spec = app.openapi()
    documented = {(m.upper(), p) for p, ops in spec["paths"].items() for m in ops}
    real = {(m, r.path) for r in app.routes if isinstance(r, APIRoute) for m in r.methods if m != "HEAD"}
    real -= WEB_PAGE
    assert real <= documented, f"routes missing from the OpenAPI spec (and from this test): {real - documented}"
    return sorted(documented), spec


def _call(client, method, template, world, headers):
    names = re.findall(r"{(\w+)}", template)
    unknown = [n for n in names if n not in PATH_PARAMS]
    assert not unknown, f"{method} {template}: path parameter(s) {unknown} unknown to the isolation test; " \
                        "add them to PATH_PARAMS with a value that names org A's resource"
    path = template
    for n in names:
        path = path.replace("{" + n + "}", str(world[PATH_PARAMS[n]]))
    kwargs = {}
    if method in ("POST", "PUT", "PATCH"):
        if (method, template) in JSON_BODIES:
            kwargs["json"] = JSON_BODIES[(method, template)]
        elif method == "PUT":
            kwargs["content"] = b"not really a file"
        else:
            kwargs["json"] = {}
    if template.endswith("/events"):  # server-sent events: a queued job's stream does not end, so its status
        with client.stream(method, path, headers=headers) as r:
            if r.status_code != 200:
                r.read()
        return r
    return client.request(method, path, headers=headers, **kwargs)


def test_every_route_is_isolated_between_organisations(org_a_world, sessions):
    world, client = org_a_world, org_a_world["client"]
    routes, _ = _routes(world["app"])
    auth_b = new_key(sessions, f"org-b-{uuid.uuid4().hex[:6]}")
    before = client.get(f"/v1/scans/{world['scan']}", headers=world["auth_a"]).json()
    checked = []
    for method, template in routes:
        if (method, template) in PUBLIC_ROUTES:
            continue
        if (method, template) in SIGNED_ROUTES:  # no signature: refused with a key of either org or none
            for headers in ({}, auth_b, world["auth_a"]):
                assert _call(client, method, template, world, headers).status_code in (403, 422), (method, template)
            checked.append((method, template))
            continue
        # no key, and a key of another organisation
        assert _call(client, method, template, world, {}).status_code == 401, (method, template)
        r = _call(client, method, template, world, auth_b)
        text = r.text
        assert "secret-scan-of-org-a" not in text and "org-a-metric" not in text, (method, template, text[:300])
        if "{" in template:
            assert r.status_code == 404, (method, template, r.status_code, text[:300])
        else:
            assert r.status_code < 500 and world["scan"] not in text, (method, template, r.status_code)
        if method == "GET":  # the same request with A's key reaches the resource: the test can fail
            ra = _call(client, method, template, world, world["auth_a"])
            # 409: A reached the resource (B got 404), which needs a stage A's scan has not run
            # (the register, the checks, a comparison's figure); the answer says so
            reached = ra.status_code == 200 or (ra.status_code == 409 and "problems/conflict" in ra.text)
            assert reached, (method, template, ra.status_code, ra.text[:300])
        checked.append((method, template))
    assert len(checked) >= 15, checked
    # nothing B sent changed A's data
    assert client.get(f"/v1/scans/{world['scan']}", headers=world["auth_a"]).json() == before
    job = client.get(f"/v1/jobs/{world['job']}", headers=world["auth_a"]).json()
    assert job["status"] == "queued"


# -- pre-signed URLs ----------------------------------------------------------------------------

def test_presigned_uploads_expire_and_are_capped_in_size(settings, sessions, s3_settings, auth):
    """The upload's validity and its size range are signed into its POST policy (SigV4; S3
    and MinIO enforce both; moto does not, so the signed policy is asserted): expiry after
    presign_expiry_s, exactly the scan's video key, at most max_upload_bytes."""
    import base64
    import json

    from services.api.app import create_app
    from splatscan.infra.settings import Settings

    app = create_app(settings.model_copy(update={"storage": s3_settings, "presign_expiry_s": 120,
                                                  "max_upload_bytes": 5 * 1024**3}),
                     enqueuer=RecordingEnqueuer(), sessions=sessions)
    client = TestClient(app)
    sid = client.post("/v1/scans", json={"name": "p", "classes": ["door"]}, headers=auth).json()["id"]
    body = client.post(f"/v1/scans/{sid}/video/upload-url", headers=auth).json()
    fields = body["fields"]
    policy = json.loads(base64.b64decode(fields["policy"]))
    expires = datetime.strptime(policy["expiration"], "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=UTC)
    assert body["expires_s"] == 120 and 100 < (expires - datetime.now(UTC)).total_seconds() <= 120
    assert ["content-length-range", 1, 5 * 1024**3] in policy["conditions"]
    assert ["eq", "$key", body["key"]] in policy["conditions"] and body["key"] == f"scans/{sid}/source/video.mp4"
    # the signature is SigV4 over the policy with the storage's secret: recomputed here it
    # matches; a policy with another size range does not
    def signature(policy_b64: str) -> str:
        date, scope = fields["x-amz-date"], fields["x-amz-credential"].split("/", 1)[1]
        key = ("AWS4" + s3_settings.secret_key).encode()
        for part in scope.split("/"):
            key = hmac.new(key, part.encode(), hashlib.sha256).digest()
        assert date.startswith(scope.split("/")[0])
        return hmac.new(key, policy_b64.encode(), hashlib.sha256).hexdigest()

    assert signature(fields["policy"]) == fields["x-amz-signature"]
    bigger = {**policy, "conditions": [c if c[0] != "content-length-range" else ["content-length-range", 1, 10**15]
                                       for c in policy["conditions"]]}
    assert signature(base64.b64encode(json.dumps(bigger).encode()).decode()) != fields["x-amz-signature"]
    for bad in (0, 8 * 24 * 3600):  # S3 refuses URLs valid longer than 7 days; 0 is never valid
        with pytest.raises(ValueError):
            Settings(presign_expiry_s=bad)


# -- size limits --------------------------------------------------------------------------------

def test_request_bodies_over_the_limits_are_refused_and_nothing_is_stored(settings, sessions, auth):
    app = _app(settings, sessions, max_request_bytes=4096, max_upload_bytes=64 * 1024)
    client = TestClient(app)
    sid = client.post("/v1/scans", json={"name": "s", "classes": ["door"]}, headers=auth).json()["id"]
    r = client.post("/v1/scans", json={"name": "x" * 10_000, "classes": ["door"]}, headers=auth)
    assert r.status_code == 413 and "4096-byte limit" in r.json()["detail"]
    big = b"\0" * (65 * 1024)
    r = client.put(f"/v1/scans/{sid}/video", content=big, headers=auth)
    assert r.status_code == 413, r.text

    def chunks():  # no Content-Length: the limit applies while the body streams
        for _ in range(20):
            yield b"\0" * 8192

    r = client.put(f"/v1/scans/{sid}/video", content=chunks(), headers=auth)
    assert r.status_code == 413, r.text
    scan = client.get(f"/v1/scans/{sid}", headers=auth).json()
    assert scan["video_bytes"] is None
    assert list(app.state.storage.list(f"scans/{sid}")) == []
    assert not list((settings.work_dir / "uploads").glob("upload-*"))  # temporary files removed


# -- rate limits --------------------------------------------------------------------------------

def test_each_key_is_rate_limited_on_its_own(settings, sessions, auth):
    app = _app(settings, sessions, rate_limit_per_s=0.5, rate_limit_burst=5)
    client = TestClient(app)
    other = new_key(sessions, f"org-{uuid.uuid4().hex[:6]}")
    codes = [client.get("/v1/scans", headers=auth).status_code for _ in range(6)]
    assert codes == [200] * 5 + [429]
    r = client.get("/v1/scans", headers=auth)
    assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1 and "rate limit" in r.json()["detail"]
    assert client.get("/v1/scans", headers=other).status_code == 200  # another key has its own bucket
    # a forged key with A's key id but a wrong secret does not drain A's bucket (nor reach data)
    key_id = auth["Authorization"].split("_")[1]
    forged = {"Authorization": f"Bearer ssk_{key_id}_forged"}
    assert [client.get("/v1/scans", headers=forged).status_code for _ in range(5)] == [401] * 5
    assert client.get("/v1/scans", headers=other).status_code == 200
    assert client.get("/health").status_code == 200  # health checks are not limited


def test_invalid_keys_are_rate_limited_per_client_address(settings, sessions, auth):
    """A fresh random token per request gets no fresh burst: refused credentials count against
    the address (before: each token had a bucket of its own). A key that works is not held up
    by the address's failures."""
    import secrets

    client = TestClient(_app(settings, sessions))
    assert client.get("/v1/scans", headers=auth).status_code == 200  # the real key is known good
    codes = [client.get("/v1/scans", headers={"Authorization": f"Bearer ssk_{secrets.token_hex(6)}_"
                                                                f"{secrets.token_urlsafe(32)}"}).status_code
             for _ in range(30)]
    assert codes[:20] == [401] * 20 and set(codes[20:]) == {429}, codes
    r = client.get("/v1/scans", headers={"Authorization": "Bearer ssk_0_new"})
    assert r.status_code == 429 and "invalid API keys" in r.json()["detail"] and int(r.headers["Retry-After"]) >= 1
    assert client.get("/v1/scans", headers=auth).status_code == 200


def test_token_buckets_refill():
    from services.api.middleware import TokenBuckets

    now = [0.0]
    b = TokenBuckets(rate_per_s=2.0, burst=2, clock=lambda: now[0])
    assert [b.take("k") for _ in range(2)] == [0.0, 0.0]
    assert b.take("k") == pytest.approx(0.5)
    now[0] += 0.5
    assert b.take("k") == 0.0


# -- logs ---------------------------------------------------------------------------------------

def test_no_keys_or_secrets_reach_the_logs(settings, sessions, caplog, tmp_path):
    secret_pepper = f"pepper-{uuid.uuid4().hex}"
    db_password = f"pw{uuid.uuid4().hex[:12]}"
    app = _app(settings, sessions, api_key_pepper=secret_pepper)
    client = TestClient(app)
    auth = new_key(sessions, f"org-{uuid.uuid4().hex[:6]}", pepper=secret_pepper)
    token = auth["Authorization"].split()[1]
    caplog.set_level(logging.DEBUG)
    with caplog.at_level(logging.DEBUG):
        sid = client.post("/v1/scans", json={"name": "logs", "classes": ["door"]}, headers=auth).json()["id"]
        client.get("/v1/scans", headers={"Authorization": token[:-3] + "xyz"})
        client.put(f"/v1/scans/{sid}/reconstruction", content=b"garbage", headers=auth)
        client.get(f"/v1/scans/{sid}/assets", headers=auth, params={"box": "1,2"})
        # code that carelessly logs a credential, a secret, a URL with a password, a traceback
        log = logging.getLogger("splatscan.careless")
        log.info("request with key %s", token)
        log.warning("headers: {'authorization': 'Bearer %s'}", token)
        log.info(f"pepper is {secret_pepper}")
        from splatscan.infra.log_redaction import install_log_redaction
        install_log_redaction([db_password])
        log.error("connecting to postgresql://splat:%s@db:5432/x", db_password)
        try:
            raise RuntimeError(f"failed with {token}")
        except RuntimeError:
            log.exception("boom")
    text = caplog.text + "\n".join(r.getMessage() + (r.exc_text or "") for r in caplog.records)
    assert caplog.records and "[redacted]" in text
    for secret in (token, token.split("_", 2)[2], secret_pepper, db_password):
        assert secret not in text


def test_redaction_keeps_uvicorn_access_log_working():
    """A redacted record keeps its args' shape: uvicorn's access formatter unpacks them."""
    import io

    from uvicorn.logging import AccessFormatter

    from splatscan.infra.log_redaction import install_log_redaction

    install_log_redaction()
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    handler.setFormatter(AccessFormatter('%(client_addr)s - "%(request_line)s" %(status_code)s'))
    log = logging.getLogger(f"uvicorn.access.test-{uuid.uuid4().hex[:6]}")
    log.addHandler(handler)
    log.propagate, log.level = False, logging.INFO
    log.info('%s - "%s %s HTTP/%s" %d', "127.0.0.1:5000", "GET", "/v1/scans?k=ssk_0a1b_S3cr3t-x", "1.1", 200)
    log.info('%s - "%s %s HTTP/%s" %d', "127.0.0.1:5000", "GET", "/health", "1.1", 200)
    lines = stream.getvalue().splitlines()
    assert lines == ['127.0.0.1:5000 - "GET /v1/scans?k=[redacted] HTTP/1.1" 200 OK',
                     '127.0.0.1:5000 - "GET /health HTTP/1.1" 200 OK']


@pytest.mark.parametrize("override, named", [
    ({"api_key_pepper": "change-me-to-a-long-random-secret"}, "SPLATSCAN_API_KEY_PEPPER"),
    ({"api_key_pepper": "dev-pepper-change-me"}, "SPLATSCAN_API_KEY_PEPPER"),
    ({"storage": {"backend": "s3", "access_key": "app", "secret_key": "splatscan-secret"}}, "SECRET_KEY"),
    ({"storage": {"backend": "s3", "access_key": "minioadmin", "secret_key": "x" * 40}}, "ACCESS_KEY"),
    ({"database_url": "postgresql+psycopg://splatscan:splatscan@postgres:5432/splatscan"}, "SPLATSCAN_DATABASE_URL"),
])
def test_production_refuses_every_default_secret(override, named):
    """Before: only the development pepper was refused."""
    from pydantic import ValidationError

    from splatscan.infra.settings import Settings

    good = {"environment": "production", "api_key_pepper": "p" * 64,
            "database_url": "postgresql+psycopg://app:Zq8-long-random@db:5432/app",
            "storage": {"backend": "s3", "access_key": "app", "secret_key": "s" * 40}}
    Settings(_env_file=None, **good)  # real secrets pass
    with pytest.raises(ValidationError, match=named):
        Settings(_env_file=None, **{**good, **override})
