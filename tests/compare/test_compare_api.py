"""Comparisons in the deployment: POST /v1/scans/{id}/comparisons starts the compare stage on its
own queue; the worker (process_stage → pipeline.run_stage → the publish step) records the changes
and marks the assets; GET returns them. The comparison itself is replaced by a fabricated one
here (its own tests are test_compare.py); this runs the service's code path for real."""

import sys
import time
from pathlib import Path

import pytest
from sqlalchemy import select

sys.path.insert(0, str(Path(__file__).parents[1] / "services"))

import fabricate  # noqa: E402
from fixtures import *  # noqa: E402,F401,F403
from fixtures import RecordingEnqueuer, import_fabricated  # noqa: E402

from services.api.inventory_cache import InventoryCache  # noqa: E402
from splatscan import inventory  # noqa: E402
from splatscan.infra import layout, records  # noqa: E402
from splatscan.infra.db import Asset, Comparison, Job, Scan  # noqa: E402
from splatscan.infra.keys import announce_inventory_change  # noqa: E402
from splatscan.infra.storage import put_tree  # noqa: E402
from splatscan.infra.worker import WorkerContext, process_stage  # noqa: E402


def _inventory(app, client, auth, tmp_path, name):
    sid = import_fabricated(client, auth, tmp_path / name)
    scan = fabricate.make_scan(tmp_path / f"{name}2")
    fabricate.make_result(scan, tmp_path / f"{name}-out")
    recs = inventory.read_inventory(tmp_path / f"{name}-out")
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        put_tree(app.state.storage, layout.result_prefix(sid, job.id), tmp_path / f"{name}-out")
        records.replace_inventory(s, sid, job.id, recs, {})
        return sid, job.id


@pytest.fixture
def fake_compare(monkeypatch):
    """run_comparison_stage replaced by one writing a fixed changes.json (and recording its params)."""
    import splatscan.compare.run as run

    seen = {}

    def stage(scan_root, out_root, params, progress):
        seen["params"] = params
        seen["base_scan_exists"] = (Path(params.base_scan) / "scan.json").is_file()
        seen["base_result_exists"] = (Path(params.base_result) / "codebook.json").is_file()
        out = run.comparison_dir(out_root, params.comparison_id)
        out.mkdir(parents=True, exist_ok=True)
        doc = {"format": run.CHANGES_FORMAT, "base": {"scan": params.base_scan, "name": "b", "result": "r"},
               "new": {"scan": str(scan_root), "name": "n", "result": str(out_root)},
               "transform": {"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 0], "s": 1.0, "fitness": 1.0},
               "classes": {"compared": ["door"], "base_only": [], "new_only": []},
               "summary": {"unchanged": 1, "moved": 1, "removed": 0, "added": 1, "relabelled": 0},
               "changes": [{"class": "unchanged", "base_id": 1, "new_id": 1, "asset_id": 1, "label": "door"},
                           {"class": "moved", "base_id": 2, "new_id": 2, "asset_id": 2, "label": "window",
                            "displacement_m": [0.5, 0, 0]},
                           {"class": "added", "base_id": None, "new_id": 3, "asset_id": 4,
                            "label": "fire extinguisher"}],
               "figure": run.FIGURE_FILE}
        import json

        (out / run.CHANGES_FILE).write_text(json.dumps(doc))
        (out / run.FIGURE_FILE).write_bytes(b"\x89PNG fake")
        return {"summary": doc["summary"]}

    monkeypatch.setattr(run, "run_comparison_stage", stage)
    return seen


def test_comparison_job_publishes_changes_and_marks_assets(api, auth, settings, tmp_path, fake_compare):
    client, app = api
    base, base_job = _inventory(app, client, auth, tmp_path, "base")
    sid, job_cb = _inventory(app, client, auth, tmp_path, "new")
    r = client.post(f"/v1/scans/{sid}/comparisons", json={"baseline_scan_id": base}, headers=auth)
    assert r.status_code == 202, r.text
    body = r.json()
    cid, job_id = body["id"], body["job_id"]
    assert body["status"] == "queued" and body["baseline_job_id"] == base_job and body["result_job_id"] == job_cb
    assert app.state.enqueuer.sent[-1] == ("compare", job_id)  # its own queue
    ctx = WorkerContext(app.state.sessions, app.state.storage, settings.work_dir)
    assert process_stage(ctx, job_id, "compare") is None
    assert fake_compare["base_scan_exists"] and fake_compare["base_result_exists"]
    assert fake_compare["params"].baseline_scan_id == base and fake_compare["params"].comparison_id == cid
    got = client.get(f"/v1/scans/{sid}/comparisons/{cid}", headers=auth).json()
    assert got["status"] == "succeeded" and got["summary"]["moved"] == 1
    assert [c["class"] for c in got["changes"]] == ["unchanged", "moved", "added"]
    assert got["transform"]["s"] == 1.0
    moved = client.get(f"/v1/scans/{sid}/comparisons/{cid}?change=moved", headers=auth).json()["changes"]
    assert [c["base_id"] for c in moved] == [2]
    unverified = client.get(f"/v1/scans/{sid}/comparisons/{cid}?change=unverified", headers=auth)
    assert unverified.status_code == 200 and unverified.json()["changes"] == []  # a class the stage can write
    png = client.get(got["floorplan_url"], headers=auth)
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG")
    with app.state.sessions() as s:
        rows = {a.object_id: a for a in s.scalars(select(Asset).where(Asset.job_id == job_cb))}
        assert (rows[1].change, rows[1].baseline_asset_id) == ("unchanged", 1)
        assert (rows[3].change, rows[3].baseline_asset_id) == ("added", None)
        assert s.get(Comparison, cid).doc["base"]["scan_id"] == base  # no worker paths in the record
    detail = client.get(f"/v1/scans/{sid}/assets/2", headers=auth).json()
    assert detail["change"] == "moved" and detail["baseline_asset_id"] == 2
    listed = client.get(f"/v1/scans/{sid}/comparisons", headers=auth).json()["items"]
    assert [c["id"] for c in listed] == [cid] and listed[0]["changes"] is None


def _requested(app, client, auth, tmp_path):
    """A scan with an inventory, a baseline and a comparison requested: (baseline, scan, its
    codebook job, the comparison's job)."""
    base, _ = _inventory(app, client, auth, tmp_path, "base")
    sid, job_cb = _inventory(app, client, auth, tmp_path, "new")
    r = client.post(f"/v1/scans/{sid}/comparisons", json={"baseline_scan_id": base}, headers=auth)
    assert r.status_code == 202, r.text
    return base, sid, job_cb, r.json()["job_id"]


MARKED = {1: ("unchanged", 1), 2: ("moved", 2), 3: ("added", None)}  # fake_compare's changes.json


def test_the_asset_list_carries_the_change_of_every_asset(api, auth, settings, tmp_path, fake_compare):
    """Both paths of the list (the held inventory, the SQL) give each asset the change and
    baseline id its own route gives, and ?change= keeps the named classes."""
    from services.api import schemas

    client, app = api
    base, sid, _, job_id = _requested(app, client, auth, tmp_path)
    assert process_stage(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir), job_id,
                         "compare") is None
    url = f"/v1/scans/{sid}/assets"
    for path, cache in (("held", InventoryCache()), ("sql", InventoryCache(max_bytes=0, max_index_rows=0))):
        app.state.inventory_cache = cache
        body = client.get(url, params={"sort": "id", "limit": 1000}, headers=auth).json()
        schemas.AssetsPublic.model_validate(body)
        listed = {a["id"]: (a["change"], a["baseline_asset_id"]) for a in body["items"]}
        assert listed == MARKED, path
        for i, fields in listed.items():
            detail = client.get(f"{url}/{i}", headers=auth).json()
            assert (detail["change"], detail["baseline_asset_id"]) == fields, (path, i)
        moved = client.get(url, params={"change": "moved"}, headers=auth).json()
        assert [a["id"] for a in moved["items"]] == [2] and moved["total"] == (1 if path == "held" else None)
        both = client.get(url, params={"change": ["added", "moved"], "sort": "-id"}, headers=auth).json()["items"]
        assert [(a["id"], a["change"]) for a in both] == [(3, "added"), (2, "moved")], path
        paged = client.get(url, params={"change": ["added", "moved"], "sort": "id", "limit": 1}, headers=auth).json()
        assert [a["id"] for a in paged["items"]] == [2]
        rest = client.get(url, params={"change": ["added", "moved"], "sort": "id", "limit": 1,
                                       "cursor": paged["next_cursor"]}, headers=auth).json()
        assert [a["id"] for a in rest["items"]] == [3] and rest["next_cursor"] is None
        uncompared = client.get(f"/v1/scans/{base}/assets", headers=auth).json()["items"]
        assert uncompared and {(a["change"], a["baseline_asset_id"]) for a in uncompared} == {(None, None)}
        assert client.get(f"/v1/scans/{base}/assets", params={"change": "moved"}, headers=auth).json()["items"] == []


def test_a_rooms_assets_carry_the_change_the_list_gives(api, auth, settings, tmp_path, fake_compare, monkeypatch):
    """GET …/rooms/{room}'s assets carry the latest comparison's change and baseline id, as the
    asset list and details do: (None, None) before one ran. (The compared scan is given a
    register first, test_register_api's fabricated one through the real worker: a scan runs one
    job at a time.)"""
    import test_register_api as reg

    import splatscan.register.run as register_run
    from services.api import schemas

    client, app = api
    base, _ = _inventory(app, client, auth, tmp_path, "base")
    sid, _ = _inventory(app, client, auth, tmp_path, "new")
    monkeypatch.setattr(register_run, "run_register",
                        lambda scan_root, out_root, params, progress: reg.write_register(out_root,
                                                                                         reg.fabricated_register()))
    reg.run_register_job(app, settings, sid)

    def room_fields():
        out = {}
        for room in ("L0-R01", "L0-R02"):  # assets 1 and 2 (3 is in none)
            body = client.get(f"/v1/scans/{sid}/rooms/{room}", headers=auth).json()
            schemas.RoomDetail.model_validate(body)
            out.update({a["id"]: (a["change"], a["baseline_asset_id"]) for a in body["assets"]})
        return out

    assert room_fields() == {1: (None, None), 2: (None, None)}
    r = client.post(f"/v1/scans/{sid}/comparisons", json={"baseline_scan_id": base}, headers=auth)
    assert r.status_code == 202, r.text
    job_id = r.json()["job_id"]
    assert process_stage(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir), job_id,
                         "compare") is None
    listed = {a["id"]: (a["change"], a["baseline_asset_id"])
              for a in client.get(f"/v1/scans/{sid}/assets", params={"sort": "id"}, headers=auth).json()["items"]}
    rooms = room_fields()
    assert rooms == {i: listed[i] for i in (1, 2)} == {i: MARKED[i] for i in (1, 2)}
    for i, fields in rooms.items():
        detail = client.get(f"/v1/scans/{sid}/assets/{i}", headers=auth).json()
        assert (detail["change"], detail["baseline_asset_id"]) == fields


@pytest.mark.parametrize("broker", ["announced", "none"])
def test_a_list_cached_before_the_comparison_carries_its_change_after(api, auth, settings, sessions, tmp_path,
                                                                       fake_compare, broker):
    """The page and the held inventory of a scan, cached before its comparison is recorded,
    are renewed once it is: announced on the broker to a listening API process, or (no broker)
    through the scan's register token, which the record renews."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    if broker == "announced":
        client, app = api
        deadline = time.monotonic() + 5
        while not app.state.inventory_cache.listening:  # the current inventory is cached: only the broker renews it
            assert time.monotonic() < deadline, "the API process never listened to the broker"
            time.sleep(0.05)
        ctx = WorkerContext(app.state.sessions, app.state.storage, settings.work_dir,
                            announce_inventory=lambda scan_id: announce_inventory_change(
                                settings.broker_url, settings.queue_prefix, scan_id))
        _renewed(client, app, auth, ctx, tmp_path)
        return
    app = create_app(settings.model_copy(update={"broker_url": "memory://"}), enqueuer=RecordingEnqueuer(),
                     sessions=sessions)
    with TestClient(app) as client:
        assert not app.state.inventory_cache.listening
        _renewed(client, app, auth, WorkerContext(app.state.sessions, app.state.storage, settings.work_dir),
                 tmp_path)


def _renewed(client, app, auth, ctx, tmp_path):
    _, sid, job_cb, job_id = _requested(app, client, auth, tmp_path)
    url, params = f"/v1/scans/{sid}/assets", {"sort": "id", "limit": 1000}
    before = client.get(url, params=params, headers=auth)
    assert before.status_code == 200 and {a["change"] for a in before.json()["items"]} == {None}
    assert app.state.inventory_cache.index(sid, job_cb) is not None  # the held path answered
    stale = {**auth, "If-None-Match": before.headers["etag"]}
    assert client.get(url, params=params, headers=stale).status_code == 304
    assert process_stage(ctx, job_id, "compare") is None
    deadline = time.monotonic() + 5
    while (after := client.get(url, params=params, headers=stale)).status_code == 304:
        assert time.monotonic() < deadline, "the list kept the page cached before the comparison"
        time.sleep(0.05)
    assert after.status_code == 200 and after.headers["etag"] != before.headers["etag"]
    assert after.headers["cache-control"] == "private, no-cache"
    assert {a["id"]: (a["change"], a["baseline_asset_id"]) for a in after.json()["items"]} == MARKED
    with app.state.sessions() as s:
        token = s.get(Scan, sid).register_token
    assert token is not None and app.state.inventory_cache.index(sid, job_cb).token == token  # held again
    named = client.get(url, params={**params, "job": job_cb}, headers=auth)
    assert named.json() == after.json() and "immutable" not in named.headers["cache-control"]


def test_bad_requests_get_clear_answers(api, auth, tmp_path):
    client, app = api
    sid, _ = _inventory(app, client, auth, tmp_path, "new")
    bare = import_fabricated(client, auth, tmp_path / "bare")  # no codebook result
    r = client.post(f"/v1/scans/{sid}/comparisons", json={"baseline_scan_id": "nope"}, headers=auth)
    assert r.status_code == 404 and "not found" in r.text
    r = client.post(f"/v1/scans/{sid}/comparisons", json={"baseline_scan_id": bare}, headers=auth)
    assert r.status_code == 409 and "has no codebook result" in r.text
    r = client.post(f"/v1/scans/{bare}/comparisons", json={"baseline_scan_id": sid}, headers=auth)
    assert r.status_code == 409
    r = client.post(f"/v1/scans/{sid}/comparisons", json={"baseline_scan_id": sid, "params": {"bogus": 1}},
                    headers=auth)
    assert r.status_code == 422 and "bogus" in r.text
    r = client.get(f"/v1/scans/{sid}/comparisons/xyz", headers=auth)
    assert r.status_code == 404
    r = client.get(f"/v1/scans/{sid}/assets", params={"change": ["moved", "teleported"]}, headers=auth)
    assert r.status_code == 422 and "query.change.1" in r.text, r.text
    assert all(f"'{c}'" in r.text for c in ("unchanged", "moved", "added", "relabelled", "unverified")), r.text
