import hashlib
import io
import tarfile

import fabricate
import pytest
from archives import tar_gz


def test_create_scan_validates_classes(api, auth):
    client, _ = api
    ok = client.post("/v1/scans", json={"name": "lobby", "classes": ["door", "exit sign"]}, headers=auth)
    assert ok.status_code == 201 and ok.json()["classes"] == ["door", "exit sign"]
    for bad in ([], ["door", "door"], ["x" * 65], [" door"], [""]):
        r = client.post("/v1/scans", json={"name": "x", "classes": bad}, headers=auth)
        assert r.status_code == 422, bad
    assert "appears twice" in str(client.post("/v1/scans", json={"name": "x", "classes": ["a", "a"]},
                                              headers=auth).json())


def test_openapi_is_versioned(api):
    client, _ = api
    paths = client.get("/openapi.json").json()["paths"]
    assert "/v1/scans/{scan_id}/assets" in paths and all(p.startswith(("/v1/", "/health")) for p in paths)


@pytest.fixture
def scan_id(api, auth):
    client, _ = api
    return client.post("/v1/scans", json={"name": "s", "classes": fabricate.CLASSES}, headers=auth).json()["id"]


def _tiny_video(path) -> bytes:
    import numpy as np

    from splatscan.capture.synthetic_video import write_video

    rng = np.random.default_rng(0)
    write_video([rng.integers(0, 255, (64, 128, 3), dtype=np.uint8) for _ in range(24)], path, fps=3.0)
    return path.read_bytes()


def test_streamed_video_upload_with_checksum_and_limit(api, auth, scan_id, settings):
    client, app = api
    body = _tiny_video(settings.work_dir.parent / "v.mp4")  # the API probes uploads: a real 2:1 video
    sha = hashlib.sha256(body).hexdigest()

    def chunks():  # a chunked body: the server sees it piece by piece
        for i in range(0, len(body), 65536):
            yield body[i:i + 65536]

    r = client.put(f"/v1/scans/{scan_id}/video?filename=site.MP4", content=chunks(),
                   headers={**auth, "X-Content-SHA256": sha})
    assert r.status_code == 200, r.text
    assert r.json() == {"key": f"scans/{scan_id}/source/video.mp4", "bytes": len(body), "sha256": sha, "verified": True}
    with app.state.storage.open(r.json()["key"]) as f:
        assert hashlib.sha256(f.read()).hexdigest() == sha
    scan = client.get(f"/v1/scans/{scan_id}", headers=auth).json()
    assert scan["video_sha256"] == sha and scan["video_bytes"] == len(body)

    bad = client.put(f"/v1/scans/{scan_id}/video", content=body, headers={**auth, "X-Content-SHA256": "0" * 64})
    assert bad.status_code == 422 and "checksum mismatch" in bad.json()["detail"]
    big = client.put(f"/v1/scans/{scan_id}/video", content=iter([b"x" * (1 << 20)] * 5), headers=auth)
    assert big.status_code == 413
    assert client.put(f"/v1/scans/{scan_id}/video?filename=a.txt", content=b"x", headers=auth).status_code == 422
    assert list((settings.work_dir / "uploads").iterdir()) == []  # temporary files removed
    assert client.post(f"/v1/scans/{scan_id}/video/upload-url", headers=auth).status_code == 501


def test_presigned_upload_through_s3(settings, sessions, s3_settings, auth):
    from fastapi.testclient import TestClient
    from fixtures import RecordingEnqueuer

    from services.api.app import create_app

    app = create_app(settings.model_copy(update={"storage": s3_settings}), enqueuer=RecordingEnqueuer(),
                     sessions=sessions)
    client = TestClient(app)
    sid = client.post("/v1/scans", json={"name": "p", "classes": ["door"]}, headers=auth).json()["id"]
    up = client.post(f"/v1/scans/{sid}/video/upload-url?filename=v.mp4", headers=auth).json()
    assert up["method"] == "POST" and up["fields"]["key"] == up["key"] and up["max_bytes"] == settings.max_upload_bytes
    import httpx

    r = httpx.post(up["url"], data=up["fields"], files={"file": ("v.mp4", b"0123456789", "video/mp4")})
    assert r.status_code in (200, 201, 204), r.text
    sha = hashlib.sha256(b"0123456789").hexdigest()
    # the request does not read the object (minutes for a real video): the checksum is kept
    # for the ingestion stage to check (tests/reliability/test_state_machine.py)
    done = client.post(f"/v1/scans/{sid}/video/complete?filename=v.mp4", json={"sha256": sha}, headers=auth)
    assert done.status_code == 200 and done.json() == {"key": up["key"], "bytes": 10, "sha256": sha, "verified": False}
    # an object over the upload limit is refused and deleted (a pre-signed PUT cannot cap it)
    small = app.state.settings.model_copy(update={"max_upload_bytes": 5})
    app.state.settings = small
    r = client.post(f"/v1/scans/{sid}/video/complete?filename=v.mp4", json={}, headers=auth)
    assert r.status_code == 413 and app.state.storage.stat(up["key"]) is None


def test_import_reconstruction_and_ground_truth(api, auth, scan_id, tmp_path):
    client, app = api
    scan = fabricate.make_scan(tmp_path / "scan")
    r = client.put(f"/v1/scans/{scan_id}/reconstruction", content=tar_gz(scan.root), headers=auth)
    assert r.status_code == 200, r.text
    assert r.json() == {"views": 4, "gaussians": 180, "masks": 12, "has_gt": False}
    from splatscan.infra import scanstore

    files = scanstore.read_manifest(app.state.storage, scan_id)
    assert {"gaussians.ply", "masks/v00.json", "sparse/0/cameras.bin"} <= set(files)
    stored = {o.key for o in app.state.storage.list(f"scans/{scan_id}/files")}
    assert stored == set(files.values())  # the manifest names exactly what is stored
    info = client.get(f"/v1/scans/{scan_id}", headers=auth).json()
    assert info["has_reconstruction"] and info["has_masks"] and not info["has_gt"]

    gt = tmp_path / "gt"
    gt.mkdir()
    (gt / "objects.json").write_text('[{"id": 1, "label": "door"}]')
    (gt / "test_views.txt").write_text("v00\nv01\n")
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as t:
        t.add(gt, arcname="gt")
    r = client.put(f"/v1/scans/{scan_id}/ground-truth", content=buf.getvalue(), headers=auth)
    assert r.status_code == 200, r.text
    assert client.get(f"/v1/scans/{scan_id}", headers=auth).json()["has_gt"]
    (gt / "test_views.txt").write_text("nope\n")
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as t:
        t.add(gt, arcname="gt")
    r = client.put(f"/v1/scans/{scan_id}/ground-truth", content=buf.getvalue(), headers=auth)
    assert r.status_code == 422 and "test_views.txt" in r.json()["detail"]
    assert "gt/objects.json" in scanstore.read_manifest(app.state.storage, scan_id)  # the refused one changed nothing


def test_reimport_replaces_the_files_and_leaves_no_old_objects(api, auth, scan_id, tmp_path):
    """A second import is the scan's new set: files only the first had are gone from the
    manifest and from the store (before: they stayed, and workers fetched them)."""
    import shutil

    from splatscan.infra import scanstore

    client, app = api
    first = fabricate.make_scan(tmp_path / "a")
    reply = client.put(f"/v1/scans/{scan_id}/reconstruction", content=tar_gz(first.root), headers=auth)
    assert reply.status_code == 200
    second = fabricate.make_scan(tmp_path / "b")
    shutil.rmtree(second.root / "masks")
    reply = client.put(f"/v1/scans/{scan_id}/reconstruction", content=tar_gz(second.root), headers=auth)
    assert reply.status_code == 200
    files = scanstore.read_manifest(app.state.storage, scan_id)
    assert not [k for k in files if k.startswith("masks/")]
    stored = {o.key for o in app.state.storage.list(f"scans/{scan_id}")}
    assert stored == set(files.values()) | {f"scans/{scan_id}/manifest.json"}, stored - set(files.values())
    assert client.get(f"/v1/scans/{scan_id}", headers=auth).json()["has_masks"] is False


def test_import_rejects_bad_archives(api, auth, scan_id, tmp_path):
    client, _ = api
    assert client.put(f"/v1/scans/{scan_id}/reconstruction", content=b"not an archive",
                      headers=auth).status_code == 422
    scan = fabricate.make_scan(tmp_path / "scan")
    (scan.root / "gaussians.ply").write_bytes(b"ply\nbroken")
    r = client.put(f"/v1/scans/{scan_id}/reconstruction", content=tar_gz(scan.root), headers=auth)
    assert r.status_code == 422 and "gaussians.ply" in r.json()["detail"]
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as t:
        ti = tarfile.TarInfo("../evil")
        ti.size = 1
        t.addfile(ti, io.BytesIO(b"x"))
    r = client.put(f"/v1/scans/{scan_id}/reconstruction", content=buf.getvalue(), headers=auth)
    assert r.status_code == 422 and "safe path" in r.json()["detail"]


def test_delete_scan_removes_its_objects_and_rows_and_is_refused_while_a_job_runs(api, auth, scan_id, tmp_path):
    from sqlalchemy import select

    from splatscan.infra.db import Job, StageRun

    client, app = api
    other = client.post("/v1/scans", json={"name": "keep", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    for sid in (scan_id, other):
        scan = fabricate.make_scan(tmp_path / sid)
        assert client.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root), headers=auth).status_code == 200
    job = client.post(f"/v1/scans/{scan_id}/jobs", json={}, headers=auth).json()
    r = client.delete(f"/v1/scans/{scan_id}", headers=auth)
    assert r.status_code == 409 and job["id"] in r.json()["detail"]
    assert client.post(f"/v1/jobs/{job['id']}/cancel", headers=auth).status_code == 200
    assert client.delete(f"/v1/scans/{scan_id}", headers=auth).status_code == 204
    assert client.get(f"/v1/scans/{scan_id}", headers=auth).status_code == 404
    assert list(app.state.storage.list(f"scans/{scan_id}")) == []
    with app.state.sessions() as s:
        assert s.scalars(select(Job).where(Job.scan_id == scan_id)).all() == []
        assert s.scalars(select(StageRun).where(StageRun.job_id == job["id"])).all() == []
    assert list(app.state.storage.list(f"scans/{other}"))  # another scan untouched
    assert client.delete(f"/v1/scans/{scan_id}", headers=auth).status_code == 404
