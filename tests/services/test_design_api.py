"""The design check over REST: the design model's upload (validated by the check's reader, kept
beside the scan in the object store, refused with a 413 or a 422 problem naming what is wrong,
another organisation's scan a 404) and the check of a result (its JSON filtered by status, the
BCF read back, the CSV and the plan), 409 before there is one."""

from __future__ import annotations

import csv
import io
import json

import pytest
from fixtures import import_with_inventory, new_key

from splatscan.design import keys
from splatscan.design.bcf import read_bcf
from splatscan.design.run import run_design_check
from splatscan.infra import layout
from splatscan.infra.db import Job
from splatscan.infra.storage import put_tree
from splatscan.schemas import validate
from tests.design.conftest import make_hand_scan
from tests.design.test_hand_design import write_design

PROBLEM = "application/problem+json"


@pytest.fixture
def inventory_scan(api, auth, tmp_path):
    """A scan imported through the API whose current inventory is a codebook result."""
    client, app = api
    return import_with_inventory(client, app, auth, tmp_path)


@pytest.fixture(scope="module")
def hand_design(tmp_path_factory):
    """(the hand-written design's bytes, its element ids, the check's output folder) on the hand-made room."""
    tmp = tmp_path_factory.mktemp("design-api")
    scan, result = make_hand_scan(tmp / "scan")
    ids = write_design(tmp / "design.ifc")
    run_design_check(scan, result, tmp / "design.ifc", out_dir=tmp / "out")
    return (tmp / "design.ifc").read_bytes(), ids, tmp / "out"


def _problem(r, status: int) -> str:
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith(PROBLEM)
    return r.json()["detail"]


def test_upload_is_read_as_the_check_reads_it_and_kept_beside_the_scan(api, auth, inventory_scan, hand_design):
    client, app = api
    sid, _ = inventory_scan
    body, _, _ = hand_design
    assert _problem(client.get(f"/v1/scans/{sid}/design", headers=auth), 409).endswith("(an IFC STEP file as the "
                                                                                       "request body)")
    r = client.put(f"/v1/scans/{sid}/design?filename=Level%201.ifc", content=body, headers=auth)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["filename"] == "Level 1.ifc" and d["ifc_schema"] == "IFC4" and d["bytes"] == len(body)
    # the scan looks for door, window and fire extinguisher: the rest is read but not checked
    assert d["checked_by_class"] == {"door": 2, "fire extinguisher": 2, "window": 1}
    assert d["not_checked_by_class"] == {"exit sign": 1, "fire alarm": 1, "lamp": 1, "toilet": 1}
    assert d["ignored_by_ifc_class"] == {"IfcWall": 1}
    assert [s["name"] for s in d["storeys"]] == ["Level 1"] and "/" not in json.dumps(d).replace("Level 1", "")
    with app.state.storage.open(keys.model_key(sid)) as f:
        assert f.read() == body
    with app.state.storage.open(keys.description_key(sid)) as f:
        validate(json.loads(f.read()), "design-upload")
    assert client.get(f"/v1/scans/{sid}/design", headers=auth).json() == d
    other = new_key(app.state.sessions, "design-outsider")
    assert client.get(f"/v1/scans/{sid}/design", headers=other).status_code == 404
    assert client.put(f"/v1/scans/{sid}/design", content=body, headers=other).status_code == 404


def test_a_broken_huge_or_empty_design_is_refused_clearly(api, auth, inventory_scan, settings):
    client, app = api
    sid, _ = inventory_scan
    url = f"/v1/scans/{sid}/design"
    detail = _problem(client.put(url + "?filename=plan.ifc", content=b"not a model", headers=auth), 422)
    assert detail.startswith("design model 'plan.ifc' rejected: does not start with ISO-10303-21;")
    assert "/tmp" not in detail and settings.work_dir.name not in detail
    broken = b"ISO-10303-21;\nHEADER;\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n#1=IFCWALL(;\n"
    assert "could not be parsed as IFC" in _problem(client.put(url, content=broken, headers=auth), 422)
    assert "ifcZIP" in _problem(client.put(url + "?filename=model.ifczip", content=b"PK..", headers=auth), 422)
    big = b"ISO-10303-21;" + b" " * settings.max_upload_bytes
    assert "limit" in _problem(client.put(url, content=big, headers=auth), 413)
    walls = _walls_only()
    assert "holds no door, window" in _problem(client.put(url, content=walls, headers=auth), 422)
    assert client.get(url, headers=auth).status_code == 409  # nothing refused was kept
    assert app.state.storage.stat(keys.model_key(sid)) is None


def _walls_only() -> bytes:
    import tempfile
    from pathlib import Path

    import ifcopenshell.api.project
    import ifcopenshell.api.root

    f = ifcopenshell.api.project.create_file(version="IFC4")
    ifcopenshell.api.root.create_entity(f, ifc_class="IfcProject", name="walls")
    ifcopenshell.api.root.create_entity(f, ifc_class="IfcWall", name="Wall 1")
    with tempfile.TemporaryDirectory() as tmp:
        f.write(str(Path(tmp) / "walls.ifc"))
        return (Path(tmp) / "walls.ifc").read_bytes()


def test_the_check_of_the_result_its_bcf_csv_and_plan(api, auth, inventory_scan, hand_design):
    client, app = api
    sid, cb = inventory_scan
    body, ids, out = hand_design
    detail = _problem(client.get(f"/v1/scans/{sid}/design-check", headers=auth), 409)
    assert f"PUT /v1/scans/{sid}/design" in detail and "design_check" in detail
    assert client.put(f"/v1/scans/{sid}/design", content=body, headers=auth).status_code == 200
    assert "run the design_check stage" in _problem(client.get(f"/v1/scans/{sid}/design-check", headers=auth), 409)
    put_tree(app.state.storage, keys.check_key(layout.result_prefix(sid, cb), "")[:-1], out)

    r = client.get(f"/v1/scans/{sid}/design-check", headers=auth)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["job_id"] == cb and doc["alignment"]["status"] == "trusted" and doc["design_current"] is True
    status = {e["global_id"]: e["status"] for e in doc["elements"]}
    assert status[ids["sign"]] == "displaced" and status[ids["missing"]] == "missing"
    assert [(a["asset_id"], a["status"]) for a in doc["assets"]] == [(7, "not_in_design")]
    only = client.get(f"/v1/scans/{sid}/design-check?status=missing", headers=auth).json()
    assert [e["global_id"] for e in only["elements"]] == [ids["missing"]] and only["assets"] == []
    assert client.get(f"/v1/scans/{sid}/design-check?status=gone", headers=auth).status_code == 422

    bcf = client.get(doc["bcf_url"], headers=auth)
    assert bcf.status_code == 200 and "design-check.bcf" in bcf.headers["content-disposition"]
    (tmp := out.parent / "downloaded.bcf").write_bytes(bcf.content)
    topics = read_bcf(tmp)
    assert sorted(t["labels"][0] for t in topics) == ["displaced", "missing", "not_in_design", "other_type"]
    assert client.get(doc["bcf_url"], headers={**auth, "If-None-Match": bcf.headers["etag"]}).status_code == 304
    rows = list(csv.DictReader(io.StringIO(client.get(doc["csv_url"], headers=auth).text)))
    assert len(rows) == len(doc["elements"]) + len(doc["assets"])
    (plan,) = doc["plan_urls"]
    assert plan.endswith("/design-check/plans/L0.png")
    assert client.get(plan, headers=auth).content[:8] == b"\x89PNG\r\n\x1a\n"
    assert client.get(f"/v1/scans/{sid}/design-check/plans/L9.png", headers=auth).status_code == 404

    # a new design makes the check stale, and says so
    client.put(f"/v1/scans/{sid}/design", content=body.replace(b"hand design", b"hand design 2"), headers=auth)
    assert client.get(f"/v1/scans/{sid}/design-check", headers=auth).json()["design_current"] is False
    other = new_key(app.state.sessions, "design-outsider-2")
    assert client.get(f"/v1/scans/{sid}/design-check", headers=other).status_code == 404
    assert client.get(doc["bcf_url"], headers=other).status_code == 404


def test_no_bcf_when_the_alignment_was_not_trusted(api, auth, inventory_scan, tmp_path):
    client, app = api
    sid, cb = inventory_scan
    scan, result = make_hand_scan(tmp_path / "hand" / "scan")
    write_design(tmp_path / "few.ifc", few=True)
    run_design_check(scan, result, tmp_path / "few.ifc", out_dir=tmp_path / "out")
    put_tree(app.state.storage, keys.check_key(layout.result_prefix(sid, cb), "")[:-1], tmp_path / "out")
    doc = client.get(f"/v1/scans/{sid}/design-check", headers=auth).json()
    assert doc["alignment"]["status"] == "untrusted" and doc["bcf_url"] is None
    detail = _problem(client.get(f"/v1/scans/{sid}/design-check.bcf", headers=auth), 404)
    assert detail.startswith("the alignment was not trusted") and "pairs agree" in detail


def test_the_design_check_stage_reads_the_upload_and_publishes_beside_the_result(api, auth, settings, inventory_scan,
                                                                                 hand_design, monkeypatch):
    """process_stage("design_check"): the worker's copy of the uploaded model under its name, the
    check's folder published under the codebook result, served by GET …/design-check; a job
    naming a design file itself is refused; no upload, no check (the job fails saying so)."""
    import shutil

    import splatscan.design.stage as stage
    from splatscan.infra import jobs as job_ops
    from splatscan.infra.db import Scan
    from splatscan.infra.job_params import ParamRefused, check_values
    from splatscan.infra.worker import WorkerContext, process_stage

    client, app = api
    sid, cb = inventory_scan
    body, ids, out = hand_design
    seen = {}

    def fake_check(scan_root, out_root, design, params, progress):
        seen["design"] = design
        seen["bytes"] = open(design, "rb").read()
        shutil.copytree(out, out_root / keys.RESULT_DIR)
        return {"summary": {"missing": 1}}

    monkeypatch.setattr(stage, "run_design_check", fake_check)

    def run_job() -> Job:
        with app.state.sessions.begin() as s:
            scan = s.get(Scan, sid)
            assert job_ops.plan_stages(scan, "design_check", "design_check") == ["design_check"]
            job_id = job_ops.create_job(s, scan, ["design_check"], {}).id
        process_stage(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir), job_id, "design_check")
        with app.state.sessions() as s:
            return s.get(Job, job_id)

    job = run_job()
    assert job.status == "failed" and f"PUT /v1/scans/{sid}/design" in job.error and not seen
    assert client.put(f"/v1/scans/{sid}/design?filename=Level%201.ifc", content=body, headers=auth).status_code == 200
    job = run_job()
    assert job.status == "succeeded", job.error
    assert seen["bytes"] == body and seen["design"].endswith("/Level 1.ifc")
    doc = client.get(f"/v1/scans/{sid}/design-check", headers=auth).json()
    assert doc["job_id"] == cb and {e["global_id"]: e["status"] for e in doc["elements"]}[ids["missing"]] == "missing"
    with pytest.raises(ParamRefused) as refused:
        check_values({"design_check": {"design": "/etc/passwd"}})
    assert refused.value.status == 422 and refused.value.field == "design_check.design"
