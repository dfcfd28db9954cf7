import csv
import io
import json
import tarfile

import fabricate
import pytest

from services.api import schemas
from splatscan import inventory
from splatscan.infra import layout, records
from splatscan.infra.db import Job, Scan
from splatscan.infra.storage import put_tree
from splatscan.inventory import AssetRecord


@pytest.fixture
def published(api, auth, tmp_path):
    """A scan whose inventory is a fabricated codebook result plus 250 generated assets."""
    client, app = api
    sid = client.post("/v1/scans", json={"name": "inv", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    scan = fabricate.make_scan(tmp_path / "scan")
    fabricate.make_result(scan, tmp_path / "out")
    recs = inventory.read_inventory(tmp_path / "out")
    thumbs = inventory.write_thumbnails(scan, tmp_path / "out", recs)
    labels = fabricate.CLASSES
    recs += [AssetRecord(100 + i, labels[i % 3], round((i * 37 % 100) / 100, 2), {}, 1, 10,
                         (i * 0.1, 0.0, 1.0), (i * 0.1 - 0.1, -0.1, 0.9), (i * 0.1 + 0.1, 0.1, 1.1))
             for i in range(250)]
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        prefix = layout.result_prefix(sid, job.id)
        put_tree(app.state.storage, prefix, tmp_path / "out")
        records.replace_views(s, sid, [(v, 96, 72, None) for v in scan.view_names])
        records.replace_inventory(s, sid, job.id, recs, {i: f"{prefix}/thumbnails/{p.name}" for i, p in thumbs.items()})
    return sid, recs


def _all_pages(client, url, auth, **params):
    items, cursor, pages = [], None, 0
    while True:
        r = client.get(url, params={**params, **({"cursor": cursor} if cursor else {})}, headers=auth)
        assert r.status_code == 200, r.text
        schemas.AssetsPublic.model_validate(r.json())  # the hand-built body keeps the documented shape
        items += r.json()["items"]
        pages += 1
        cursor = r.json()["next_cursor"]
        if cursor is None:
            return items, pages


@pytest.mark.parametrize("sort", ["-confidence", "confidence", "id", "-id", "label", "-label"])
def test_cursor_pages_cover_everything_once_in_order(api, auth, published, sort):
    client, _ = api
    sid, recs = published
    items, pages = _all_pages(client, f"/v1/scans/{sid}/assets", auth, sort=sort, limit=37)
    assert pages == 7
    field = {"confidence": "confidence", "id": "object_id", "label": "label"}[sort.lstrip("-")]
    by_id = sorted(recs, key=lambda r: r.object_id)  # ties: id ascending in both directions
    expected = sorted(by_id, key=lambda r: getattr(r, field), reverse=sort.startswith("-"))
    assert [a["id"] for a in items] == [r.object_id for r in expected]


def test_filters(api, auth, published):
    client, _ = api
    sid, recs = published
    url = f"/v1/scans/{sid}/assets"
    got = client.get(url, params={"label": ["door", "window"], "min_confidence": 0.5, "limit": 1000},
                     headers=auth).json()["items"]
    want = {r.object_id for r in recs if r.label in ("door", "window") and r.confidence >= 0.5}
    assert {a["id"] for a in got} == want and want
    boxed = client.get(url, params={"box": "-1.5,-1.5,3,0,1.5,5", "limit": 1000}, headers=auth).json()["items"]
    assert {a["id"] for a in boxed} == {r.object_id for r in recs if r.center[0] <= 0 and 3 <= r.center[2] <= 5}
    assert client.get(url, params={"box": "1,2,3"}, headers=auth).status_code == 422
    assert client.get(url, params={"cursor": "garbage"}, headers=auth).status_code == 422
    summary = client.get(f"/v1/scans/{sid}/assets/summary", headers=auth).json()
    assert summary["total"] == len(recs)
    assert {c["label"]: c["count"] for c in summary["by_label"]} == {c: sum(r.label == c for r in recs)
                                                                       for c in fabricate.CLASSES}


def test_asset_details_thumbnail_exports_archive(api, auth, published):
    client, _ = api
    sid, recs = published
    d = client.get(f"/v1/scans/{sid}/assets/1", headers=auth).json()
    assert d["label"] == "door" and d["label_scores"] == {"door": 1.9}
    assert d["box"] == {"min": [-1.0, -1.0, 4.0], "max": [-0.4, 1.0, 4.3]}
    assert {v["view"] for v in d["views"]} == {"v00", "v01", "v02", "v03"}
    assert {v["source"] for v in d["views"]} == {"mask", "render"}
    assert client.get(d["thumbnail_url"], headers=auth).headers["content-type"] == "image/jpeg"
    assert client.get(f"/v1/scans/{sid}/assets/100", headers=auth).json()["thumbnail_url"] is None
    assert client.get(f"/v1/scans/{sid}/assets/99999", headers=auth).status_code == 404

    rows = list(csv.DictReader(io.StringIO(client.get(f"/v1/scans/{sid}/exports/csv", headers=auth).text)))
    assert len(rows) == len(recs) and rows[0]["label"] == "door"
    js = client.get(f"/v1/scans/{sid}/exports/json", headers=auth).json()
    assert [a["object_id"] for a in js] == sorted(r.object_id for r in recs)
    coco = client.get(f"/v1/scans/{sid}/exports/coco", headers=auth).json()
    assert len(coco["images"]) == 4 and {a["asset_id"] for a in coco["annotations"]} == {1, 2, 3}

    r = client.get(f"/v1/scans/{sid}/result", headers=auth)
    assert r.status_code == 200
    with tarfile.open(fileobj=io.BytesIO(r.content)) as t:
        names = set(t.getnames())
        assert {"result/codebook.json", "result/detections.json", "result/object_gaussians.npz"} <= names
        assert json.load(t.extractfile("result/codebook.json"))["format"] == "splatscan-codebook/1"


def test_evaluation_endpoint(api, auth, published):
    client, app = api
    sid, _ = published
    assert client.get(f"/v1/scans/{sid}/evaluation", headers=auth).status_code == 404
    with app.state.sessions.begin() as s:
        records.record_evaluation(s, sid, s.get(Scan, sid).inventory_job_id, {"AP50": 0.5})
    assert client.get(f"/v1/scans/{sid}/evaluation", headers=auth).json()["metrics"] == {"AP50": 0.5}


def test_hand_built_bodies_keep_their_schemas_and_cursors_their_type(api, auth, published):
    client, _ = api
    sid, _ = published
    d = client.get(f"/v1/scans/{sid}/assets/1", headers=auth).json()
    schemas.AssetDetail.model_validate(d)
    import base64

    label_cursor = base64.urlsafe_b64encode(json.dumps(["door", 5]).encode()).decode()
    r = client.get(f"/v1/scans/{sid}/assets", params={"sort": "-confidence", "cursor": label_cursor}, headers=auth)
    assert r.status_code == 422 and "cursor" in r.json()["detail"]


@pytest.mark.parametrize("reads", ["async", "threads"])
def test_inventory_read_survives_a_dropped_database_connection(api, auth, published, reads):
    """Neither read pool pings each checkout: a dead connection costs one retry, not an error.
    "async" is the pool the lifespan opens on PostgreSQL; "threads" the fallback's."""
    from sqlalchemy import text

    from services.api.reads import AsyncReads, ThreadReads, application_name
    from splatscan.infra.db import make_engine

    client, app = api
    sid, _ = published
    settings = app.state.settings
    url = f"/v1/scans/{sid}/assets"
    engine = None
    if reads == "threads":
        engine = make_engine(settings.database_url, settings.database_schema, pool_pre_ping=False, pool_size=1,
                             max_overflow=0)
        app.state.reads = ThreadReads(engine, threads=1)
    else:
        assert isinstance(app.state.reads, AsyncReads)
    from services.api.inventory_cache import InventoryCache

    app.state.inventory_cache = InventoryCache(max_bytes=0, max_index_rows=0)  # every read goes to the database
    try:
        first = client.get(url, headers=auth).json()
        with app.state.sessions() as s:
            if engine is not None:
                with engine.connect() as conn:  # the one pooled connection
                    pids = [conn.execute(text("SELECT pg_backend_pid()")).scalar()]
            else:
                pids = s.execute(text("SELECT pid FROM pg_stat_activity WHERE application_name = :n"),
                                 {"n": application_name(settings.database_schema)}).scalars().all()
            assert pids
            for pid in pids:
                assert s.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": pid}).scalar()
        again = client.get(url, headers=auth)
        assert again.status_code == 200 and again.json() == first
    finally:
        if engine is not None:
            engine.dispose()

def test_the_in_process_inventory_answers_exactly_as_the_database(api, auth, published, settings, sessions):
    """The held inventory (services/api/inventory_index.py) and the SQL path give the same
    pages for every sort, filter and cursor (ties in confidence included)."""
    from fastapi.testclient import TestClient
    from fixtures import RecordingEnqueuer

    from services.api.app import create_app
    from services.api.inventory_cache import InventoryCache

    sid, _ = published
    app = create_app(settings.model_copy(update={"rate_limit_per_s": 1e6, "rate_limit_burst": 10**6}),
                     enqueuer=RecordingEnqueuer(), sessions=sessions)
    with TestClient(app) as client:
        _compare_paths(client, app, auth, sid, InventoryCache)


def test_the_in_process_inventory_answers_exactly_as_the_database_with_a_register(api, auth, published, settings,
                                                                                  sessions):
    """The same, with the register's placement filters (storey, room, room=unassigned) and
    the detail's placement fields, after a register placed the assets."""
    from fastapi.testclient import TestClient
    from fixtures import RecordingEnqueuer

    from services.api.app import create_app
    from services.api.inventory_cache import InventoryCache
    from splatscan.register import model as rm

    sid, recs = published
    rooms = tuple(rm.Room(f"L{k // 2}-R0{k % 2 + 1}", f"L{k // 2}", f"room {k}", ((0, 0), (1, 0), (1, 1)), 0.5, 2.8)
                  for k in range(4))
    assets = tuple(rm.RegisteredAsset(
        r.object_id, r.label, r.confidence, None if i % 11 == 0 else f"L{i % 2}",
        None if i % 5 == 0 or i % 11 == 0 else f"L{i % 2}-R0{i % 3 % 2 + 1}", tuple(r.center),
        None, rm.OrientedBox(tuple(r.center), (0.2, 0.1, 0.3), float(i % 180)), f"g{i:021d}", None)
        for i, r in enumerate(recs))
    register = rm.Register("inv", rm.Frame(((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)), 1.0, "sfm",
                                           (0, 0, 1), 1, 0.0),
                           (rm.Storey("L0", 0, 0.0, 2.8), rm.Storey("L1", 1, 3.0, 2.8)), rooms, assets)
    with sessions.begin() as s:
        job_id = s.get(Scan, sid).inventory_job_id
        records.replace_register(s, sid, job_id, register, {}, register_job_id=job_id, token="a" * 32)
    app = create_app(settings.model_copy(update={"rate_limit_per_s": 1e6, "rate_limit_burst": 10**6}),
                     enqueuer=RecordingEnqueuer(), sessions=sessions)
    with TestClient(app) as client:
        extra = [{"storey": "L0"}, {"room": "L1-R02", "sort": "label"}, {"room": "unassigned", "sort": "-id"},
                 {"storey": "unassigned", "sort": "confidence"}, {"storey": "L1", "room": "L1-R01", "label": "door"},
                 {"room": "L9-R99"}]
        _compare_paths(client, app, auth, sid, InventoryCache, extra)
        app.state.inventory_cache = InventoryCache()  # held: it counts
        r = client.get(f"/v1/scans/{sid}/assets", params={"room": "unassigned", "limit": 1000}, headers=auth).json()
        assert r["total"] == sum(1 for a in assets if a.room is None) > 0


def _compare_paths(client, app, auth, sid, InventoryCache, extra=()):
    url = f"/v1/scans/{sid}/assets"
    cases = [{"sort": s} for s in ("-confidence", "confidence", "id", "-id", "label", "-label")]
    cases += [{"label": "door", "sort": "-confidence"}, {"min_confidence": 0.5, "sort": "label"},
              {"box": "0,-1,0,10,1,2", "sort": "-label"}, {"label": ["door", "window"], "min_confidence": 0.3}]
    cases += list(extra)
    for params in cases:
        pages = {}
        for mode, cache in (("held", InventoryCache()), ("sql", InventoryCache(max_bytes=0, max_index_rows=0))):
            app.state.inventory_cache = cache
            out, cursor = [], None
            while True:
                r = client.get(url, params={**params, "limit": 23, **({"cursor": cursor} if cursor else {})},
                               headers=auth)
                assert r.status_code == 200, r.text
                body = r.json()
                if mode == "held":  # the held inventory also counts the matches
                    assert body.pop("total") == _expected_total(client, url, params, auth)
                else:
                    assert body.pop("total") is None
                out.append(body)
                cursor = r.json()["next_cursor"]
                if cursor is None:
                    break
            pages[mode] = out
        assert pages["held"] == pages["sql"], params
    for mode, cache in (("held", InventoryCache()), ("sql", InventoryCache(max_bytes=0, max_index_rows=0))):
        app.state.inventory_cache = cache
        pages[mode] = [client.get(f"{url}/{i}", headers=auth).json() for i in (1, 2, 100, 105, 110, 9999)]
    assert pages["held"] == pages["sql"]


def _expected_total(client, url, params, auth) -> int:
    items, cursor = [], None
    while True:
        r = client.get(url, params={**params, "limit": 1000, **({"cursor": cursor} if cursor else {})}, headers=auth)
        items += r.json()["items"]
        cursor = r.json()["next_cursor"]
        if cursor is None:
            return len(items)
