"""The register in the deployment: the worker's publish step (a fabricated register through
the real worker code path: process_stage → pipeline.run_stage → the publish step), the rows it
records, and the REST routes over them (filters, rooms, evidence, crops, exports)."""

import csv
import io
import zipfile

import fabricate
import numpy as np
import pytest
from fixtures import import_fabricated
from PIL import Image
from sqlalchemy import func, select

from splatscan import inventory
from splatscan.infra import jobs as job_ops
from splatscan.infra import layout, records
from splatscan.infra.db import Asset, Job, Register, RoomRow, Scan, StoreyRow
from splatscan.infra.storage import put_tree
from splatscan.infra.worker import WorkerContext, process_stage
from splatscan.register import model as rm

FRAME = rm.Frame(((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, 1.0, 0), (0, 0, 0, 1.0)), 1.0, "synthetic-metres",
                 (0.0, 0.0, 1.0), 100, 0.004)


def fabricated_register(rooms=("L0-R01", "L0-R02"), crop_ids=(1, 2)) -> rm.Register:
    """Asset 1 (door) in the first room, 2 (window) in the last, 3 (extinguisher) in none."""
    storeys = (rm.Storey("L0", 0, 0.0, 2.8),)
    polys = [((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)), ((4.0, 0.0), (8.0, 0.0), (8.0, 3.0), (4.0, 3.0))]
    room_rows = tuple(rm.Room(r, "L0", r, polys[i], 12.0, 2.8) for i, r in enumerate(rooms))
    assets = []
    for oid, label, lo, hi, conf in fabricate.OBJECTS:
        room = {1: rooms[0], 2: rooms[-1]}.get(oid)
        c = tuple(float((a + b) / 2) for a, b in zip(lo, hi, strict=False))
        sightings = (rm.Sighting("v00", 1, (1.0, 2.0, 30.0, 20.0), 0.9),
                     rm.Sighting("v01", 2, (3.0, 4.0, 20.0, 10.0), 0.7))
        best = rm.BestView("v00", 1, (1.0, 2.0, 30.0, 20.0), 0.9, f"evidence/{oid}.jpg" if oid in crop_ids else None)
        source = rm.SourceFrame("f0000", 0, 0.0, (100.0, 50.0), (2048, 1024)) if oid == 1 else None
        assets.append(rm.RegisteredAsset(
            oid, label, conf, "L0", room, c, (c[0], c[1], c[2]) if room else None,
            rm.OrientedBox(c, (0.6, 0.3, 0.4), 12.5), f"0{oid:021d}", best, sightings, source))
    return rm.Register("fabricated", FRAME, storeys, room_rows, tuple(assets))


def write_register(out, register: rm.Register) -> None:
    register.write(out)
    for a in register.assets:
        if a.best_view is not None and a.best_view.crop:
            p = out / rm.REGISTER_DIR / a.best_view.crop
            p.parent.mkdir(parents=True, exist_ok=True)
            Image.fromarray(np.full((12, 16, 3), 40 * a.id, np.uint8)).save(p)
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(out / rm.REGISTER_DIR / "floorplan.png")
    labels = np.zeros(40 * len(fabricate.OBJECTS) + 60, np.int32)  # fabricate.make_scan's Gaussians
    for k, (oid, *_) in enumerate(fabricate.OBJECTS):
        labels[40 * k:40 * (k + 1)] = oid
    np.save(out / "labels.npy", labels)


@pytest.fixture
def fake_register(monkeypatch):
    """run_register replaced by one writing ``holder[0]`` (the stage's own code is elsewhere)."""
    import splatscan.register.run as run

    holder = [fabricated_register()]

    def run_register(scan_root, out_root, params, progress):
        progress(0.5, "fabricated register")
        write_register(out_root, holder[0])
        return {"n_rooms": len(holder[0].rooms)}

    monkeypatch.setattr(run, "run_register", run_register)
    return holder


@pytest.fixture
def inventory_scan(api, auth, tmp_path):
    """A scan imported through the API (its files in the object store) whose current inventory
    is a fabricated codebook result of job ``cb``."""
    client, app = api
    sid = import_fabricated(client, auth, tmp_path / "scan")
    scan = fabricate.make_scan(tmp_path / "scan2")
    fabricate.make_result(scan, tmp_path / "out")
    recs = inventory.read_inventory(tmp_path / "out")
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        put_tree(app.state.storage, layout.result_prefix(sid, job.id), tmp_path / "out")
        records.replace_inventory(s, sid, job.id, recs, {})
        cb = job.id
    return sid, cb


def run_register_job(app, settings, sid) -> str:
    with app.state.sessions.begin() as s:
        scan = s.get(Scan, sid)
        job = job_ops.create_job(s, scan, job_ops.plan_stages(scan, "register", "register"), {})
        job_id = job.id
    ctx = WorkerContext(app.state.sessions, app.state.storage, settings.work_dir)
    assert process_stage(ctx, job_id, "register") is None
    with app.state.sessions() as s:
        job = s.get(Job, job_id)
        assert job.status == "succeeded", (job.error, [r.error for r in job.stage_runs])
    return job_id


@pytest.fixture
def registered(api, settings, inventory_scan, fake_register):
    client, app = api
    sid, cb = inventory_scan
    rj = run_register_job(app, settings, sid)
    return sid, cb, rj


def _counts(app, cb):
    with app.state.sessions() as s:
        return {t.__tablename__: s.scalar(select(func.count()).select_from(t).where(t.job_id == cb))
                for t in (Register, StoreyRow, RoomRow)}


def test_publish_records_rooms_and_placements_under_the_codebook_result(api, registered):
    client, app = api
    sid, cb, rj = registered
    assert _counts(app, cb) == {"registers": 1, "storeys": 1, "rooms": 2}
    with app.state.sessions() as s:
        rows = {a.object_id: a for a in s.scalars(select(Asset).where(Asset.job_id == cb))}
        reg = s.scalar(select(Register).where(Register.job_id == cb))
        assert reg.register_job_id == rj and s.get(Scan, sid).register_token == reg.token
    assert (rows[1].storey, rows[1].room, rows[2].room, rows[3].room) == ("L0", "L0-R01", "L0-R02", None)
    assert rows[1].obox == {"center": [-0.7, 0.0, 4.15], "size": [0.6, 0.3, 0.4], "yaw_deg": 12.5}
    assert rows[1].global_id == "0" + "1".zfill(21) and rows[3].evidence_key is None
    prefix = layout.result_prefix(sid, cb)  # the register lives with its codebook result, not the register job
    assert rows[1].evidence_key == f"{prefix}/register/evidence/1.jpg"
    keys = {o.key[len(prefix) + 1:] for o in app.state.storage.list(prefix)}
    assert {"register/register.json", "register/evidence/1.jpg", "register/evidence/2.jpg",
            "register/floorplan.png", "labels.npy", "codebook.json"} <= keys
    assert not list(app.state.storage.list(layout.result_prefix(sid, rj)))
    with app.state.storage.open(f"{prefix}/register/register.json") as f:
        assert b"splatscan-register/1" in f.read()


def test_republish_replaces_and_a_redelivery_changes_nothing(api, auth, settings, registered, fake_register):
    client, app = api
    sid, cb, rj = registered
    ctx = WorkerContext(app.state.sessions, app.state.storage, settings.work_dir)
    assert process_stage(ctx, rj, "register") is None  # a redelivered message of a finished stage
    assert _counts(app, cb) == {"registers": 1, "storeys": 1, "rooms": 2}
    # the register run again with one room and one crop: replaced, old crop gone, no duplicates
    fake_register[0] = fabricated_register(rooms=("L0-R01",), crop_ids=(1,))
    run_register_job(app, settings, sid)
    assert _counts(app, cb) == {"registers": 1, "storeys": 1, "rooms": 1}
    with app.state.sessions() as s:
        rows = {a.object_id: a for a in s.scalars(select(Asset).where(Asset.job_id == cb))}
        assert s.scalar(select(func.count()).select_from(Asset).where(Asset.job_id == cb)) == 3
    assert rows[2].room == "L0-R01" and rows[2].evidence_key is None
    prefix = layout.result_prefix(sid, cb)
    assert app.state.storage.stat(f"{prefix}/register/evidence/2.jpg") is None
    # the record step itself, twice in a row: one copy
    for _ in range(2):
        with app.state.sessions.begin() as s:
            records.replace_register(s, sid, cb, fake_register[0], {}, register_job_id=rj, token="t" * 32)
    assert _counts(app, cb) == {"registers": 1, "storeys": 1, "rooms": 1}
    page = client.get(f"/v1/scans/{sid}/assets", params={"room": "L0-R01", "sort": "id"}, headers=auth)
    assert [a["id"] for a in page.json()["items"]] == [1, 2]


def _ids(client, url, auth, **params):
    r = client.get(url, params={"sort": "id", **params}, headers=auth)
    assert r.status_code == 200, r.text
    return [a["id"] for a in r.json()["items"]]


def test_asset_filters_and_detail(api, auth, registered):
    client, app = api
    sid, cb, _ = registered
    url = f"/v1/scans/{sid}/assets"
    assert _ids(client, url, auth, room="L0-R01") == [1]
    assert _ids(client, url, auth, room="unassigned") == [3]
    assert _ids(client, url, auth, storey="L0") == [1, 2, 3]
    assert _ids(client, url, auth, storey="L0", room="L0-R02") == [2]
    assert _ids(client, url, auth, storey="L9") == []
    assert _ids(client, url, auth, room="L0-R01", job=cb) == [1]
    r = client.get(url, params={"room": "L0-R01", "job": cb}, headers=auth)
    assert "immutable" not in r.headers["cache-control"]  # a register can run again
    d = client.get(f"{url}/1", headers=auth).json()
    assert (d["storey"], d["room"], d["global_id"]) == ("L0", "L0-R01", "0" + "1".zfill(21))
    assert d["obox"]["yaw_deg"] == 12.5 and d["room_position"] == pytest.approx([-0.7, 0.0, 4.15])
    assert d["building_center"] == pytest.approx([-0.7, 0.0, 4.15]) and d["evidence_url"].endswith(f"job={cb}")
    d3 = client.get(f"{url}/3", headers=auth).json()
    assert d3["room"] is None and d3["room_position"] is None and d3["storey"] == "L0"


def test_filters_before_a_register_match_nothing_unassigned(api, auth, inventory_scan):
    client, _ = api
    sid, _ = inventory_scan
    assert _ids(client, f"/v1/scans/{sid}/assets", auth, room="unassigned") == []
    assert _ids(client, f"/v1/scans/{sid}/assets", auth) == [1, 2, 3]
    d = client.get(f"/v1/scans/{sid}/assets/1", headers=auth).json()
    assert d["room"] is None and d["obox"] is None and d["evidence_url"] is None


def test_rooms_list_and_detail(api, auth, registered):
    client, _ = api
    sid, cb, _ = registered
    r = client.get(f"/v1/scans/{sid}/rooms", headers=auth)
    assert r.status_code == 200 and r.headers["etag"]
    body = r.json()
    assert body["job_id"] == cb and body["total"] == 2 and body["unassigned"] == 1
    assert body["storeys"] == [{"id": "L0", "index": 0, "elevation": 0.0, "height": 2.8}]
    assert [(x["id"], x["n_assets"]) for x in body["items"]] == [("L0-R01", 1), ("L0-R02", 1)]
    assert client.get(f"/v1/scans/{sid}/rooms", headers={**auth, "If-None-Match": r.headers["etag"]}).status_code == 304
    first = client.get(f"/v1/scans/{sid}/rooms", params={"limit": 1}, headers=auth).json()
    assert len(first["items"]) == 1 and first["next"]
    second = client.get(f"/v1/scans/{sid}/rooms", params={"limit": 1, "cursor": first["next_cursor"]},
                        headers=auth).json()
    assert [x["id"] for x in second["items"]] == ["L0-R02"] and second["next_cursor"] is None
    assert client.get(f"/v1/scans/{sid}/rooms", params={"storey": "L1"}, headers=auth).json()["total"] == 0
    room = client.get(f"/v1/scans/{sid}/rooms/L0-R01", headers=auth).json()
    assert room["polygon"] == [[0, 0], [4, 0], [4, 3], [0, 3]] and room["area_m2"] == 12.0
    assert [a["id"] for a in room["assets"]] == [1] and room["assets"][0]["room"] == "L0-R01"
    missing = client.get(f"/v1/scans/{sid}/rooms/L7-R99", headers=auth)
    assert missing.status_code == 404 and missing.headers["content-type"] == "application/problem+json"


def test_evidence_and_crop(api, auth, registered):
    client, _ = api
    sid, cb, _ = registered
    ev = client.get(f"/v1/scans/{sid}/assets/1/evidence", headers=auth).json()
    assert ev["best_view"]["view"] == "v00" and len(ev["sightings"]) == 2
    assert ev["source_frame"]["frame"] == "f0000" and ev["global_id"] == "0" + "1".zfill(21)
    crop = client.get(ev["best_view"]["crop_url"], headers=auth)
    assert crop.status_code == 200 and crop.headers["content-type"] == "image/jpeg" and crop.content[:2] == b"\xff\xd8"
    again = client.get(ev["best_view"]["crop_url"], headers={**auth, "If-None-Match": crop.headers["etag"]})
    assert again.status_code == 304
    ev3 = client.get(f"/v1/scans/{sid}/assets/3/evidence", headers=auth).json()
    assert ev3["best_view"]["crop_url"] is None and ev3["source_frame"] is None
    assert client.get(f"/v1/scans/{sid}/assets/3/evidence/crop.jpg", headers=auth).status_code == 404
    assert client.get(f"/v1/scans/{sid}/assets/999/evidence", headers=auth).status_code == 404


def test_without_a_register_409_says_how(api, auth, inventory_scan):
    client, _ = api
    sid, cb = inventory_scan
    for path in ("rooms", "rooms/L0-R01", "assets/1/evidence", "assets/1/evidence/crop.jpg", "exports/ifc",
                 "exports/geojson"):
        r = client.get(f"/v1/scans/{sid}/{path}", headers=auth)
        assert r.status_code == 409, (path, r.text)
        assert r.headers["content-type"] == "application/problem+json"
        assert "run the register stage" in r.json()["detail"] and '"from_stage": "register"' in r.json()["detail"]
    # csv: the inventory CSV until there is a register
    rows = list(csv.DictReader(io.StringIO(client.get(f"/v1/scans/{sid}/exports/csv", headers=auth).text)))
    assert len(rows) == 3
    bare = client.post("/v1/scans", json={"name": "bare", "classes": ["door"]}, headers=auth).json()["id"]
    assert client.get(f"/v1/scans/{bare}/rooms", headers=auth).status_code == 409
    assert client.get(f"/v1/scans/{bare}/exports/ifc", headers=auth).status_code == 409
    assert client.get(f"/v1/scans/{bare}/exports/csv", headers=auth).status_code == 404


def _exporters_ready() -> bool:
    from splatscan.register import exports

    return callable(getattr(exports, "export", None))


EXPORTERS = pytest.mark.skipif(not _exporters_ready(),
                               reason="splatscan.register.exports.export is not written yet (another developer)")


@EXPORTERS
@pytest.mark.parametrize("fmt", ["ifc", "csv", "cobie", "cobie-csv", "geojson", "ply"])
def test_exports_are_built_once_and_streamed(api, auth, registered, fmt):
    client, app = api
    sid, cb, _ = registered
    r = client.get(f"/v1/scans/{sid}/exports/{fmt}", headers=auth)
    assert r.status_code == 200, r.text
    assert r.content and r.headers["etag"] and "attachment" in r.headers["content-disposition"]
    if fmt == "ifc":
        assert b"ISO-10303-21" in r.content[:200] and b"IFCSPACE" in r.content
    elif fmt == "csv":
        rows = list(csv.DictReader(io.StringIO(r.text)))
        assert len(rows) == 3 and "room" in rows[0]
    elif fmt == "cobie":
        assert r.content[:2] == b"PK" and r.headers["content-type"].startswith("application/vnd.openxml")
    else:
        assert r.headers["content-type"] == "application/zip"
        assert zipfile.ZipFile(io.BytesIO(r.content)).namelist()
    built = list(app.state.storage.list(layout.export_prefix(sid, cb)))
    assert len(built) == 1
    again = client.get(f"/v1/scans/{sid}/exports/{fmt}", headers=auth)
    assert again.content == r.content
    assert client.get(f"/v1/scans/{sid}/exports/{fmt}",
                      headers={**auth, "If-None-Match": r.headers["etag"]}).status_code == 304
    # the result archive leaves the built exports out
    assert client.get(f"/v1/scans/{sid}/result", headers=auth).status_code == 200


def test_job_plans_chain_register_and_evaluation_alone_still_plans():
    scan = Scan(id="s", org_id=1, name="n", classes=["door"], has_reconstruction=True, has_masks=True, has_gt=True,
                inventory_job_id="j" * 32)
    assert job_ops.plan_stages(scan, None, None) == ["codebook", "register", "checks", "evaluation"]
    assert job_ops.plan_stages(scan, "register", None) == ["register", "checks", "evaluation"]
    assert job_ops.plan_stages(scan, "evaluation", None) == ["evaluation"]
    fresh = Scan(id="t", org_id=1, name="n", classes=["door"], has_reconstruction=True, has_masks=True, has_gt=False,
                 inventory_job_id=None)
    with pytest.raises(Exception, match="a codebook result"):
        job_ops.plan_stages(fresh, "register", "register")


def test_codebook_then_register_chain_in_one_job(api, auth, settings, tmp_path, monkeypatch):
    """The real codebook stage, then the register (fabricated) on that job's own result."""
    import splatscan.register.run as run
    from services.api.inprocess import InProcessEnqueuer

    def run_register(scan_root, out_root, params, progress):
        ids = [r.object_id for r in inventory.read_inventory(out_root)]
        reg = fabricated_register()
        keep = [a for a in reg.assets if a.id in ids]
        extra = [rm.RegisteredAsset(i, "door", 1.0, "L0", "L0-R01", (0.0, 0.0, 1.0), (0.0, 0.0, 1.0),
                                    rm.OrientedBox((0.0, 0.0, 1.0), (1.0, 0.5, 2.0), 0.0), f"x{i:021d}", None)
                 for i in ids if i not in {a.id for a in keep}]
        write_register(out_root, rm.Register(reg.scan, reg.frame, reg.storeys, reg.rooms, tuple(keep + extra)))
        return {}

    monkeypatch.setattr(run, "run_register", run_register)
    client, app = api
    sid = import_fabricated(client, auth, tmp_path / "scan")
    runner = InProcessEnqueuer(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir), backoff_s=0.01)
    app.state.enqueuer = runner
    job = client.post(f"/v1/scans/{sid}/jobs", json={"from_stage": "codebook", "to_stage": "register"},
                      headers=auth).json()
    assert job["stages"] == ["codebook", "register"]
    runner.join(120)
    job = client.get(f"/v1/jobs/{job['id']}", headers=auth).json()
    assert job["status"] == "succeeded", job
    rooms = client.get(f"/v1/scans/{sid}/rooms", headers=auth).json()
    assert rooms["job_id"] == job["id"] and rooms["total"] == 2
    placed = client.get(f"/v1/scans/{sid}/assets", params={"storey": "L0"}, headers=auth).json()["items"]
    assert placed and len(placed) == len(client.get(f"/v1/scans/{sid}/assets", headers=auth).json()["items"])
