"""No server path reaches a client: the responses built from the stages' documents (GET
…/evaluation, …/checks, the job) and the documents inside the result archive (codebook.json,
metrics.json, checks.json) name files relative to the scan or the result, never the server's
home, work folder or installed package."""

from __future__ import annotations

import io
import json
import re
import tarfile
from pathlib import Path

import fabricate
import pytest

import splatscan
from services.api.inprocess import InProcessEnqueuer
from splatscan.infra.worker import WorkerContext

ABS_PATH = re.compile(r"^/(?!v1/|health)[^\s]+$")  # a whole value that is an absolute path (not a route)


def _server_strings(settings, tmp_path) -> list[str]:
    return [str(tmp_path), str(Path(settings.work_dir).resolve()), str(Path(splatscan.__file__).parent)]


def _paths_in(value, where: str = "") -> list[str]:
    if isinstance(value, str):
        return [f"{where}: {value}"] if ABS_PATH.match(value) else []
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _paths_in(v, f"{where}.{k}")]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _paths_in(v, f"{where}[{i}]")]
    return []


def _assert_no_server_path(text: str, doc, what: str, server: list[str]) -> None:
    leaked = [s for s in server if s in text]
    assert not leaked, f"{what} names the server's {leaked}: {text[:2000]}"
    assert not _paths_in(doc), f"{what} holds absolute paths: {_paths_in(doc)}"


@pytest.fixture
def evaluated(api, auth, settings, tmp_path):
    """A fabricated scan with ground truth, run through the codebook and the evaluation by the
    real worker code: (scan id, the job)."""
    from stack import fabricated_archive

    client, app = api
    sid = client.post("/v1/scans", json={"name": "paths", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    assert client.put(f"/v1/scans/{sid}/reconstruction", content=fabricated_archive(tmp_path, with_gt=True),
                      headers=auth).status_code == 200
    runner = InProcessEnqueuer(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir,
                                             heartbeat_s=1.0), backoff_s=0.01)
    app.state.enqueuer = runner
    jobs = []
    for body in ({"to_stage": "codebook"}, {"from_stage": "evaluation"}):  # the fabricated scan has no floor
        r = client.post(f"/v1/scans/{sid}/jobs", json=body, headers=auth)
        assert r.status_code == 202, r.text
        runner.join(240)
        jobs.append(client.get(f"/v1/jobs/{r.json()['id']}", headers=auth).json())
        assert jobs[-1]["status"] == "succeeded", jobs[-1]
    return sid, jobs


def test_evaluation_job_and_result_archive_name_no_server_path(api, auth, settings, tmp_path, evaluated):
    from splatscan.infra import layout

    client, app = api
    sid, (codebook, evaluation) = evaluated
    server = _server_strings(settings, tmp_path)
    for url in (f"/v1/scans/{sid}/evaluation", f"/v1/jobs/{codebook['id']}", f"/v1/jobs/{evaluation['id']}"):
        r = client.get(url, headers=auth)
        assert r.status_code == 200, r.text
        _assert_no_server_path(r.text, r.json(), url, server)
    metrics = client.get(f"/v1/scans/{sid}/evaluation", headers=auth).json()["metrics"]
    assert metrics["result"] == "result" and metrics["scan"] == "."  # named, relative
    r = client.get(f"/v1/scans/{sid}/result", headers=auth)
    assert r.status_code == 200
    docs = {}
    with tarfile.open(fileobj=io.BytesIO(r.content), mode="r:gz") as tar:
        for m in tar.getmembers():
            if m.isfile() and m.name.endswith(".json"):
                docs[m.name] = tar.extractfile(m).read().decode()
    # the evaluation's own result folder (the archive of a job that ran both holds it too)
    with app.state.storage.open(f"{layout.result_prefix(sid, evaluation['id'])}/metrics.json") as f:
        docs["metrics.json"] = f.read().decode()
    assert "result/codebook.json" in docs
    for name, text in docs.items():
        _assert_no_server_path(text, json.loads(text), name, server)


CHECKS_DOC = {"format": "splatscan-checks/1", "scan": "fabricated", "params": {},
              "summary": {"rules": 0, "failed_rules": [], "undecided_rules": [],
                          "items": {"pass": 0, "fail": 0, "cannot_decide": 0}},
              "rules": [], "floorplan": "checks/floorplan.png"}


def test_checks_name_their_rule_sets_not_the_servers_files(api, auth, settings, tmp_path, monkeypatch):
    """checks.json as the stage writes it (the built-in rule set's installed path, the worker's
    result folder) is published and served with names only."""
    import splatscan.checks.run as run
    from splatscan.checks.rules import load_rules
    from splatscan.infra import jobs as job_ops
    from splatscan.infra.db import Job, Scan
    from splatscan.infra.worker import process_stage

    def run_checks(scan_root, out_root, params, progress):
        doc = {**CHECKS_DOC, "result": str(out_root), "ruleset": load_rules(list(params.rules)).to_json(),
               "params": params.to_dict()}
        (out_root / "checks").mkdir(parents=True, exist_ok=True)
        (out_root / "checks.json").write_text(json.dumps(doc))
        return {"checks": str(out_root / "checks.json")}

    monkeypatch.setattr(run, "run_checks", run_checks)
    client, app = api
    sid = _inventory_scan(api, auth, tmp_path)
    with app.state.sessions.begin() as s:
        job_id = job_ops.create_job(s, s.get(Scan, sid), ["checks"], {"checks": {"rules": ["nfpa10"]}}).id
    process_stage(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir), job_id, "checks")
    with app.state.sessions() as s:
        assert s.get(Job, job_id).status == "succeeded", s.get(Job, job_id).error
    server = _server_strings(settings, tmp_path)
    r = client.get(f"/v1/scans/{sid}/checks", headers=auth)
    assert r.status_code == 200, r.text
    _assert_no_server_path(r.text, r.json(), "GET …/checks", server)
    assert [f["path"] for f in r.json()["ruleset"]["files"]] == ["nfpa10.yaml"]
    r = client.get(f"/v1/scans/{sid}/result", headers=auth)
    with tarfile.open(fileobj=io.BytesIO(r.content), mode="r:gz") as tar:
        text = tar.extractfile("result/checks.json").read().decode()
    _assert_no_server_path(text, json.loads(text), "checks.json", server)


def _inventory_scan(api, auth, tmp_path) -> str:
    """A scan with a fabricated codebook result (no register needed: the checks are faked)."""
    from fixtures import import_with_inventory

    client, app = api
    return import_with_inventory(client, app, auth, tmp_path)[0]
