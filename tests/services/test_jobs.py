import fabricate
import pytest
from archives import tar_gz
from fixtures import import_fabricated
from sqlalchemy import select

from services.api.inprocess import InProcessEnqueuer
from splatscan import inventory
from splatscan.infra.db import Asset
from splatscan.infra.worker import WorkerContext


@pytest.fixture
def imported(api, auth, tmp_path):
    return import_fabricated(api[0], auth, tmp_path / "scan", "j")


def test_job_plan_enqueue_and_cancel(api, auth, imported):
    client, app = api
    assert client.post(f"/v1/scans/{imported}/jobs", json={"from_stage": "ingestion"},
                       headers=auth).status_code == 422  # no video uploaded
    assert client.post(f"/v1/scans/{imported}/jobs", json={"from_stage": "codebook", "to_stage": "detection"},
                       headers=auth).status_code == 422
    r = client.post(f"/v1/scans/{imported}/jobs", json={"params": {"codebook": {"tau_object": 0.7}}}, headers=auth)
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["stages"] == ["codebook", "register", "checks"]  # masks imported, no ground truth: no evaluation
    assert [s["status"] for s in job["stage_runs"]] == ["pending", "pending", "pending"]
    assert job["reproducibility"]["requested"]["params"] == {"codebook": {"tau_object": 0.7}}
    assert app.state.enqueuer.sent == [("codebook", job["id"])]
    assert client.post(f"/v1/scans/{imported}/jobs", json={}, headers=auth).status_code == 409  # one at a time
    c = client.post(f"/v1/jobs/{job['id']}/cancel", headers=auth).json()
    assert c["status"] == "cancelled" and c["stage_runs"][0]["status"] == "cancelled"
    assert app.state.enqueuer.revoked == [f"{job['id']}-{stage}" for stage in ("codebook", "register", "checks")]
    assert client.get(f"/v1/scans/{imported}/jobs", headers=auth).json()["items"][0]["id"] == job["id"]


def _run_job(client, app, settings, sid, auth, body) -> dict:
    from splatscan.infra.keys import announce_inventory_change

    ctx = WorkerContext(app.state.sessions, app.state.storage, settings.work_dir,
                        announce_inventory=lambda scan_id: announce_inventory_change(
                            settings.broker_url, settings.queue_prefix, scan_id))
    runner = InProcessEnqueuer(ctx, backoff_s=0.01)
    app.state.enqueuer = runner
    job = client.post(f"/v1/scans/{sid}/jobs", json=body, headers=auth).json()
    runner.join(120)
    return client.get(f"/v1/jobs/{job['id']}", headers=auth).json()


def test_codebook_job_publishes_the_inventory(api, auth, imported, settings, tmp_path):
    client, app = api
    job = _run_job(client, app, settings, imported, auth, {"to_stage": "codebook"})  # no floor to register
    assert job["status"] == "succeeded", job
    run = job["stage_runs"][0]
    assert run["progress"] == 1.0 and run["duration_s"] > 0 and run["summary"]["n_objects"] >= 1
    repro = job["reproducibility"]["stages"]["codebook"]
    assert repro["params"]["tau_object"] == 0.8 and "numpy" in repro["packages"] and "seed" in repro["seeds"]
    # the listed inventory equals the codebook the stage wrote
    out = tmp_path / "result"
    from splatscan.infra.storage import get_tree
    get_tree(app.state.storage, f"scans/{imported}/results/{job['id']}", out)
    codebook = inventory.read_inventory(out)
    listed = client.get(f"/v1/scans/{imported}/assets?sort=id", headers=auth).json()["items"]
    assert [(a["id"], a["label"], a["confidence"]) for a in listed] == \
        [(r.object_id, r.label, r.confidence) for r in codebook]
    detail = client.get(f"/v1/scans/{imported}/assets/{listed[0]['id']}", headers=auth).json()
    assert detail["views"] and detail["thumbnail_url"]
    thumb = client.get(detail["thumbnail_url"], headers=auth)
    assert thumb.status_code == 200 and thumb.content[:2] == b"\xff\xd8"

    # a second codebook job becomes the current inventory; the first keeps its own (history),
    # and neither is duplicated
    again = _run_job(client, app, settings, imported, auth, {"from_stage": "codebook", "to_stage": "codebook"})
    assert again["status"] == "succeeded"
    with app.state.sessions() as s:
        rows = s.scalars(select(Asset).where(Asset.scan_id == imported)).all()
    assert sorted(r.job_id for r in rows) == sorted([job["id"]] * len(codebook) + [again["id"]] * len(codebook))
    assert client.get(f"/v1/scans/{imported}/assets/summary", headers=auth).json()["job_id"] == again["id"]


def _refuse_codebook(monkeypatch, word: str) -> None:
    """The codebook stage fails with a deterministic input error (bad parameters no longer get
    that far: the API refuses them at submit)."""
    from splatscan.codebook import build
    from splatscan.errors import InputError

    def refuse(*_a, **_k):
        raise InputError(f"the scan's masks are refused: {word}")

    monkeypatch.setattr(build, "run_codebook", refuse)


def test_deterministic_error_fails_the_job_readably(api, auth, imported, settings, monkeypatch):
    client, app = api
    _refuse_codebook(monkeypatch, "no_such_param")
    job = _run_job(client, app, settings, imported, auth, {"to_stage": "codebook"})
    assert job["status"] == "failed"
    assert "codebook failed" in job["error"] and "no_such_param" in job["error"]
    assert job["stage_runs"][0]["status"] == "failed" and job["stage_runs"][0]["attempts"] == 1


def test_transient_errors_are_retried(api, auth, imported, settings, monkeypatch):
    from splatscan.infra import worker
    from splatscan.infra.storage import TransientStorageError

    client, app = api
    calls = {"n": 0}
    real = worker.scanstore.fetch

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] <= 2:
            raise TransientStorageError("store restarting")
        return real(*a, **k)

    monkeypatch.setattr(worker.scanstore, "fetch", flaky)
    # after two transient failures the stage reaches its (deterministic) input error
    _refuse_codebook(monkeypatch, "bogus")
    job = _run_job(client, app, settings, imported, auth, {"to_stage": "codebook"})
    assert job["stage_runs"][0]["attempts"] == 3 and calls["n"] == 3
    assert job["status"] == "failed" and "bogus" in job["error"]


def test_a_job_needing_unconfigured_weights_is_refused_at_submit(api, auth, settings, tmp_path):
    """Weights are server settings: a job running the OWLv2 + SAM detector on a server without
    them is a 422 naming the settings (not a failure hours later), and a job may not name
    server files itself."""
    import shutil

    client, app = api
    sid = client.post("/v1/scans", json={"name": "w", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    scan = fabricate.make_scan(tmp_path / "scan")
    shutil.rmtree(scan.root / "masks")
    assert client.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root), headers=auth).status_code == 200
    r = client.post(f"/v1/scans/{sid}/jobs", json={}, headers=auth)
    assert r.status_code == 422, r.text
    assert "SPLATSCAN_DETECTION__OWLV2 and SPLATSCAN_DETECTION__SAM" in r.json()["detail"]
    r = client.post(f"/v1/scans/{sid}/jobs", json={"params": {"detection": {"owlv2": "/etc"}}}, headers=auth)
    assert r.status_code == 422 and "server settings" in r.json()["detail"]
    assert app.state.enqueuer.sent == []

    from splatscan.infra.settings import DetectionSettings

    app.state.settings = settings.model_copy(update={"detection": DetectionSettings(owlv2="/models/owl",
                                                                                    sam="/models/sam.pth")})
    assert client.post(f"/v1/scans/{sid}/jobs", json={}, headers=auth).status_code == 202
    ctx_params = DetectionSettings(owlv2="/models/owl", sam="/models/sam.pth").params()
    assert ctx_params == {"owlv2": "/models/owl", "sam": "/models/sam.pth", "sam_type": "auto"}
