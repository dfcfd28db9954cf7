"""Inspectors' corrections through the REST API (docs/corrections.md): each edit kind on a scan
with an inventory, conditional edits (If-Match), organisation isolation, merged assets' 410,
reverts, the edit log's pages, the corrected inventory in the lists and the exports, and the
edits re-anchored onto a newer codebook job (each applied or listed as a conflict)."""

import csv
import io
import json
import uuid

import fabricate
import pytest
from fixtures import import_with_inventory, new_key, publish_codebook_result

from services.api import schemas


@pytest.fixture
def inv(api, auth, tmp_path):
    client, app = api
    sid, job_id = import_with_inventory(client, app, auth, tmp_path)
    return client, app, sid, job_id


def _asset(client, auth, sid, oid):
    r = client.get(f"/v1/scans/{sid}/assets/{oid}", headers=auth)
    assert r.status_code == 200, r.text
    return r


def _listed(client, auth, sid, **params):
    r = client.get(f"/v1/scans/{sid}/assets", params={"limit": 1000, **params}, headers=auth)
    assert r.status_code == 200, r.text
    schemas.AssetsPublic.model_validate(r.json())
    return {a["id"]: a for a in r.json()["items"]}


def test_relabel_delete_restore_box_attributes(inv, auth):
    client, _, sid, _ = inv
    url = f"/v1/scans/{sid}/assets/1"
    assert _listed(client, auth, sid)[1]["edited"] is False
    etag = _asset(client, auth, sid, 1).headers["ETag"]
    r = client.patch(url, json={"label": "window", "comment": "it is glazed"}, headers={**auth, "If-Match": etag})
    assert r.status_code == 200, r.text
    body = schemas.AssetDetail.model_validate(r.json())
    assert body.label == "window" and body.edited and r.headers["ETag"] != etag and r.headers["X-Edit-Ids"]
    assert _asset(client, auth, sid, 1).headers["ETag"] == r.headers["ETag"]  # GET and PATCH agree
    listed = _listed(client, auth, sid)
    assert listed[1]["label"] == "window" and listed[1]["edited"] and not listed[2]["edited"]

    box = {"bbox_min": [-1.1, -1.0, 4.0], "bbox_max": [-0.4, 1.2, 4.4]}
    r = client.patch(url, json={"box": box, "attributes": {"tag": "FE-12"}}, headers=auth)
    assert r.status_code == 200, r.text
    assert r.json()["box"] == {"min": box["bbox_min"], "max": box["bbox_max"]}
    assert r.json()["attributes"] == {"tag": "FE-12"} and len(r.headers["X-Edit-Ids"].split(",")) == 2

    r = client.patch(url, json={"deleted": True}, headers=auth)
    assert r.status_code == 200 and r.json()["deleted"] is True
    assert 1 not in _listed(client, auth, sid)
    assert _listed(client, auth, sid, include_deleted="true")[1]["deleted"] is True
    assert client.get(f"/v1/scans/{sid}/assets/summary", headers=auth).json()["total"] == 2
    assert client.patch(url, json={"deleted": True}, headers=auth).status_code == 409  # already deleted
    r = client.patch(url, json={"deleted": False}, headers=auth)
    assert r.status_code == 200 and r.json()["deleted"] is False and 1 in _listed(client, auth, sid)
    assert client.get(f"/v1/scans/{sid}", headers=auth).json()["corrected_assets"] == 1

    log = client.get(f"/v1/scans/{sid}/edits", headers=auth).json()
    assert [e["kind"] for e in log["items"]] == ["restore", "delete", "attributes", "box", "relabel"]
    first = log["items"][-1]
    assert first["before"][0]["label"] == "door" and first["after"][0]["label"] == "window"
    assert first["comment"] == "it is glazed" and first["author"]["org"].startswith("org-")


def test_invalid_bodies_name_the_field(inv, auth):
    client, _, sid, _ = inv
    url = f"/v1/scans/{sid}/assets/1"
    for body, field in (({"label": "sofa"}, "label"), ({"box": {"bbox_min": [0, 0, 0]}}, "box"),
                        ({"colour": "red"}, "colour"), ({"box": {"bbox_min": [1, 1, 1], "bbox_max": [0, 0, 0]}},
                                                        "box"), ({"box": None}, "box"), ({"deleted": None}, "deleted"),
                        ({"attributes": None}, "attributes"), ({"label": None}, "label")):
        r = client.patch(url, json=body, headers=auth)
        assert r.status_code == 422, (body, r.text)
        assert r.headers["content-type"].startswith("application/problem+json")
        assert any(field in e["name"] for e in r.json()["errors"]), (body, r.json())
    assert client.patch(f"/v1/scans/{sid}/assets/99", json={"label": "door"}, headers=auth).status_code == 404


def test_a_stale_if_match_is_412(inv, auth):
    client, _, sid, _ = inv
    url = f"/v1/scans/{sid}/assets/2"
    etag = _asset(client, auth, sid, 2).headers["ETag"]
    assert client.patch(url, json={"label": "door"}, headers={**auth, "If-Match": etag}).status_code == 200
    r = client.patch(url, json={"label": "fire extinguisher"}, headers={**auth, "If-Match": etag})
    assert r.status_code == 412 and r.headers["content-type"].startswith("application/problem+json")
    assert _asset(client, auth, sid, 2).json()["label"] == "door"
    # an edit of another asset leaves this one's ETag as it was
    fresh = _asset(client, auth, sid, 2).headers["ETag"]
    assert client.patch(f"/v1/scans/{sid}/assets/3", json={"label": "door"}, headers=auth).status_code == 200
    assert client.patch(url, json={"label": "window"}, headers={**auth, "If-Match": fresh}).status_code == 200


def test_another_organisation_sees_nothing(inv, auth, sessions):
    client, _, sid, _ = inv
    other = new_key(sessions, f"org-{uuid.uuid4().hex[:6]}")
    r = client.patch(f"/v1/scans/{sid}/assets/1", json={"label": "window"}, headers=auth)
    edit_id = r.headers["X-Edit-Ids"]
    for method, url, body in (("patch", f"/v1/scans/{sid}/assets/1", {"label": "door"}),
                              ("post", f"/v1/scans/{sid}/assets/merge", {"asset_ids": [1, 2]}),
                              ("get", f"/v1/scans/{sid}/edits", None),
                              ("get", f"/v1/scans/{sid}/edits/conflicts", None),
                              ("post", f"/v1/scans/{sid}/edits/{edit_id}/revert", None)):
        r = client.request(method, url, json=body, headers=other)
        assert r.status_code == 404, (method, url, r.text)
    assert _asset(client, auth, sid, 1).json()["label"] == "window"


def test_merge_keeps_the_smallest_id_and_the_others_answer_410(inv, auth):
    client, _, sid, _ = inv
    r = client.post(f"/v1/scans/{sid}/assets/merge", json={"asset_ids": [3, 1]}, headers=auth)
    assert r.status_code == 200, r.text
    merged = r.json()
    assert merged["id"] == 1 and merged["edited"]
    # refitted to both assets' Gaussians (fabricate.OBJECTS: z 3.5-3.7 and 4.0-4.3)
    assert merged["box"]["min"][2] < 3.6 and merged["box"]["max"][2] > 4.2 and merged["n_gaussians"] == 80
    r = client.get(f"/v1/scans/{sid}/assets/3", headers=auth)
    assert r.status_code == 410 and r.headers["X-Merged-Into"] == "1" and "asset 1" in r.json()["detail"]
    assert r.json()["merged_into"] == 1 and r.headers["content-type"].startswith("application/problem+json")
    patched = client.patch(f"/v1/scans/{sid}/assets/3", json={"label": "door"}, headers=auth)
    assert patched.status_code == 410 and patched.json()["merged_into"] == 1
    assert set(_listed(client, auth, sid)) == {1, 2}
    assert set(_listed(client, auth, sid, include_deleted="true")) == {1, 2}
    # the merge undone: both back as they were
    assert client.get(f"/v1/scans/{sid}/edits", params={"asset": 3}, headers=auth).json()["total"] == 1  # merged in
    edit_id = client.get(f"/v1/scans/{sid}/edits", headers=auth).json()["items"][0]["id"]
    assert client.post(f"/v1/scans/{sid}/edits/{edit_id}/revert", headers=auth).status_code == 201
    assert set(_listed(client, auth, sid)) == {1, 2, 3}
    assert _asset(client, auth, sid, 3).json()["label"] == "fire extinguisher"


def test_revert_undoes_once_then_409(inv, auth):
    client, _, sid, _ = inv
    r = client.patch(f"/v1/scans/{sid}/assets/2", json={"label": "door"}, headers=auth)
    edit_id = r.headers["X-Edit-Ids"]
    r = client.post(f"/v1/scans/{sid}/edits/{edit_id}/revert", json={"comment": "wrong asset"}, headers=auth)
    assert r.status_code == 201, r.text
    revert = schemas.EditPublic.model_validate(r.json())
    assert revert.kind == "revert" and revert.reverts == edit_id and revert.comment == "wrong asset"
    assert _asset(client, auth, sid, 2).json()["label"] == "window"
    assert _asset(client, auth, sid, 2).json()["edited"] is False
    assert client.get(f"/v1/scans/{sid}/edits/{edit_id}", headers=auth).json()["reverted_by"] == revert.id
    again = client.post(f"/v1/scans/{sid}/edits/{edit_id}/revert", headers=auth)
    assert again.status_code == 409 and again.headers["content-type"].startswith("application/problem+json")
    assert client.post(f"/v1/scans/{sid}/edits/e-000000000000/revert", headers=auth).status_code == 404
    again = client.post(f"/v1/scans/{sid}/edits/{revert.id}/revert", headers=auth)  # a revert of the revert
    assert again.status_code == 201, again.text
    assert _asset(client, auth, sid, 2).json()["label"] == "door"
    assert client.get(f"/v1/scans/{sid}/edits", params={"asset": 2}, headers=auth).json()["total"] == 3


def test_the_edit_log_pages_and_filters(inv, auth):
    client, _, sid, _ = inv
    for label in ("window", "fire extinguisher", "door", "window", "door"):
        assert client.patch(f"/v1/scans/{sid}/assets/1", json={"label": label}, headers=auth).status_code in (200, 409)
    assert client.patch(f"/v1/scans/{sid}/assets/2", json={"attributes": {"tag": "W-1"}}, headers=auth).status_code \
        == 200
    seen, cursor, pages = [], None, 0
    while True:
        r = client.get(f"/v1/scans/{sid}/edits", params={"limit": 2, **({"cursor": cursor} if cursor else {})},
                       headers=auth)
        assert r.status_code == 200, r.text
        page = schemas.EditsPublic.model_validate(r.json())
        assert page.total == 6 and page.conflicts == 0
        seen += [e.id for e in page.items]
        pages += 1
        cursor = page.next_cursor
        if cursor is None:
            break
        assert r.headers["Link"].endswith('rel="next"')
    assert pages == 3 and len(set(seen)) == 6
    only = client.get(f"/v1/scans/{sid}/edits", params={"asset": 2}, headers=auth).json()
    assert only["total"] == 1 and only["items"][0]["kind"] == "attributes"
    assert client.get(f"/v1/scans/{sid}/edits", params={"cursor": "junk"}, headers=auth).status_code == 422


def test_exports_carry_the_corrections(inv, auth):
    client, _, sid, job_id = inv
    named = client.get(f"/v1/scans/{sid}/exports/csv", params={"job": job_id}, headers=auth)
    assert "immutable" not in named.headers["cache-control"]  # the current job's: an edit changes it
    client.patch(f"/v1/scans/{sid}/assets/1", json={"label": "window"}, headers=auth)
    client.patch(f"/v1/scans/{sid}/assets/3", json={"deleted": True}, headers=auth)
    r = client.get(f"/v1/scans/{sid}/exports/csv", headers=auth)
    assert r.status_code == 200 and r.headers["X-Corrected-Assets"] == "2"
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert {int(row["asset_id"]): row["label"] for row in rows} == {1: "window", 2: "window"}
    client.patch(f"/v1/scans/{sid}/assets/2", json={"attributes": {"tag": "W-7"}}, headers=auth)
    r = client.get(f"/v1/scans/{sid}/exports/json", headers=auth)
    assert {a["object_id"]: a["label"] for a in r.json()} == {1: "window", 2: "window"}
    assert {a["object_id"]: (a["edited"], a["attributes"]) for a in r.json()} == {1: (True, {}),
                                                                                2: (True, {"tag": "W-7"})}
    assert r.headers["X-Corrected-Assets"] == "3"
    coco = client.get(f"/v1/scans/{sid}/exports/coco", headers=auth).json()
    assert coco["info"]["corrected_assets"] == 3
    assert {a["asset_id"] for a in coco["annotations"]} <= {1, 2}


def test_a_new_job_takes_the_edits_or_lists_them_as_conflicts(inv, auth, tmp_path):
    """A codebook re-run with other parameters: other object ids, slightly other boxes, one
    object gone. Each edit is applied to the asset that is the same object, or listed as a
    conflict; none is lost."""
    from splatscan.infra import edits

    client, app, sid, _ = inv
    client.patch(f"/v1/scans/{sid}/assets/1", json={"label": "window", "attributes": {"tag": "D-1"}}, headers=auth)
    client.patch(f"/v1/scans/{sid}/assets/2", json={"deleted": True}, headers=auth)
    client.patch(f"/v1/scans/{sid}/assets/3", json={"attributes": {"tag": "FE-12"}}, headers=auth)
    out = _rerun_result(tmp_path)
    with app.state.sessions.begin() as s:
        new_job = publish_codebook_result(s, app.state.storage, sid, out, {"codebook": {"tau_object": 0.5}})
        edits.correct_job(s, sid, new_job, out, tmp_path / "scan3")  # what the inventory publisher does
    app.state.inventory_cache.drop_scan(sid)
    listed = _listed(client, auth, sid, include_deleted="true")
    assert {a["id"] for a in listed.values()} == {11, 12}
    assert listed[12]["label"] == "window" and listed[12]["attributes"] == {"tag": "D-1"}  # was asset 1
    assert listed[11]["deleted"] is True  # was asset 2
    conflicts = client.get(f"/v1/scans/{sid}/edits/conflicts", headers=auth).json()
    assert conflicts["job_id"] == new_job
    assert [(c["edit"]["kind"], c["edit"]["asset_ids"]) for c in conflicts["items"]] == [("attributes", [3])]
    assert conflicts["items"][0]["reason"] == "not_found"
    scan = client.get(f"/v1/scans/{sid}", headers=auth).json()
    assert scan["edit_conflicts"] == 1 and scan["corrected_assets"] == 2
    assert client.get(f"/v1/scans/{sid}/edits", headers=auth).json()["conflicts"] == 1


def _rerun_result(tmp_path):
    """The fabricated result as another codebook run would give it: ids 12 (the door), 11 (the
    window), boxes a few centimetres off, the fire extinguisher not found."""
    scan = fabricate.make_scan(tmp_path / "scan3")
    out = tmp_path / "rerun"
    fabricate.make_result(scan, out)
    doc = json.loads((out / "codebook.json").read_text())
    ids = {1: 12, 2: 11}
    objects = []
    for o in doc["objects"]:
        if o["id"] in ids:
            o["id"] = ids[o["id"]]
            o["bbox_min"] = [v - 0.02 for v in o["bbox_min"]]
            o["bbox_max"] = [v + 0.03 for v in o["bbox_max"]]
            objects.append(o)
    doc["objects"] = objects
    (out / "codebook.json").write_text(json.dumps(doc))
    import numpy as np

    groups = dict(np.load(out / "object_gaussians.npz"))
    np.savez(out / "object_gaussians.npz", **{str(ids[int(k)]): v for k, v in groups.items() if int(k) in ids})
    _renumber_masks(out, ids)
    return out


def _renumber_masks(out, ids):
    from splatscan.scene import MaskRecord, ViewMasks

    for p in sorted((out / "masks").glob("*.json")):
        vm = ViewMasks.read(p, unique_ids=False)
        keep = [MaskRecord(ids[m.id], m.label, m.rle, m.score) for m in vm.masks if m.id in ids]
        ViewMasks(vm.view, vm.width, vm.height, keep).write(p)
    dets = json.loads((out / "detections.json").read_text())
    (out / "detections.json").write_text(json.dumps({v: [{**d, "object": ids[d["object"]]} for d in items
                                                         if d["object"] in ids] for v, items in dets.items()}))


def test_openapi_documents_the_corrections(api):
    client, _ = api
    doc = client.get("/openapi.json").json()
    paths = doc["paths"]
    assert "patch" in paths["/v1/scans/{scan_id}/assets/{object_id}"]
    for path in ("/v1/scans/{scan_id}/assets", "/v1/scans/{scan_id}/assets/merge",
                 "/v1/scans/{scan_id}/assets/{object_id}/split", "/v1/scans/{scan_id}/edits/{edit_id}/revert"):
        assert "post" in paths[path], path
    patch = paths["/v1/scans/{scan_id}/assets/{object_id}"]["patch"]
    assert {"200", "409", "410", "412", "422", "404"} <= set(patch["responses"])
    assert any(p["name"] == "If-Match" for p in patch["parameters"])
    assert "get" in paths["/v1/scans/{scan_id}/edits"] and "get" in paths["/v1/scans/{scan_id}/edits/conflicts"]


def test_add_and_split_from_boxes_on_a_view(inv, auth):
    client, _, sid, _ = inv
    r = client.post(f"/v1/scans/{sid}/assets", json={"label": "door", "view": "v01", "box": [58, 40, 12, 14]},
                    headers={**auth, "Idempotency-Key": "add-1"})
    assert r.status_code == 201, r.text
    added = schemas.AssetDetail.model_validate(r.json())
    assert added.origin == "added" and added.label == "door" and added.edited and added.id > 3
    assert r.headers["Location"].endswith(f"/v1/scans/{sid}/assets/{added.id}")
    assert added.box.min[2] >= 5.5  # the background the box sees, beyond every object
    again = client.post(f"/v1/scans/{sid}/assets", json={"label": "door", "view": "v01", "box": [58, 40, 12, 14]},
                        headers={**auth, "Idempotency-Key": "add-1"})
    assert again.status_code == 201 and again.json()["id"] == added.id  # replayed, not added twice
    assert len(_listed(client, auth, sid)) == 4
    bad = client.post(f"/v1/scans/{sid}/assets", json={"label": "door", "view": "nope", "box": [1, 1, 5, 5]},
                      headers=auth)
    assert bad.status_code == 422, bad.text

    r = client.post(f"/v1/scans/{sid}/assets/1/split", json={"view": "v01", "box": [36, 21, 10, 15]}, headers=auth)
    assert r.status_code == 201, r.text
    piece = schemas.AssetDetail.model_validate(r.json())
    assert piece.origin == "split" and piece.label == "door" and piece.id not in (1, 2, 3, added.id)
    rest = _asset(client, auth, sid, 1).json()
    assert rest["n_gaussians"] + piece.n_gaussians == 40 and 0 < piece.n_gaussians < 40
    assert all(lo < hi for lo, hi in zip(piece.box.min, piece.box.max, strict=True))
    door_lo, door_hi = (-1.0, -1.0, 4.0), (-0.4, 1.0, 4.3)  # fabricate.OBJECTS: the piece is inside the door
    assert all(a >= b - 1e-6 for a, b in zip(piece.box.min, door_lo, strict=True))
    assert all(a <= b + 1e-6 for a, b in zip(piece.box.max, door_hi, strict=True))
    assert len(_listed(client, auth, sid)) == 5
    kinds = [e["kind"] for e in client.get(f"/v1/scans/{sid}/edits", headers=auth).json()["items"]]
    assert kinds == ["split", "add"]


def test_the_register_reads_the_corrected_inventory_and_its_exports_follow(inv, auth, settings, monkeypatch):
    """The worker's register stage runs on the corrected result (the real worker path, a
    fabricated register that keeps what it read); its exports then show the edits, and an edit
    after the register shows in them at once (the register corrected for the export)."""
    import dataclasses

    from test_register_api import fabricated_register, run_register_job, write_register

    import splatscan.register.run as run
    from splatscan import inventory

    client, app, sid, _ = inv
    read = {}

    def run_register(scan_root, out_root, params, progress):
        read.update({a.object_id: a.label for a in inventory.read_inventory(out_root)})
        reg = fabricated_register()
        assets = tuple(dataclasses.replace(a, label=read[a.id]) for a in reg.assets if a.id in read)
        write_register(out_root, dataclasses.replace(reg, assets=assets))
        return {"n_rooms": len(reg.rooms)}

    monkeypatch.setattr(run, "run_register", run_register)
    client.patch(f"/v1/scans/{sid}/assets/1", json={"label": "window"}, headers=auth)
    client.patch(f"/v1/scans/{sid}/assets/3", json={"deleted": True}, headers=auth)
    run_register_job(app, settings, sid)
    assert read == {1: "window", 2: "window"}
    r = client.get(f"/v1/scans/{sid}/exports/csv", headers=auth)  # the register's CSV (storey, room columns)
    assert r.status_code == 200 and "storey" in r.text.splitlines()[0], r.text
    assert r.headers["X-Corrected-Assets"] == "2"
    assert {row["asset_id"]: row["label"] for row in csv.DictReader(io.StringIO(r.text))} == {"1": "window",
                                                                                              "2": "window"}
    listed = _listed(client, auth, sid)
    assert listed[1]["label"] == "window" and set(listed) == {1, 2}  # the register publish kept the corrections
    # an edit after the register: its exports show it at once (the register corrected, not run again)
    client.patch(f"/v1/scans/{sid}/assets/2", json={"label": "door"}, headers=auth)
    client.patch(f"/v1/scans/{sid}/assets/1", json={"deleted": True}, headers=auth)
    r = client.get(f"/v1/scans/{sid}/exports/csv", headers=auth)
    assert r.status_code == 200 and r.headers["X-Corrected-Assets"] == "3", r.text
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert {row["asset_id"]: row["label"] for row in rows} == {"2": "door"} and rows[0]["room"] == "L0-R02"
    assert client.get(f"/v1/scans/{sid}/exports/ifc", headers=auth).status_code == 200
    assert client.get(f"/v1/scans/{sid}/checks", headers=auth).status_code == 409  # no checks ran yet
    read.clear()
    run_register_job(app, settings, sid)
    assert read == {2: "door"}  # the register ran again on the corrected inventory
    assert client.get(f"/v1/scans/{sid}/exports/csv", headers=auth).status_code == 200


def test_deleting_the_scan_deletes_its_edits(inv, auth):
    from sqlalchemy import func, select

    from splatscan.infra.db import AssetEdit

    client, app, sid, _ = inv
    assert client.patch(f"/v1/scans/{sid}/assets/1", json={"label": "window"}, headers=auth).status_code == 200
    mirror = app.state.settings.work_dir / "api-corrections" / sid
    assert (mirror / "scan" / "gaussians.ply").is_file()
    assert client.delete(f"/v1/scans/{sid}", headers=auth).status_code == 204
    assert not mirror.exists()
    with app.state.sessions() as s:
        assert s.scalar(select(func.count()).select_from(AssetEdit).where(AssetEdit.scan_id == sid)) == 0


def test_a_real_codebook_rerun_keeps_the_corrections(api, auth, settings, tmp_path):
    """The codebook stage itself, twice, the second time with other parameters, through the worker and
    the inventory publisher: the edits made on the first job's assets are on the second job's, or
    listed as its conflicts; none is lost."""
    from fixtures import import_fabricated

    from services.api.inprocess import InProcessEnqueuer
    from splatscan.infra.worker import WorkerContext
    from tests.timing import scaled

    client, app = api
    sid = import_fabricated(client, auth, tmp_path / "scan")
    runner = InProcessEnqueuer(WorkerContext(app.state.sessions, app.state.storage, settings.work_dir), backoff_s=0.01)
    app.state.enqueuer = runner

    def codebook(params):
        job = client.post(f"/v1/scans/{sid}/jobs", json={"from_stage": "codebook", "to_stage": "codebook",
                                                          "params": params}, headers=auth).json()
        runner.join(scaled(120))
        job = client.get(f"/v1/jobs/{job['id']}", headers=auth).json()
        assert job["status"] == "succeeded", job
        return job["id"]

    first = codebook({})
    assets = _listed(client, auth, sid)
    assert len(assets) >= 2, assets
    ids = sorted(assets)
    relabel = next(i for i in ids if assets[i]["label"] != "window")
    client.patch(f"/v1/scans/{sid}/assets/{relabel}", json={"label": "window"}, headers=auth).raise_for_status()
    deleted = {"deleted": True, "attributes": {"tag": "X-1"}}
    client.patch(f"/v1/scans/{sid}/assets/{ids[-1]}", json=deleted, headers=auth).raise_for_status()
    n_edits = client.get(f"/v1/scans/{sid}/edits", headers=auth).json()["total"]
    second = codebook({"codebook": {"tau_overlap": 0.25}})
    assert second != first
    after = _listed(client, auth, sid, include_deleted="true")
    conflicts = client.get(f"/v1/scans/{sid}/edits/conflicts", headers=auth).json()
    assert conflicts["job_id"] == second
    kept = {e for e in ("relabel", "delete", "attributes")}
    applied = set()
    if any(a["label"] == "window" and a["edited"] for a in after.values()):
        applied.add("relabel")
    if any(a["deleted"] for a in after.values()):
        applied.add("delete")
    if any(a["attributes"].get("tag") == "X-1" for a in after.values()):
        applied.add("attributes")
    listed = {c["edit"]["kind"] for c in conflicts["items"]}
    assert applied | listed == kept and n_edits == 3, (applied, conflicts)  # each edit kept or a conflict
    assert client.get(f"/v1/scans/{sid}", headers=auth).json()["edit_conflicts"] == len(conflicts["items"])


def test_a_rescan_is_compared_with_the_corrected_baseline(api, auth, settings, tmp_path, monkeypatch):
    """The comparison stage (the worker's path; the comparison itself replaced by one that keeps
    what it read) gets the baseline as its inspectors corrected it: their labels, deletions and
    added assets."""
    import splatscan.compare.run as run
    from splatscan import inventory
    from splatscan.infra.worker import WorkerContext, process_stage

    client, app = api
    base, _ = import_with_inventory(client, app, auth, tmp_path / "base")
    sid, _ = import_with_inventory(client, app, auth, tmp_path / "new")
    client.patch(f"/v1/scans/{base}/assets/2", json={"label": "door"}, headers=auth).raise_for_status()
    client.patch(f"/v1/scans/{base}/assets/3", json={"deleted": True}, headers=auth).raise_for_status()
    added = client.post(f"/v1/scans/{base}/assets", json={"label": "window", "view": "v01", "box": [58, 40, 12, 14]},
                        headers=auth)
    assert added.status_code == 201, added.text
    read = {}

    def stage(scan_root, out_root, params, progress):
        read.update({a.object_id: a.label for a in inventory.read_inventory(params.base_result)})
        out = run.comparison_dir(out_root, params.comparison_id)
        out.mkdir(parents=True, exist_ok=True)
        doc = {"format": run.CHANGES_FORMAT, "base": {"scan": params.base_scan, "name": "b", "result": "r"},
               "new": {"scan": str(scan_root), "name": "n", "result": str(out_root)},
               "transform": {"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 0], "s": 1.0, "fitness": 1.0},
               "classes": {"compared": ["door"], "base_only": [], "new_only": []},
               "summary": {"unchanged": 0, "moved": 0, "removed": 0, "added": 0, "relabelled": 0}, "changes": []}
        (out / run.CHANGES_FILE).write_text(json.dumps(doc))
        return {"summary": doc["summary"]}

    monkeypatch.setattr(run, "run_comparison_stage", stage)
    r = client.post(f"/v1/scans/{sid}/comparisons", json={"baseline_scan_id": base}, headers=auth)
    assert r.status_code == 202, r.text
    ctx = WorkerContext(app.state.sessions, app.state.storage, settings.work_dir)
    assert process_stage(ctx, r.json()["job_id"], "compare") is None
    assert read == {1: "door", 2: "door", added.json()["id"]: "window"}


def test_two_inspectors_with_the_same_etag_one_wins(inv, auth):
    """Two PATCHes sent at once with the same If-Match: the scan's edits are made one at a time, so
    exactly one applies and the other answers 412 (no lost update)."""
    import threading

    client, _, sid, _ = inv
    etag = _asset(client, auth, sid, 2).headers["ETag"]
    codes, start = [], threading.Barrier(2)

    def send(label):
        start.wait()
        codes.append(client.patch(f"/v1/scans/{sid}/assets/2", json={"label": label},
                                  headers={**auth, "If-Match": etag}).status_code)

    threads = [threading.Thread(target=send, args=(label,)) for label in ("door", "fire extinguisher")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(codes) == [200, 412]
    assert client.get(f"/v1/scans/{sid}/edits", headers=auth).json()["total"] == 1


def test_edits_the_library_cannot_apply_to_a_new_job_are_all_listed(inv, auth, tmp_path, monkeypatch):
    import splatscan.corrections as corrections
    from splatscan.errors import InputError
    from splatscan.infra import edits

    client, app, sid, _ = inv
    client.patch(f"/v1/scans/{sid}/assets/1", json={"label": "window", "attributes": {"tag": "D-1"}}, headers=auth)
    out = _rerun_result(tmp_path)

    def refuse(base, edits):
        raise InputError("object_gaussians.npz: rows past the splat's end")

    monkeypatch.setattr(corrections, "apply_edits", refuse)
    with app.state.sessions.begin() as s:
        job_id = publish_codebook_result(s, app.state.storage, sid, out)
        assert edits.correct_job(s, sid, job_id, out) == 0
    app.state.inventory_cache.drop_scan(sid)
    conflicts = client.get(f"/v1/scans/{sid}/edits/conflicts", headers=auth).json()["items"]
    assert [c["edit"]["kind"] for c in conflicts] == ["relabel", "attributes"]
    assert all(c["reason"] == "invalid" and "rows past" in c["detail"] for c in conflicts)
    assert client.get(f"/v1/scans/{sid}", headers=auth).json()["edit_conflicts"] == 2
    assert {a["label"] for a in _listed(client, auth, sid).values()} == {"door", "window"}  # as the codebook found


def test_split_by_a_mask_of_the_view(inv, auth):
    import numpy as np

    from splatscan.scene import encode_rle

    client, _, sid, _ = inv
    mask = np.zeros((fabricate.H, fabricate.W), bool)
    mask[21:36, 36:46] = True  # the door's upper half in view v01
    body = {"view": "v01", "mask": encode_rle(mask)}
    r = client.post(f"/v1/scans/{sid}/assets/1/split", json=body, headers=auth)
    assert r.status_code == 201, r.text
    assert 0 < r.json()["n_gaussians"] < 40 and r.json()["origin"] == "split"
    both = client.post(f"/v1/scans/{sid}/assets/1/split", json={**body, "box": [1, 1, 4, 4]}, headers=auth)
    assert both.status_code == 422, both.text


def test_add_by_a_mask_of_the_view(inv, auth):
    import numpy as np

    from splatscan.scene import encode_rle

    client, _, sid, _ = inv
    mask = np.zeros((fabricate.H, fabricate.W), bool)
    mask[40:54, 58:70] = True  # the same region as the box of the add above: the background
    r = client.post(f"/v1/scans/{sid}/assets", json={"label": "window", "view": "v01", "mask": encode_rle(mask)},
                    headers=auth)
    assert r.status_code == 201, r.text
    added = schemas.AssetDetail.model_validate(r.json())
    assert added.origin == "added" and added.label == "window" and added.box.min[2] >= 5.5
    edit = client.get(f"/v1/scans/{sid}/edits?kind=add", headers=auth).json()["items"][0]
    assert edit["payload"]["box"] == [58, 40, 12, 14]  # the mask's bounds
    neither = client.post(f"/v1/scans/{sid}/assets", json={"label": "window", "view": "v01"}, headers=auth)
    assert neither.status_code == 422 and "box or mask" in neither.text


def test_an_edit_drops_what_the_process_held_of_the_inventory(inv, auth):
    """A process that trusts its held inventory (it listens to the broker) serves the edit at
    once: the edit drops the scan's pages and held inventory and changes the token they are keyed by."""
    client, app, sid, _ = inv
    app.state.inventory_cache.listening = True
    try:
        first = client.get(f"/v1/scans/{sid}/assets", headers=auth)
        assert _asset(client, auth, sid, 2).json()["label"] == "window"
        assert client.patch(f"/v1/scans/{sid}/assets/2", json={"label": "door"}, headers=auth).status_code == 200
        again = client.get(f"/v1/scans/{sid}/assets", headers={**auth, "If-None-Match": first.headers["ETag"]})
        assert again.status_code == 200 and {a["id"]: a["label"] for a in again.json()["items"]}[2] == "door"
        assert _asset(client, auth, sid, 2).json()["label"] == "door"
    finally:
        app.state.inventory_cache.listening = False


def test_odd_requests_get_problems_never_a_500(inv, auth):
    client, _, sid, _ = inv
    u = f"/v1/scans/{sid}"
    cases = [
        ("post", f"{u}/assets", {"label": "door", "view": "v01", "box": [500, 500, 10, 10]}),  # outside the view
        ("post", f"{u}/assets", {"label": "door", "view": "v01", "box": [10, 10, 0, 5]}),
        ("post", f"{u}/assets", {"label": "door", "view": "v01", "box": [1e308, 1e308, 1e308, 1e308]}),
        ("post", f"{u}/assets", {"label": "door", "view": "../v01", "box": [1, 1, 5, 5]}),
        ("post", f"{u}/assets", {"label": "lamp", "view": "v01", "box": [1, 1, 5, 5]}),
        ("post", f"{u}/assets/1/split", {"view": "v01", "box": [0, 0, 2, 2]}),  # none of the asset
        ("post", f"{u}/assets/1/split", {"view": "v01", "box": [0, 0, 96, 72]}),  # all of it
        ("post", f"{u}/assets/1/split", {"view": "v01", "mask": {"size": [3, 3], "counts": "xx"}}),
        ("post", f"{u}/assets/1/split", {"view": "nope", "box": [1, 1, 5, 5]}),
        ("post", f"{u}/assets/99/split", {"view": "v01", "box": [1, 1, 5, 5]}),
        ("post", f"{u}/assets/merge", {"asset_ids": [1, 1]}),
        ("post", f"{u}/assets/merge", {"asset_ids": [1]}),
        ("post", f"{u}/assets/merge", {"asset_ids": [1, 2**40]}),
        ("post", f"{u}/assets/merge", {"asset_ids": [0, -1]}),
        ("patch", f"{u}/assets/1", {"box": {"bbox_min": [-1e308, 0, 0], "bbox_max": [1e308, 1, 1]}}),
        ("patch", f"{u}/assets/1", {"box": {"center": [1e300, 1e300, 1e300]}}),
        ("patch", f"{u}/assets/1", {"attributes": {"tag": {"nested": 1}}}),
        ("patch", f"{u}/assets/1", {"attributes": {"": "x"}}),
        ("patch", f"{u}/assets/1", {}),
        ("patch", f"{u}/assets/1", {"comment": "only a comment"}),
        ("post", f"{u}/edits/not-an-edit/revert", None),
    ]
    for method, url, body in cases:
        r = client.request(method, url, json=body, headers=auth)
        assert r.status_code < 500, (method, url, body, r.status_code, r.text)
        if r.status_code >= 400:
            assert r.headers["content-type"].startswith("application/problem+json"), (url, body, r.text)


def test_a_stage_after_an_edit_reads_the_corrected_register(inv, auth, settings, tmp_path, monkeypatch):
    """What the worker gives the checks, comparison and design check stages when the register
    predates the latest edit: the corrected result with the register corrected too."""
    from test_register_api import fabricated_register, run_register_job, write_register

    import splatscan.register.run as run
    from splatscan.infra import layout
    from splatscan.infra.edits import corrected_results
    from splatscan.infra.storage import get_tree
    from splatscan.register.model import read_register

    client, app, sid, job_id = inv
    monkeypatch.setattr(run, "run_register", lambda scan_root, out_root, params, progress: (
        write_register(out_root, fabricated_register()), {})[1])
    run_register_job(app, settings, sid)  # a register of the inventory as the codebook found it
    client.patch(f"/v1/scans/{sid}/assets/1", json={"label": "window"}, headers=auth).raise_for_status()
    client.patch(f"/v1/scans/{sid}/assets/3", json={"deleted": True}, headers=auth).raise_for_status()
    result = tmp_path / "local" / job_id
    get_tree(app.state.storage, layout.result_prefix(sid, job_id), result)
    corrected = corrected_results(app.state.sessions, sid, job_id, None, result)
    assert corrected != result
    assert {a.id: a.label for a in read_register(corrected).assets} == {1: "window", 2: "window"}
    assert {a.id for a in read_register(result).assets} == {1, 2, 3}  # the result's own file untouched
