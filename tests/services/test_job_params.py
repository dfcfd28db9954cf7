"""Job parameters that name server-side things (docs/jobs.md, "What job parameters may name"):
ids of another organisation are refused at submit (404, the wording every route uses) and
again in the worker; files on the server are never named (422 at submit, a failed stage in the
worker, nothing read). A new parameter that looks like a path or a foreign id and has no
declared check fails the walk over every stage's parameters class."""

import dataclasses
import re
import typing
import uuid
from pathlib import Path

import fabricate
import pytest
from fixtures import import_fabricated, new_key

from splatscan import inventory, pipeline
from splatscan.infra import job_params, layout, records
from splatscan.infra.db import Job
from splatscan.infra.storage import put_tree
from splatscan.infra.worker import WorkerContext, process_stage
from splatscan.stages import SPECS

# a field whose name says it names something: an id, a path, a file or folder, a rule set, a scan copy
REFERENCE_NAME = re.compile(r"(^|_)(ids?|paths?|files?|dirs?|folders?|roots?|masks?|rules|scans?|results?|urls?|"
                            r"uris?|keys?|weights)$")


def _looks_like_reference(name: str, hint) -> bool:
    """A Path-typed field, or a field that can hold a string and is named like a reference
    (numbers and flags name nothing: ``min_n_masks`` is a count)."""
    text = str(hint)
    holds_text = hint is str or "str" in text or hint is typing.Any
    return "Path" in text or (holds_text and bool(REFERENCE_NAME.search(name)))


def _params_classes():
    for spec in SPECS:
        if spec.params is not None:
            yield spec.name, pipeline._entry(spec.name)[1]


def test_every_parameter_naming_a_server_thing_has_a_declared_check():
    """Walks every StageSpec's parameters class: a field that looks like a path or a foreign id
    must be in job_params.CHECKED_FIELDS (which the submit-time and worker checks use)."""
    unchecked, seen = [], set()
    for stage, cls in _params_classes():
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            seen.add((stage, f.name))
            if _looks_like_reference(f.name, hints.get(f.name)) and (stage, f.name) not in job_params.CHECKED_FIELDS:
                unchecked.append(f"{stage}.{f.name}: {hints.get(f.name)}")
    assert not unchecked, ("parameters that look like a path or a foreign id but have no check in "
                           f"splatscan.infra.job_params.CHECKED_FIELDS: {unchecked}")
    stale = sorted(set(job_params.CHECKED_FIELDS) - seen)
    assert not stale, f"CHECKED_FIELDS names parameters no stage has: {stale}"


def test_the_walk_catches_a_new_path_parameter():
    @dataclasses.dataclass(frozen=True)
    class Imagined:
        labels_file: str = ""
        other_scan_id: str = ""
        weights: Path | None = None
        tau: float = 0.5

    hints = typing.get_type_hints(Imagined)
    flagged = [f.name for f in dataclasses.fields(Imagined) if _looks_like_reference(f.name, hints[f.name])]
    assert flagged == ["labels_file", "other_scan_id", "weights"]


def _inventory(app, client, auth, root: Path, name: str) -> tuple[str, str]:
    """A scan with a (fabricated) codebook result: (scan id, its codebook job id)."""
    sid = import_fabricated(client, auth, root / name)
    scan = fabricate.make_scan(root / f"{name}-copy")
    fabricate.make_result(scan, root / f"{name}-out")
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        put_tree(app.state.storage, layout.result_prefix(sid, job.id), root / f"{name}-out")
        records.replace_inventory(s, sid, job.id, inventory.read_inventory(root / f"{name}-out"), {})
        return sid, job.id


@pytest.fixture
def two_orgs(api, sessions, tmp_path):
    """Org A with a scan and its result; org B with a scan, a second scan and a comparison of
    the two (its own)."""
    client, app = api
    a, b = new_key(sessions, f"org-a-{uuid.uuid4().hex[:6]}"), new_key(sessions, f"org-b-{uuid.uuid4().hex[:6]}")
    a_scan, a_job = _inventory(app, client, a, tmp_path / "a", "a")
    b_base, b_base_job = _inventory(app, client, b, tmp_path / "b", "base")
    b_scan, _ = _inventory(app, client, b, tmp_path / "b", "new")
    r = client.post(f"/v1/scans/{b_scan}/comparisons", json={"baseline_scan_id": b_base}, headers=b)
    assert r.status_code == 202, r.text
    cid, cjob = r.json()["id"], r.json()["job_id"]
    with app.state.sessions.begin() as s:  # the comparison's job is over: the scan takes new jobs
        s.get(Job, cjob).status = "failed"
    return {"client": client, "app": app, "a": a, "b": b, "a_scan": a_scan, "a_job": a_job, "b_base": b_base,
            "b_base_job": b_base_job, "b_scan": b_scan, "cid": cid}


def _compare_job(w, **params):
    return w["client"].post(f"/v1/scans/{w['b_scan']}/jobs", headers=w["b"],
                            json={"from_stage": "compare", "to_stage": "compare", "params": {"compare": params}})


def _problem(r, status: int, field: str) -> dict:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    body = r.json()
    assert [e["name"] for e in body["errors"]] == [f"params.{field}"], body
    return body


def test_another_orgs_baseline_is_refused_at_submit_as_not_found(two_orgs):
    w = two_orgs
    r = _compare_job(w, baseline_scan_id=w["a_scan"], baseline_job_id=w["a_job"], comparison_id=w["cid"])
    body = _problem(r, 404, "compare.baseline_scan_id")
    assert f"baseline scan {w['a_scan']} not found" in body["detail"]  # as POST …/comparisons words it
    r = _compare_job(w, baseline_scan_id=w["b_base"], baseline_job_id=w["a_job"], comparison_id=w["cid"])
    _problem(r, 404, "compare.baseline_job_id")
    r = _compare_job(w, baseline_scan_id=w["a_scan"], baseline_job_id=w["a_job"])
    _problem(r, 422, "compare.comparison_id")
    r = _compare_job(w, comparison_id="x" * 5000)
    body = _problem(r, 404, "compare.comparison_id")
    assert len(r.content) < 1000  # the id is not echoed whole
    assert w["app"].state.enqueuer.sent[-1][0] == "compare" and len(w["app"].state.enqueuer.sent) == 1


def test_a_comparison_of_the_scan_runs_again_with_its_own_ids(two_orgs):
    w = two_orgs
    r = _compare_job(w, comparison_id=w["cid"])
    assert r.status_code == 202, r.text
    assert r.json()["params"]["compare"] == {"comparison_id": w["cid"], "baseline_scan_id": w["b_base"],
                                             "baseline_job_id": w["b_base_job"]}


def test_another_orgs_comparison_is_not_found(two_orgs, tmp_path):
    w = two_orgs
    client = w["client"]
    a_new, _ = _inventory(w["app"], client, w["a"], tmp_path / "a2", "a2")
    r = client.post(f"/v1/scans/{a_new}/comparisons", json={"baseline_scan_id": w["a_scan"]}, headers=w["a"])
    assert r.status_code == 202, r.text
    r = _compare_job(w, comparison_id=r.json()["id"])
    _problem(r, 404, "compare.comparison_id")


HOSTILE = {"server_setting": "/etc", "worker_filled": "/etc", "server_file": "/etc/hostname",
           "ruleset_names": ["/etc/hostname"]}


@pytest.mark.parametrize("stage,name", sorted(job_params.CHECKED_FIELDS))
def test_every_checked_parameter_is_refused_at_submit(two_orgs, stage, name):
    """Each declared parameter, given a path or another organisation's id, is a 4xx problem
    naming it, and nothing is enqueued."""
    w = two_orgs
    kind = job_params.CHECKED_FIELDS[(stage, name)]
    foreign = {"baseline_scan": w["a_scan"], "baseline_result": w["a_job"], "comparison": "nope"}
    value = HOSTILE.get(kind) or foreign[kind]
    params = {name: value}
    if stage == "compare" and name != "comparison_id":
        params["comparison_id"] = w["cid"]
    sent = len(w["app"].state.enqueuer.sent)
    r = w["client"].post(f"/v1/scans/{w['b_scan']}/jobs", headers=w["b"],
                         json={"from_stage": "codebook", "to_stage": "codebook", "params": {stage: params}})
    assert r.status_code in (404, 422), r.text
    field = f"params.{stage}.{name}" + ("[0]" if kind == "ruleset_names" else "")
    assert field in [e["name"] for e in r.json()["errors"]], r.text
    assert len(w["app"].state.enqueuer.sent) == sent


@pytest.mark.parametrize("rules", [["/etc/hostname"], ["../../etc/passwd"], ["nfpa10.yaml"], ["~root"],
                                   ["C:\\x"], ["bogus"]])
def test_rule_sets_are_built_in_names_only(two_orgs, rules):
    w = two_orgs
    r = w["client"].post(f"/v1/scans/{w['b_scan']}/jobs", headers=w["b"],
                         json={"from_stage": "checks", "to_stage": "checks", "params": {"checks": {"rules": rules}}})
    body = _problem(r, 422, "checks.rules[0]")
    assert "nfpa10" in body["detail"] and "osha-exit-signs" in body["detail"]


def test_built_in_rule_sets_are_accepted(two_orgs):
    w = two_orgs
    r = w["client"].post(f"/v1/scans/{w['b_scan']}/jobs", headers=w["b"],
                         json={"from_stage": "checks", "to_stage": "checks",
                               "params": {"checks": {"rules": ["nfpa10", "osha-exit-signs"]}}})
    assert r.status_code == 202, r.text


def _stored_job(app, scan_id: str, stage: str, params: dict) -> str:
    """A job written straight into the database, as if the API had accepted these params."""
    with app.state.sessions.begin() as s:
        from splatscan.infra.db import Scan
        from splatscan.infra.jobs import create_job

        job = create_job(s, s.get(Scan, scan_id), [stage], {stage: params})
        return job.id


def _run_in_worker(w, job_id: str, stage: str, settings) -> Job:
    ctx = WorkerContext(w["app"].state.sessions, w["app"].state.storage, settings.work_dir)
    assert process_stage(ctx, job_id, stage) is None
    with w["app"].state.sessions() as s:
        job = s.get(Job, job_id)
        s.expunge(job)
        return job


def test_the_worker_refuses_another_orgs_baseline(two_orgs, settings, monkeypatch):
    """Parameters that reached the database without the API's check (an older server, a
    hand-made job) are checked again before use: nothing of org A is downloaded."""
    w = two_orgs
    fetched = []
    import splatscan.infra.worker as worker

    monkeypatch.setattr(worker, "_fetch_baseline", lambda ctx, params: fetched.append(params) or {})
    job_id = _stored_job(w["app"], w["b_scan"], "compare", {"baseline_scan_id": w["a_scan"],
                                                            "baseline_job_id": w["a_job"], "comparison_id": w["cid"]})
    job = _run_in_worker(w, job_id, "compare", settings)
    assert job.status == "failed" and f"baseline scan {w['a_scan']} not found" in job.error, job.error
    assert fetched == []


def test_the_worker_never_opens_a_rule_file_named_by_a_job(two_orgs, settings, tmp_path):
    w = two_orgs
    secret = tmp_path / "secret.yaml"
    secret.write_text("top-secret-key: 1\n")
    job_id = _stored_job(w["app"], w["b_scan"], "checks", {"rules": [str(secret)]})
    job = _run_in_worker(w, job_id, "checks", settings)
    assert job.status == "failed" and "not a rule set name" in job.error, job.error
    assert "top-secret-key" not in job.error and "file not found" not in job.error
