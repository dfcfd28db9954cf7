"""The web app's routes: `/` and its static files (no data in them, nothing shadowed), and the
read-only helpers under /v1 (overview, camera path, points, Gaussians, view images) with the
same key and ownership checks as the rest of the API."""

import pytest
from scenes import checks_and_change, large_scan, small_scan


@pytest.fixture
def small(api, settings, auth, tmp_path):
    client, app = api
    return small_scan(client, app, settings, auth, tmp_path)


def test_index_and_static_files_hold_no_data_and_shadow_nothing(api):
    client, _ = api
    r = client.get("/")
    assert r.status_code == 200 and "text/html" in r.headers["content-type"]
    assert 'src="/web/app.js"' in r.text and "default-src 'self'" in r.headers["content-security-policy"]
    for path in ("/web/app.js", "/web/view3d.js", "/web/style.css", "/web/vendor/gsplat/gsplat-1.2.9.es.js",
                 "/web/vendor/gsplat/LICENSE"):
        assert client.get(path).status_code == 200, path
    assert client.get("/health").json() == {"status": "ok"}
    assert client.get("/docs").status_code == 200 and client.get("/openapi.json").status_code == 200
    assert client.get("/v1/scans").status_code == 401  # the API still answers (and still wants a key)
    assert client.get("/web/../app.py").status_code == 404
    # a browser on /health or /docs asks for /favicon.ico: no 404 in its console (a flaky console check)
    assert client.get("/favicon.ico").status_code == 204
    for path in ("/web/app.js", "/web/view3d.js", "/"):  # offline: nothing from another host
        body = client.get(path).text
        assert "http://" not in body and "https://" not in body, path


def test_overview_camera_path_points_and_images(api, auth, small):
    client, _ = api
    sid, cb = small
    ov = client.get(f"/v1/scans/{sid}/overview", headers=auth).json()
    assert ov["job_id"] == cb and ov["register"] and ov["frame"] == {"kind": "building"}
    assert [a["id"] for a in ov["assets"]] == [1, 2, 3]
    assert {a["id"]: a["room"] for a in ov["assets"]} == {1: "L0-R01", 2: "L0-R02", 3: None}
    assert ov["by_label"] == {"door": 1, "window": 1, "fire extinguisher": 1}
    assert ov["has_checks"] is False and client.get(f"/v1/scans/{sid}/checks", headers=auth).status_code == 409
    assert ov["by_room"] == {"L0-R01": 1, "L0-R02": 1} and ov["unassigned"] == 1
    assert [r["id"] for r in ov["rooms"]] == ["L0-R01", "L0-R02"] and ov["storeys"][0]["id"] == "L0"
    assert ov["assets"][0]["plan"] == pytest.approx([-0.7, 0.0])
    path = client.get(f"/v1/scans/{sid}/camera-path", headers=auth).json()
    assert path["views"] == ["v00", "v01", "v02", "v03"] and len(path["plan"]) == 4
    assert path["world"][0] == pytest.approx([-0.6, 0.0, 0.0])
    pts = client.get(f"/v1/scans/{sid}/points", params={"limit": 100}, headers=auth).json()
    assert pts["total"] == 180 and pts["count"] == 100 and len(pts["positions"]) == 300 and len(pts["colors"]) == 300
    ply = client.get(f"/v1/scans/{sid}/gaussians.ply", headers=auth)
    assert ply.status_code == 200 and ply.content.startswith(b"ply\n")
    img = client.get(f"/v1/scans/{sid}/views/v00/image", headers=auth)
    assert img.status_code == 200 and img.headers["content-type"] == "image/png"
    assert client.get(f"/v1/scans/{sid}/views/nope/image", headers=auth).status_code == 404


def test_helpers_check_the_key_and_the_owner(api, sessions, auth, small):
    from fixtures import new_key

    client, _ = api
    sid, _ = small
    other = new_key(sessions, "someone-else")
    for path in ("overview", "camera-path", "points", "gaussians.ply", "views/v00/image"):
        assert client.get(f"/v1/scans/{sid}/{path}").status_code == 401, path
        assert client.get(f"/v1/scans/{sid}/{path}", headers=other).status_code == 404, path


def test_overview_before_a_register_and_before_an_inventory(api, auth, tmp_path):
    from fixtures import import_fabricated

    client, _ = api
    sid = import_fabricated(client, auth, tmp_path / "scan")
    ov = client.get(f"/v1/scans/{sid}/overview", headers=auth).json()
    assert ov["job_id"] is None and ov["assets"] == [] and not ov["register"] and ov["has_checks"] is False
    empty = client.post("/v1/scans", json={"name": "empty", "classes": ["door"]}, headers=auth).json()["id"]
    assert client.get(f"/v1/scans/{empty}/camera-path", headers=auth).status_code == 404
    assert client.get(f"/v1/scans/{empty}/points", headers=auth).status_code == 404


def test_overview_of_1000_assets(api, auth):
    client, app = api
    sid, cb = large_scan(client, app, auth)
    ov = client.get(f"/v1/scans/{sid}/overview", headers=auth).json()
    assert len(ov["assets"]) == 1000 and sum(ov["by_label"].values()) == 1000 and len(ov["rooms"]) == 8
    assert sum(ov["by_room"].values()) + ov["unassigned"] == 1000


def test_overview_says_when_the_result_has_checks(api, auth, small):
    """``has_checks`` follows GET …/checks (200 exactly when true); the asset detail carries the
    fabricated comparison's change."""
    client, app = api
    sid, cb = small
    base = client.post("/v1/scans", json={"name": "baseline", "classes": ["door"]}, headers=auth).json()["id"]
    checks_and_change(app, sid, cb, base)
    ov = client.get(f"/v1/scans/{sid}/overview", headers=auth).json()
    assert ov["has_checks"] is True
    r = client.get(f"/v1/scans/{sid}/checks", headers=auth)
    assert r.status_code == 200 and r.json()["job_id"] == cb
    assert client.get(f"/v1/scans/{sid}/overview", params={"job": cb}, headers=auth).json()["has_checks"] is True
    detail = client.get(f"/v1/scans/{sid}/assets/3", headers=auth).json()
    assert (detail["change"], detail["baseline_asset_id"]) == ("moved", 12)
    assert client.get(f"/v1/scans/{sid}/assets/1", headers=auth).json()["change"] is None


def test_sightings_in_pages_of_crops(api, sessions, auth, tmp_path):
    """GET …/assets/{oid}/sightings: every sighting, a page at a time, each a JPEG crop of its view
    around the box with the box in the crop's pixels; 404 for no such asset or another org."""
    import base64
    import io

    from fixtures import new_key
    from PIL import Image
    from scenes import N_SIGHTINGS, day_scan

    client, app = api
    sid, cb = day_scan(client, app, auth, tmp_path)
    seen = []
    offset = 0
    while offset is not None:
        page = client.get(f"/v1/scans/{sid}/assets/1/sightings", params={"offset": offset, "limit": 12},
                          headers=auth).json()
        assert page["total"] == N_SIGHTINGS and page["job_id"] == cb and len(page["items"]) <= 12
        seen += page["items"]
        offset = page["next_offset"]
    assert [it["index"] for it in seen] == list(range(N_SIGHTINGS))
    first = seen[0]
    assert first["bbox"] == [20.0, 12.0, 30.0, 40.0] and first["source"] == "mask"
    assert first["image"].startswith("data:image/jpeg;base64,")
    crop = Image.open(io.BytesIO(base64.b64decode(first["image"].split(",", 1)[1])))
    assert crop.size == (first["width"], first["height"])
    # the box grown by half its larger side, kept inside the 96 x 72 view: x 0..70, y 0..72
    assert crop.size == (70, 72) and first["box"] == [20.0, 12.0, 30.0, 40.0]
    small = client.get(f"/v1/scans/{sid}/assets/1/sightings", params={"limit": 1, "size": 64}, headers=auth).json()
    assert max(small["items"][0]["width"], small["items"][0]["height"]) == 64
    assert client.get(f"/v1/scans/{sid}/assets/99/sightings", headers=auth).status_code == 404
    assert client.get(f"/v1/scans/{sid}/assets/1/sightings").status_code == 401
    assert client.get(f"/v1/scans/{sid}/assets/1/sightings", headers=new_key(sessions, "other-org")).status_code == 404


def test_capabilities_job_params_and_job_options(api, auth, tmp_path):
    """What the job dialog reads: detectors (no weights configured here), every stage's
    parameters with defaults and help (server settings not submittable), where a job on a scan
    imported with masks can start."""
    from fixtures import import_fabricated

    client, _ = api
    caps = client.get("/v1/capabilities", headers=auth).json()
    det = {d["name"]: d for d in caps["detectors"]}
    assert det["owlv2-sam"]["available"] is False and "SPLATSCAN_DETECTION__OWLV2" in det["owlv2-sam"]["why"]
    assert det["simulated"]["available"] is True
    assert caps["workers"]["known"] is False and caps["workers"]["gpu"] is None  # stages run in-process here
    listed = client.get("/v1/job-params", headers=auth).json()["stages"]
    stages = {s["name"]: {p["name"]: p for p in s["params"]} for s in listed}
    assert stages["codebook"]["seed"] == {"name": "seed", "type": "int", "default": 0,
                                          "help": stages["codebook"]["seed"]["help"], "submittable": True}
    assert stages["reconstruction"]["matcher"]["help"] == "sequential | exhaustive"
    assert stages["codebook"]["preset"]["type"] == "choice" and "paper" in stages["codebook"]["preset"]["choices"]
    assert stages["detection"]["owlv2"]["submittable"] is False and stages["evaluation"] == {}
    sid = import_fabricated(client, auth, tmp_path / "scan")
    opts = client.get(f"/v1/scans/{sid}/job-options", headers=auth).json()
    assert opts["default"][0] == "codebook" and opts["holds"]["masks"] and not opts["holds"]["video"]
    starts = {s["stage"]: s for s in opts["starts"]}
    assert not starts["ingestion"]["possible"] and "video" in starts["ingestion"]["why"]
    assert starts["detection"]["possible"] and starts["detection"]["runs"][:2] == ["detection", "codebook"]
    for path in ("/v1/capabilities", "/v1/job-params", f"/v1/scans/{sid}/job-options"):
        assert client.get(path).status_code == 401, path
