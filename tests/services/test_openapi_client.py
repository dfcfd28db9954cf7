"""A client generated from the API's OpenAPI document (openapi-python-client) runs the README's
walk-through against a live uvicorn server on 127.0.0.1: create a scan, upload the video,
start a job, wait for it, list the assets with the README's filters, export CSV. The
generated client is all the test talks to the API through, so the spec has to describe the
routes well enough for a generator: request bodies of the raw uploads, the problem responses,
the page fields.

The job starts at the codebook: the scan also gets a fabricated reconstruction with masks
(a real ingestion + SfM + 3DGS run takes far longer than a test; tests/services/test_serve.py
and tests/e2e cover that path), uploaded through the generated client as well."""

from __future__ import annotations

import csv
import hashlib
import importlib
import io
import json
import sys
import time
import uuid

import httpx
import pytest

pytest.importorskip(
    "openapi_python_client", reason="openapi-python-client (the dev extra) is not installed: no client to generate")

import fabricate  # noqa: E402
from archives import tar_gz  # noqa: E402
from fixtures import RecordingEnqueuer, new_key, served  # noqa: E402

PACKAGE = "splatscan_client"
JOB_S = 120
# what the generator may warn about: the upload media types it has no serializer for (each
# upload also declares application/octet-stream, which it uses), and the binary downloads
# (thumbnail, result archive) it leaves to the raw response
EXPECTED_WARNINGS = (*(f"Unsupported content type {t}" for t in ("video/mp4", "application/gzip", "application/x-tar",
                                                                   "application/zip", "application/x-step")),
                     *(f"Unsupported content_type {t}" for t in ("image/jpeg", "image/png", "application/gzip",
                                                                   "application/zip")))


def _generate(spec: dict, out) -> list[str]:
    from openapi_python_client import generate
    from openapi_python_client.config import Config, ConfigFile, MetaType

    path = out / "openapi.json"
    path.write_text(json.dumps(spec))
    config = Config.from_sources(ConfigFile(post_hooks=[], package_name_override=PACKAGE), MetaType.NONE, path,
                                 "utf-8", True, out / PACKAGE)
    errors = generate(config=config)
    return [f"{e.level.name} {e.header} {e.detail}" for e in errors]


def _tiny_video(path) -> bytes:
    import numpy as np

    from splatscan.capture.synthetic_video import write_video

    rng = np.random.default_rng(0)
    write_video([rng.integers(0, 255, (64, 128, 3), dtype=np.uint8) for _ in range(6)], path, fps=3.0)
    return path.read_bytes()


@pytest.fixture
def live_api(settings, sessions):
    """The app on a real uvicorn server (127.0.0.1, a free port), its stages run by the
    in-process worker thread."""
    from services.api.app import create_app
    from services.api.inprocess import InProcessEnqueuer
    from splatscan.infra.worker import WorkerContext

    app = create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)
    app.state.enqueuer = InProcessEnqueuer(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir),
                                           backoff_s=0.01)
    with served(app) as base:
        yield app, base


@pytest.fixture
def generated(live_api, tmp_path):
    app, _ = live_api
    warnings = _generate(app.openapi(), tmp_path)
    unexpected = [w for w in warnings if not any(e in w for e in EXPECTED_WARNINGS)]
    assert not unexpected, "the generator could not use parts of the spec:\n" + "\n".join(unexpected)
    sys.path.insert(0, str(tmp_path))
    try:
        yield importlib.import_module(PACKAGE)
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m == PACKAGE or m.startswith(PACKAGE + ".")]:
            del sys.modules[name]


def _operation(tag: str, name: str):
    """The generated module of operation ``name`` (its function's name) under ``tag``."""
    import pkgutil

    package = importlib.import_module(f"{PACKAGE}.api.{tag}")
    [module] = [m.name for m in pkgutil.iter_modules(package.__path__) if m.name.startswith(name + "_v1_")]
    return importlib.import_module(f"{package.__name__}.{module}")


def test_a_generated_client_runs_the_readme_walkthrough(live_api, generated, sessions, tmp_path):
    _, base_url = live_api
    models, types = importlib.import_module(f"{PACKAGE}.models"), importlib.import_module(f"{PACKAGE}.types")
    token = new_key(sessions, f"gen-{uuid.uuid4().hex[:6]}")["Authorization"].removeprefix("Bearer ")
    client = generated.AuthenticatedClient(base_url=base_url, token=token, raise_on_unexpected_status=True,
                                           timeout=httpx.Timeout(60.0))

    def call(tag: str, op: str, *args, **kwargs):
        return _operation(tag, op).sync_detailed(*args, client=client, **kwargs)

    # curl -d '{"name":"lobby","classes":[...]}' /v1/scans
    r = call("scans", "create_scan", body=models.ScanCreate(name="lobby", classes=fabricate.CLASSES))
    assert r.status_code == 201, r.content
    scan = r.parsed
    assert isinstance(scan, models.ScanPublic) and scan.classes == fabricate.CLASSES

    # curl -T site.mp4 "/v1/scans/$SCAN/video?filename=site.mp4"
    video = _tiny_video(tmp_path / "site.mp4")
    r = call("scans", "upload_video", scan.id, body=types.File(payload=io.BytesIO(video), file_name="site.mp4",
                                                              mime_type="video/mp4"), filename="site.mp4")
    assert r.status_code == 200, r.content
    assert r.parsed.bytes_ == len(video) and r.parsed.sha256 == hashlib.sha256(video).hexdigest()
    archive = tar_gz(fabricate.make_scan(tmp_path / "fab").root)
    r = call("scans", "import_reconstruction", scan.id, body=types.File(payload=io.BytesIO(archive)))
    assert r.status_code == 200, r.content
    assert r.parsed.masks > 0

    # curl -d '{}' /v1/scans/$SCAN/jobs, then follow the job
    r = call("jobs", "start_job", scan.id, body=models.JobCreate.from_dict({"to_stage": "codebook"}))
    assert r.status_code == 202, r.content
    job = r.parsed
    deadline = time.monotonic() + JOB_S
    while job.status in ("queued", "running"):
        assert time.monotonic() < deadline, f"job still {job.status} after {JOB_S} s"
        time.sleep(0.2)
        job = call("jobs", "get_job", job.id).parsed
    assert job.status == "succeeded", (job.error, [(s.stage, s.status, s.error) for s in job.stage_runs])
    page = call("jobs", "list_jobs", scan.id).parsed
    assert [j.id for j in page.items] == [job.id] and page.total == 1 and page.next_ is None

    # curl "/v1/scans/$SCAN/assets?label=door&min_confidence=0.5&limit=50"
    everything = call("assets", "list_assets", scan.id, limit=1000).parsed.items
    assert everything
    r = call("assets", "list_assets", scan.id, label=["door"], min_confidence=0.5, limit=50)
    doors = r.parsed.items
    assert [a.id for a in doors] == [a.id for a in everything if a.label == "door" and a.confidence >= 0.5]

    # curl -o assets.csv /v1/scans/$SCAN/exports/csv: the spec offers JSON or CSV for this one
    # operation (by its {fmt}), and the generator parses the first media type it knows (JSON),
    # so the CSV comes through the generated client's own authenticated httpx client
    r = client.get_httpx_client().get(f"/v1/scans/{scan.id}/exports/csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.content.decode())))
    assert len(rows) == len(everything)

    # errors come back as the spec's Problem model, invalid fields named
    bad = models.JobCreate.from_dict({"params": {"codebook": {"tau_overlap": 2}}})
    r = call("jobs", "start_job", scan.id, body=bad)
    assert r.status_code == 422 and isinstance(r.parsed, models.Problem), r.content
    assert [(e.location, e.name) for e in r.parsed.errors] == [("body", "params.codebook.tau_overlap")]
    r = call("scans", "get_scan", "0" * 32)
    assert r.status_code == 404 and isinstance(r.parsed, models.Problem) and "not found" in r.parsed.detail
