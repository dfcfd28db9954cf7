"""The checks in the deployment: the worker's publish step (a fabricated checks document
through process_stage → pipeline.run_stage → the publish step), the row it records under the
codebook result, and GET /v1/scans/{id}/checks."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fixtures import *  # noqa: F401,F403  (api, auth, settings, ...)
from PIL import Image
from sqlalchemy import func, select

from splatscan.infra import jobs as job_ops
from splatscan.infra import layout
from splatscan.infra.db import CheckRun, Job, Scan
from splatscan.infra.worker import WorkerContext, process_stage

DOC = {"format": "splatscan-checks/1", "scan": "fabricated", "result": "x", "ruleset": {"files": [], "rules": ["r1"]},
       "params": {}, "summary": {"rules": 2, "failed_rules": ["r1"], "undecided_rules": [],
                                 "items": {"pass": 1, "fail": 1, "cannot_decide": 0}},
       "rules": [{"id": "r1", "check": "mounting_height", "status": "fail", "counts": {"pass": 1, "fail": 1,
                                                                                       "cannot_decide": 0},
                  "source": {"standard": "NFPA 10", "clause": "6.1.3.8"}, "unconfirmed": [],
                  "items": [{"status": "fail", "assets": [3], "rooms": [], "storey": "L0", "measured": {"top_m": 1.9},
                             "limit": {}, "reason": "too high", "evidence": ["checks/evidence/3.jpg"]},
                            {"status": "pass", "assets": [4], "rooms": [], "storey": "L0", "measured": {},
                             "limit": {}, "reason": "ok", "evidence": []}]},
                 {"id": "r2", "check": "obstruction", "status": "pass", "counts": {"pass": 0, "fail": 0,
                                                                                   "cannot_decide": 0},
                  "source": {"standard": "NFPA 10", "clause": "6.1.3.3"}, "unconfirmed": [], "items": []}],
       "floorplan": "checks/floorplan.png"}


@pytest.fixture
def fake_checks(monkeypatch):
    import splatscan.checks.run as run

    def run_checks(scan_root, out_root, params, progress):
        progress(0.5, "fabricated checks")
        (out_root / "checks" / "evidence").mkdir(parents=True, exist_ok=True)
        Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(out_root / "checks" / "floorplan.png")
        Image.fromarray(np.full((8, 8, 3), 90, np.uint8)).save(out_root / "checks" / "evidence" / "3.jpg")
        (out_root / "checks.json").write_text(json.dumps(DOC))
        return {"rules": 2}

    monkeypatch.setattr(run, "run_checks", run_checks)


@pytest.fixture
def inventory_scan(api, auth, tmp_path):
    from fixtures import import_with_inventory

    client, app = api
    return import_with_inventory(client, app, auth, tmp_path)


def run_checks_job(app, settings, sid) -> str:
    with app.state.sessions.begin() as s:
        scan = s.get(Scan, sid)
        stages = job_ops.plan_stages(scan, "checks", "checks")
        assert stages == ["checks"]
        job = job_ops.create_job(s, scan, stages, {"checks": {"rules": ["nfpa10"]}})
        job_id = job.id
    ctx = WorkerContext(app.state.sessions, app.state.storage, settings.work_dir)
    assert process_stage(ctx, job_id, "checks") is None
    with app.state.sessions() as s:
        job = s.get(Job, job_id)
        assert job.status == "succeeded", (job.error, [r.error for r in job.stage_runs])
    return job_id


def test_checks_publish_under_the_codebook_result_and_are_served(api, auth, settings, inventory_scan, fake_checks):
    client, app = api
    sid, cb = inventory_scan
    r = client.get(f"/v1/scans/{sid}/checks", headers=auth)
    assert r.status_code == 409 and "checks" in r.json()["detail"] and "from_stage" in r.json()["detail"]
    jid = run_checks_job(app, settings, sid)
    run_checks_job(app, settings, sid)  # again: replaced, not duplicated
    with app.state.sessions() as s:
        assert s.scalar(select(func.count()).select_from(CheckRun).where(CheckRun.job_id == cb)) == 1
        row = s.scalar(select(CheckRun).where(CheckRun.job_id == cb))
        assert row.checks_job_id != jid and row.summary["failed_rules"] == ["r1"]
    prefix = layout.result_prefix(sid, cb)
    keys = {o.key[len(prefix) + 1:] for o in app.state.storage.list(prefix)}
    assert {"checks.json", "checks/floorplan.png", "checks/evidence/3.jpg"} <= keys
    r = client.get(f"/v1/scans/{sid}/checks", headers=auth)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["job_id"] == cb and [x["id"] for x in body["rules"]] == ["r1", "r2"]
    assert body["summary"]["items"]["fail"] == 1 and body["floorplan_url"].endswith("/checks/files/floorplan.png")
    r = client.get(f"/v1/scans/{sid}/checks", params={"status": "fail", "rule": "r1"}, headers=auth)
    (rule,) = r.json()["rules"]
    assert [i["assets"] for i in rule["items"]] == [[3]]
    assert client.get(f"/v1/scans/{sid}/checks", params={"rule": "nope"}, headers=auth).status_code == 404
    assert client.get(f"/v1/scans/{sid}/checks", params={"status": "maybe"}, headers=auth).status_code in (400, 422)
    img = client.get(f"/v1/scans/{sid}/checks/files/floorplan.png", headers=auth)
    assert img.status_code == 200 and img.headers["content-type"] == "image/png"
    crop = client.get(f"/v1/scans/{sid}/checks/evidence/3/crop.jpg", headers=auth)
    assert crop.status_code == 200 and crop.headers["content-type"] == "image/jpeg"
    assert client.get(f"/v1/scans/{sid}/checks/evidence/9/crop.jpg", headers=auth).status_code == 404
    assert client.get(f"/v1/scans/{sid}/checks/files/..%2Fchecks.json", headers=auth).status_code == 404
