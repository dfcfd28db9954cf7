"""The REST conventions: every error as RFC 9457 problem details, the spec declaring
them and the upload bodies, cursor pages of scans and jobs, job parameters checked at
submit (with torch unimportable, as in the API image), and jobs shown without server paths
or host names."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path

import fabricate
import pytest
from archives import tar_gz
from fixtures import RecordingEnqueuer, new_key

from tests.timing import scaled

PROBLEM_KEYS = {"type", "title", "status", "detail", "instance"}
ROOT = Path(__file__).resolve().parents[2]


def _is_problem(r, status: int, path: str | None = None) -> dict:
    assert r.status_code == status, (r.status_code, r.text)
    assert r.headers["content-type"] == "application/problem+json", r.headers
    body = r.json()
    assert PROBLEM_KEYS <= set(body), body
    assert body["status"] == status and isinstance(body["detail"], str) and body["detail"]
    assert body["type"].startswith("https://splatscan.dev/problems/") and body["title"]
    if path is not None:
        assert body["instance"] == path
    return body


@pytest.fixture
def scan_id(api, auth):
    client, _ = api
    return client.post("/v1/scans", json={"name": "p", "classes": fabricate.CLASSES}, headers=auth).json()["id"]


def test_every_kind_of_error_is_problem_details(api, auth, scan_id, settings, sessions):
    from fastapi.testclient import TestClient

    from services.api.app import create_app
    from splatscan.errors import InputError

    client, app = api
    _is_problem(client.get("/v1/scans"), 401, "/v1/scans")  # HTTPException with a header
    assert client.get("/v1/scans").headers["www-authenticate"] == "Bearer"
    _is_problem(client.get(f"/v1/scans/{'0' * 32}", headers=auth), 404)
    _is_problem(client.get("/v1/no-such-route", headers=auth), 404, "/v1/no-such-route")  # Starlette's own
    _is_problem(client.delete("/health"), 405)
    # FastAPI's request validation: each invalid field named
    body = _is_problem(client.post("/v1/scans", json={"name": "", "classes": ["a", "a"]}, headers=auth), 422)
    assert {(e["location"], e["name"]) for e in body["errors"]} == {("body", "name"), ("body", "classes")}
    assert "appears twice" in body["detail"] and all(e["message"] for e in body["errors"])
    body = _is_problem(client.get("/v1/scans", params={"limit": 0}, headers=auth), 422)
    assert body["errors"] == [{"location": "query", "name": "limit", "message": body["errors"][0]["message"]}]
    # a route's own 422 / 409
    body = _is_problem(client.put(f"/v1/scans/{scan_id}/video?filename=a.txt", content=b"x", headers=auth), 422)
    assert "expected a video" in body["detail"]
    _is_problem(client.post(f"/v1/scans/{scan_id}/ground-truth", headers=auth), 405)
    # the middleware's own answers: 413 and 429
    _is_problem(client.post("/v1/scans", content=b"{" + b" " * (2 * 1024 * 1024) + b"}", headers=auth), 413)
    limited = create_app(settings.model_copy(update={"rate_limit_burst": 1, "rate_limit_per_s": 0.001}),
                         enqueuer=RecordingEnqueuer(), sessions=sessions)
    with TestClient(limited) as c:
        c.get("/v1/scans", headers=auth)
        r = c.get("/v1/scans", headers=auth)
        assert "rate limit" in _is_problem(r, 429, "/v1/scans")["detail"] and int(r.headers["retry-after"]) >= 1

    # the library's errors, and anything unforeseen (no internals in the answer)
    def library_error():
        raise InputError("the scan's masks name 'sofa', not one of its classes")

    def bug():
        raise RuntimeError("secret internal state at /srv/app/x.py")

    app.add_api_route("/v1/_test/library-error", library_error)
    app.add_api_route("/v1/_test/bug", bug)
    assert "sofa" in _is_problem(client.get("/v1/_test/library-error"), 422)["detail"]
    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.get("/v1/_test/bug")
        body = _is_problem(r, 500, "/v1/_test/bug")
        assert "secret" not in r.text and "/srv" not in r.text


def test_the_spec_declares_problems_for_every_operation_and_each_upload_body(api):
    client, _ = api
    spec = client.get("/openapi.json").json()
    problem_ref = {"$ref": "#/components/schemas/Problem"}
    assert {"type", "title", "status", "detail", "instance", "errors"} <= set(
        spec["components"]["schemas"]["Problem"]["properties"])
    assert "HTTPValidationError" not in spec["components"]["schemas"]
    uploads = {}
    for path, item in spec["paths"].items():
        for method, op in item.items():
            responses = op["responses"]
            for code in ("default", *(["429"] if path != "/health" else [])):
                assert responses[code]["content"] == {"application/problem+json": {"schema": problem_ref}}, \
                    (method, path, code)
            if op.get("parameters") or "requestBody" in op:
                assert "422" in responses, (method, path)
            if op.get("security"):
                assert "401" in responses, (method, path)
            if method == "put":
                assert op.get("requestBody", {}).get("required"), f"PUT {path} declares no request body"
                uploads[path] = set(op["requestBody"]["content"])
                assert all(c["schema"] == {"type": "string", "format": "binary"}
                           for c in op["requestBody"]["content"].values())
    archive = {"application/gzip", "application/x-tar", "application/zip", "application/octet-stream"}
    assert uploads == {"/v1/scans/{scan_id}/video": {"video/mp4", "application/octet-stream"},
                       "/v1/scans/{scan_id}/reconstruction": archive,
                       "/v1/scans/{scan_id}/ground-truth": archive,
                       "/v1/scans/{scan_id}/design": {"application/x-step", "application/octet-stream"},
                       "/v1/scans/{scan_id}/video/uploads/{upload_id}/parts/{number}": {"application/octet-stream"}}


def _follow(client, url: str, auth: dict) -> tuple[list[dict], list[int]]:
    """Every item over the pages from ``url``, following the Link header (and checking the
    body's ``next`` says the same); also each page's ``total``."""
    items, totals = [], []
    while url:
        r = client.get(url, headers=auth)
        assert r.status_code == 200, r.text
        page = r.json()
        items += page["items"]
        totals.append(page["total"])
        link = r.headers.get("link")
        assert (link is None) == (page["next"] is None) == (page["next_cursor"] is None), (link, page)
        if link:
            assert link == f'<{page["next"]}>; rel="next"' and f"cursor={page['next_cursor']}" in page["next"]
        url = page["next"]
    return items, totals


def test_scans_and_jobs_come_in_cursor_pages(api, sessions):
    client, _ = api
    auth = new_key(sessions, f"pages-{uuid.uuid4().hex[:6]}")
    made = [client.post("/v1/scans", json={"name": f"s{i}", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
            for i in range(5)]
    items, totals = _follow(client, "/v1/scans?limit=2", auth)
    assert [s["id"] for s in items] == made[::-1] and totals == [5, 5, 5]  # newest first, each once
    assert [s["id"] for s in client.get("/v1/scans", headers=auth).json()["items"]] == made[::-1]
    # another organisation's scans are neither listed nor counted
    other = new_key(sessions, f"pages-{uuid.uuid4().hex[:6]}")
    assert client.get("/v1/scans", headers=other).json() == {"items": [], "next_cursor": None, "next": None,
                                                               "total": 0}
    for bad in ("!!!", "WzEsMl0", "eyJhIjoxfQ", "WyJub3QgYSBkYXRlIiwgIngiXQ"):  # [1,2], {"a":1}, ["not a date","x"]
        body = _is_problem(client.get("/v1/scans", params={"cursor": bad}, headers=auth), 422)
        assert body["errors"][0]["name"] == "cursor", body

    sid = made[0]
    archive = tar_gz(fabricate.make_scan(Path(client.app.state.settings.work_dir).parent / "fab").root)
    assert client.put(f"/v1/scans/{sid}/reconstruction", content=archive, headers=auth).status_code == 200
    jobs = []
    for _ in range(3):  # one active job per scan: each is cancelled before the next
        jobs.append(client.post(f"/v1/scans/{sid}/jobs", json={}, headers=auth).json()["id"])
        assert client.post(f"/v1/jobs/{jobs[-1]}/cancel", headers=auth).status_code == 200
    items, totals = _follow(client, f"/v1/scans/{sid}/jobs?limit=2", auth)
    assert [j["id"] for j in items] == jobs[::-1] and totals == [3, 3]
    assert all(j["stage_runs"] for j in items)


def test_job_params_are_checked_at_submit_and_each_bad_one_named(api, auth, scan_id):
    client, app = api
    bad = {"codebook": {"tau_overlap": 2, "no_such": 1, "clean": "maybe"},
           "ingestion": {"fps": "fast", "size": 8},
           "detection": {"batch": 0, "device": "gpu"},
           "reconstruction": {"iterations": 1.5, "matcher": "nearest"},
           "evaluation": {"x": 1}}
    body = _is_problem(client.post(f"/v1/scans/{scan_id}/jobs", json={"params": bad}, headers=auth), 422)
    named = {e["name"]: e["message"] for e in body["errors"]}
    assert set(named) == {"params.codebook.tau_overlap", "params.codebook.no_such", "params.codebook.clean",
                          "params.ingestion.fps", "params.ingestion.size", "params.detection.batch",
                          "params.detection.device", "params.reconstruction.iterations",
                          "params.reconstruction.matcher", "params.evaluation"}, named
    assert all(e["location"] == "body" for e in body["errors"])
    assert "[0, 1]" in named["params.codebook.tau_overlap"] and "tau_filter1" in named["params.codebook.no_such"]
    assert '"fast"' in named["params.ingestion.fps"] and "takes no parameters" in named["params.evaluation"]
    assert "params.codebook.tau_overlap" in body["detail"]
    # a combination refused as a whole is named by its stage
    body = _is_problem(client.post(f"/v1/scans/{scan_id}/jobs", json={"params": {
        "codebook": {"method": "gaga", "without": ["depth"]}}}, headers=auth), 422)
    assert [e["name"] for e in body["errors"]] == ["params.codebook"] and "ours" in body["errors"][0]["message"]
    assert app.state.enqueuer.sent == []
    assert client.get(f"/v1/scans/{scan_id}/jobs", headers=auth).json()["total"] == 0
    # good values (strings where the codebook converts them, as `--set` does) pass the check;
    # this scan has no video, which is what is refused next
    good = {"codebook": {"tau_overlap": "0.25", "without": ["depth"], "preset": "paper"},
            "ingestion": {"fps": 2, "classes": ["door"]}, "detection": {"detector": "simulated", "batch": 2},
            "reconstruction": {"iterations": 10, "device": "cpu"}}
    body = _is_problem(client.post(f"/v1/scans/{scan_id}/jobs", json={"params": good}, headers=auth), 422)
    assert "errors" not in body and "uploaded video" in body["detail"], body


_NO_TORCH = textwrap.dedent('''
    import importlib.abc, json, sys

    class NoTorch(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == "torch" or name.startswith("torch."):
                raise ImportError(f"torch is not installed in the API image (import of {name} refused)")

    sys.meta_path.insert(0, NoTorch())
    sys.path[:0] = [sys.argv[2]]
    from fastapi.testclient import TestClient

    from services.api.app import create_app
    from splatscan.infra.db import make_engine, make_session_factory, migrate
    from splatscan.infra.keys import create_key
    from splatscan.infra.settings import Settings, StorageSettings
    from fixtures import RecordingEnqueuer

    home = sys.argv[1]
    settings = Settings(environment="test", database_url=f"sqlite:///{home}/api.db", api_key_pepper="p",
                        storage=StorageSettings(backend="local", root=f"{home}/objects"), work_dir=f"{home}/work")
    engine = make_engine(settings.database_url)
    migrate(engine)
    sessions = make_session_factory(engine)
    with sessions.begin() as s:
        _, token = create_key(s, "no-torch", "p")
    auth = {"Authorization": f"Bearer {token}"}
    with TestClient(create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)) as c:
        sid = c.post("/v1/scans", json={"name": "n", "classes": ["door"]}, headers=auth).json()["id"]
        bad = c.post(f"/v1/scans/{sid}/jobs", headers=auth, json={"params": {
            "codebook": {"tau_overlap": 2}, "detection": {"batch": 0}, "reconstruction": {"matcher": "x"},
            "ingestion": {"size": 8}}})
        good = c.post(f"/v1/scans/{sid}/jobs", headers=auth, json={"params": {
            "codebook": {"tau_overlap": 0.3}, "detection": {"detector": "simulated"},
            "reconstruction": {"iterations": 5}, "ingestion": {"fps": 1}}})
    stage_modules = ["splatscan.capture.ingest", "splatscan.reconstruct.run", "splatscan.detect.run",
                     "splatscan.codebook.build"]
    print(json.dumps({"bad": [bad.status_code, bad.json()], "good": [good.status_code, good.json()],
                      "torch": sorted(m for m in sys.modules if m.split(".")[0] == "torch"),
                      "imported": [m for m in stage_modules if m in sys.modules]}))
''')


def test_params_are_checked_without_torch(tmp_path):
    """The API image has no torch: the submit check imports each stage's params class from its
    entry module, so none of those may import torch at import time."""
    out = subprocess.run([sys.executable, "-c", _NO_TORCH, str(tmp_path), str(Path(__file__).parent)],
                         capture_output=True, text=True, timeout=scaled(300), cwd=ROOT)
    assert out.returncode == 0, out.stderr[-4000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["torch"] == []
    assert len(res["imported"]) == 4, res["imported"]  # the check did import every stage's class
    status, body = res["bad"]
    assert status == 422 and {e["name"] for e in body["errors"]} == {
        "params.codebook.tau_overlap", "params.detection.batch", "params.reconstruction.matcher",
        "params.ingestion.size"}, body
    status, body = res["good"]
    assert status == 422 and "errors" not in body and "uploaded video" in body["detail"], body


def test_jobs_show_no_server_paths_or_host_names(api, auth, scan_id, settings, tmp_path):
    from splatscan.infra.db import Job
    from splatscan.infra.scrub import register_hosts

    client, app = api
    archive = tar_gz(fabricate.make_scan(tmp_path / "fab").root)
    assert client.put(f"/v1/scans/{scan_id}/reconstruction", content=archive, headers=auth).status_code == 200
    job_id = client.post(f"/v1/scans/{scan_id}/jobs", json={}, headers=auth).json()["id"]
    scan_dir = f"{settings.work_dir}/scans/{scan_id}/scan"
    result_dir = f"{settings.work_dir}/scans/{scan_id}/results/{job_id}"
    register_hosts("postgresql://splatscan@db-primary.internal:5432/splatscan")
    with app.state.sessions.begin() as s:  # what a worker records (the ingestion summary names its scan folder)
        job = s.get(Job, job_id)
        run = job.stage_runs[0]
        run.summary = {"scan": scan_dir, "side_by_side": f"{scan_dir}/reconstruction/heldout.png",
                       "files": [f"{result_dir}/codebook.json"], "frames": 12}
        run.message = f"writing {scan_dir}/images/f0001_c3.png"
        run.error = (f"codebook failed: OperationalError: connection to server at \"db-primary.internal\" "
                     f"(10.1.2.3), port 5432 failed; retry at redis://cache.internal:6379/0; "
                     f"see /opt/venv/lib/python3.11/site-packages/x.py; resume with POST /v1/scans/{scan_id}/jobs")
        job.error = "FileNotFoundError: '/models/owlv2/config.json' on host db-primary.internal"
        job.reproducibility = {**job.reproducibility, "stages": {"detection": {"params": {
            "owlv2": "/models/owlv2", "sam": "/models/sam_vit_h_4b8939.pth", "batch": 2}}}}
    for shown in (client.get(f"/v1/jobs/{job_id}", headers=auth).json(),
                  client.get(f"/v1/scans/{scan_id}/jobs", headers=auth).json()["items"][0]):
        text = json.dumps(shown)
        for leak in (str(settings.work_dir), "/opt/venv", "/models", "db-primary", "10.1.2.3", "cache.internal"):
            assert leak not in text, (leak, text)
        run = shown["stage_runs"][0]
        assert run["summary"] == {"scan": ".", "side_by_side": "reconstruction/heldout.png",
                                  "files": ["result/codebook.json"], "frames": 12}
        assert run["message"] == "writing images/f0001_c3.png"
        assert f"resume with POST /v1/scans/{scan_id}/jobs" in run["error"] and "x.py" in run["error"]
        assert shown["error"] == "FileNotFoundError: 'config.json' on host <host>"
        assert shown["reproducibility"]["stages"]["detection"]["params"] == {
            "owlv2": "owlv2", "sam": "sam_vit_h_4b8939.pth", "batch": 2}
