"""Resumable multipart video uploads (POST/GET /v1/scans/{id}/video/uploads, `splatscan upload`)
against moto's S3 and the local folder store: a client interrupted at about 60 % resumes with
the same command and sends only what the store lacks; the stored video is byte-identical."""

from __future__ import annotations

import base64
import hashlib
import os
import re
import time
import uuid

import pytest
from fixtures import RecordingEnqueuer, free_port, new_key, served

MiB = 1024 * 1024
SIZE, PART = 64 * MiB, 8 * MiB


def site_video(path, size: int, seed: int = 0):
    """A real (tiny) 2:1 video grown to ``size`` bytes with an MP4 free box of random bytes:
    the completion's probe decodes it, and parts swapped on the way change its SHA-256."""
    import numpy as np

    from splatscan.capture.synthetic_video import pad_mp4, write_video

    rng = np.random.default_rng(seed)
    write_video([rng.integers(0, 255, (64, 128, 3), dtype=np.uint8) for _ in range(6)], path, fps=3.0)
    return pad_mp4(path, size, seed=seed)


class Interrupted(Exception):
    """What the progress hook raises to cut the first run off, as a dropped link would."""


@pytest.fixture(params=["local", "s3"])
def live_api(request, settings, sessions):
    """The API on a real loopback port (part URLs must be reachable over HTTP), on either store."""
    from services.api.app import create_app

    update = {"max_upload_bytes": 1024 * MiB}
    if request.param == "s3":
        update["storage"] = request.getfixturevalue("s3_settings")
    app = create_app(settings.model_copy(update=update), enqueuer=RecordingEnqueuer(), sessions=sessions)
    with served(app) as base:
        yield app, base


def _object_sha256(storage, key: str) -> str:
    digest = hashlib.sha256()
    with storage.open(key) as f:
        while chunk := f.read(MiB):
            digest.update(chunk)
    return digest.hexdigest()


def test_interrupted_upload_resumes_with_the_same_command(live_api, sessions, tmp_path):
    import httpx
    from typer.testing import CliRunner

    from splatscan.cli import _load_commands
    from splatscan.cli.app import app as cli
    from splatscan.cli.upload import upload_video

    _load_commands()

    app, url = live_api
    auth = new_key(sessions, f"org-{uuid.uuid4().hex[:6]}")
    token = auth["Authorization"].split()[1]
    sid = httpx.post(f"{url}/v1/scans", json={"name": "site", "classes": ["door"]}, headers=auth).json()["id"]
    video = site_video(tmp_path / "site.mp4", SIZE)
    sha = hashlib.sha256(video.read_bytes()).hexdigest()
    state_dir = tmp_path / "state"

    def cut_off(done: int, total: int) -> None:
        if done >= 0.6 * total:
            raise Interrupted

    with pytest.raises(Interrupted):
        upload_video(url, token, sid, video, parallel=2, part_size=PART, state_dir=state_dir, progress=cut_off)
    assert list(state_dir.iterdir()), "the first run keeps its upload id for the next"

    args = ["upload", str(video), "--server", url, "--key", token, "--scan", sid, "--parallel", "2",
            "--part-size-mib", str(PART // MiB), "--state-dir", str(state_dir)]
    out = CliRunner().invoke(cli, args)
    assert out.exit_code == 0, out.output
    sent = int(re.search(r"sent (\d+) bytes", out.output).group(1))
    assert 0 < sent <= 0.45 * SIZE + PART, out.output
    key = re.search(r"uploaded (\S+):", out.output).group(1)
    assert key.startswith(f"scans/{sid}/source/video-") and key.endswith(".mp4")
    assert _object_sha256(app.state.storage, key) == sha
    scan = httpx.get(f"{url}/v1/scans/{sid}", headers=auth).json()
    assert scan["video_bytes"] == SIZE and scan["video_sha256"] == sha
    assert scan["video_verified"] is False  # a resumable upload's file is checked by the ingestion stage
    assert list(state_dir.iterdir()) == []  # finished: nothing left to resume
    assert not list(app.state.storage.list(f"uploads/{sid}"))  # no parts or record left behind

    # the documented exit codes: refused by the server 3, no such file 2, no server 1
    assert CliRunner().invoke(cli, [*args[:5], "ssk_wrong", *args[6:]]).exit_code == 3
    assert CliRunner().invoke(cli, ["upload", str(tmp_path / "none.mp4"), *args[2:]]).exit_code == 2
    dead = [args[0], args[1], "--server", f"http://127.0.0.1:{free_port()}", *args[4:]]
    assert CliRunner().invoke(cli, dead).exit_code == 1


@pytest.fixture
def small_api(settings, sessions):
    """The API in a TestClient on the local store, with room for a few 5 MiB parts."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    app = create_app(settings.model_copy(update={"max_upload_bytes": 16 * MiB}), enqueuer=RecordingEnqueuer(),
                     sessions=sessions)
    with TestClient(app) as client:
        yield client, app


def test_upload_protocol_limits_repeats_isolation_and_abort(small_api, sessions, auth, tmp_path):
    client, app = small_api
    sid = client.post("/v1/scans", json={"name": "p", "classes": ["door"]}, headers=auth).json()["id"]
    base = f"/v1/scans/{sid}/video/uploads"
    too_big = client.post(base, json={"filename": "v.mp4", "size": 17 * MiB}, headers=auth)
    assert too_big.status_code == 413 and too_big.headers["content-type"].startswith("application/problem+json")
    assert client.post(base, json={"filename": "v.txt", "size": MiB}, headers=auth).status_code == 422
    small_part = client.post(base, json={"filename": "v.mp4", "size": 12 * MiB, "part_size": MiB}, headers=auth)
    assert small_part.status_code == 422 and "part_size" in small_part.json()["detail"]

    body = site_video(tmp_path / "v.mp4", 11 * MiB).read_bytes()
    up = client.post(base, json={"filename": "v.mp4", "size": len(body), "part_size": 5 * MiB}, headers=auth)
    assert up.status_code == 201, up.text
    state = up.json()
    assert [(p["number"], p["size"], p["method"]) for p in state["parts"]] == [(1, 5 * MiB, "PUT"), (2, 5 * MiB, "PUT"),
                                                                              (3, MiB, "PUT")]
    uid, urls = state["upload_id"], {p["number"]: p["url"] for p in state["parts"]}
    # the part URLs carry their own signature: no API key, and a forged one is refused
    forged = re.sub("signature=[0-9a-f]+", "signature=" + "0" * 64, urls[1])
    assert client.put(forged, content=body[:5 * MiB]).status_code == 403
    assert client.put(urls[1], content=body[:4 * MiB]).status_code == 422  # a part of the wrong length
    damaged = client.put(urls[1], content=body[:5 * MiB], headers={"Content-MD5": base64.b64encode(
        hashlib.md5(b"other bytes").digest()).decode()})
    assert damaged.status_code == 422 and "Content-MD5" in damaged.json()["detail"]
    for _ in range(2):  # a part sent twice is harmless
        sent = client.put(urls[1], content=body[:5 * MiB])
        assert sent.status_code == 200 and sent.headers["etag"] == f'"{hashlib.md5(body[:5 * MiB]).hexdigest()}"'
    early = client.post(f"{base}/{uid}/complete", headers=auth)
    assert early.status_code == 409 and "2, 3" in early.json()["detail"]

    got = client.get(f"{base}/{uid}", headers=auth).json()
    assert [p["number"] for p in got["parts_done"]] == [1] and [p["number"] for p in got["parts"]] == [2, 3]
    assert got["parts_done"][0]["etag"] == hashlib.md5(body[:5 * MiB]).hexdigest()
    other = new_key(sessions, f"org-{uuid.uuid4().hex[:6]}")
    assert client.get(f"{base}/{uid}", headers=other).status_code == 404  # another organisation's scan
    for p in got["parts"]:
        start = (p["number"] - 1) * 5 * MiB
        assert client.put(p["url"], content=body[start:start + p["size"]]).status_code == 200
    done = client.post(f"{base}/{uid}/complete", headers=auth)
    assert done.status_code == 200 and done.json()["bytes"] == len(body), done.text
    with app.state.storage.open(done.json()["key"]) as f:
        assert f.read() == body
    assert client.get(f"{base}/{uid}", headers=auth).status_code == 404  # completed: gone

    second = client.post(base, json={"filename": "v.mp4", "size": 6 * MiB}, headers=auth).json()
    assert client.delete(f"{base}/{second['upload_id']}", headers=auth).status_code == 204
    assert client.get(f"{base}/{second['upload_id']}", headers=auth).status_code == 404
    assert not list(app.state.storage.list(f"uploads/{sid}"))


def test_expired_uploads_are_swept(small_api, auth):
    from splatscan.infra import multipart

    client, app = small_api
    sid = client.post("/v1/scans", json={"name": "p", "classes": ["door"]}, headers=auth).json()["id"]
    up = client.post(f"/v1/scans/{sid}/video/uploads", json={"filename": "v.mp4", "size": MiB}, headers=auth).json()
    assert client.put(up["parts"][0]["url"], content=os.urandom(MiB)).status_code == 200
    assert multipart.sweep_expired(app.state.storage, now=time.time()) == []
    later = time.time() + app.state.settings.upload_expiry_s + 1
    assert multipart.sweep_expired(app.state.storage, now=later) == [up["upload_id"]]
    assert not list(app.state.storage.list(f"uploads/{sid}"))
    # an upload left expired (of a scan deleted since, say) is aborted when any upload starts
    stale = multipart.create(app.state.storage, "gone-scan", "scans/gone-scan/source/video.mp4", "v.mp4", MiB, MiB,
                             None, expiry_s=-1)
    assert multipart.read_record(app.state.storage, "gone-scan", stale.upload_id) is not None
    client.post(f"/v1/scans/{sid}/video/uploads", json={"filename": "v.mp4", "size": MiB}, headers=auth)
    assert multipart.read_record(app.state.storage, "gone-scan", stale.upload_id) is None


def test_the_client_checks_each_part_against_the_stores_etag():
    import httpx

    from splatscan.cli.upload import _etag_matches

    md5 = base64.b64encode(hashlib.md5(b"part").digest()).decode()
    assert _etag_matches(httpx.Response(200, headers={"ETag": f'"{hashlib.md5(b"part").hexdigest()}"'}), md5)
    assert not _etag_matches(httpx.Response(200, headers={"ETag": f'"{hashlib.md5(b"other").hexdigest()}"'}), md5)
    assert _etag_matches(httpx.Response(200, headers={"ETag": '"abc-2"'}), md5)  # not an MD5: Content-MD5 decides


def _upload_all(client, auth: dict, sid: str, body: bytes, filename: str = "v.mp4"):
    """Every part of ``body`` sent through the protocol; returns (upload id, the completion's answer)."""
    base = f"/v1/scans/{sid}/video/uploads"
    state = client.post(base, json={"filename": filename, "size": len(body), "part_size": 5 * MiB}, headers=auth)
    assert state.status_code == 201, state.text
    state = state.json()
    for p in state["parts"]:
        start = (p["number"] - 1) * state["part_size"]
        assert client.put(p["url"], content=body[start:start + p["size"]]).status_code == 200
    return state["upload_id"], client.post(f"{base}/{state['upload_id']}/complete", headers=auth)


def test_a_completed_file_that_is_not_a_video_is_refused_and_deleted(small_api, auth, tmp_path):
    """The completion probes the assembled file with the ingestion stage's reader (ranges of
    the stored object): a non-video is refused with what to do, its bytes deleted, and the
    scan keeps the video it had."""
    client, app = small_api
    sid = client.post("/v1/scans", json={"name": "p", "classes": ["door"]}, headers=auth).json()["id"]
    good = site_video(tmp_path / "good.mp4", 6 * MiB).read_bytes()
    _, done = _upload_all(client, auth, sid, good)
    assert done.status_code == 200, done.text
    kept = done.json()["key"]

    _, refused = _upload_all(client, auth, sid, os.urandom(7 * MiB), filename="notes.mp4")
    assert refused.status_code == 422, refused.text
    detail = refused.json()["detail"]
    assert "video 'notes.mp4'" in detail and "not a readable video" in detail and "was deleted" in detail
    assert "scans/" not in detail  # the store's key is not the user's business
    sources = {o.key for o in app.state.storage.list(f"scans/{sid}/source")}
    assert sources == {kept}, "the refused file's bytes are deleted; the scan's video stays"
    assert not list(app.state.storage.list(f"uploads/{sid}")), "no parts left behind"
    scan = client.get(f"/v1/scans/{sid}", headers=auth).json()
    assert scan["video_bytes"] == len(good)
    with app.state.storage.open(kept) as f:
        assert f.read() == good

    # a 2:1 check too: a real video of the wrong shape is refused the same way
    import numpy as np

    from splatscan.capture.synthetic_video import write_video

    square = write_video([np.zeros((64, 64, 3), np.uint8)] * 3, tmp_path / "square.mp4").read_bytes()
    _, refused = _upload_all(client, auth, sid, square)
    assert refused.status_code == 422 and "not a 2:1 equirectangular" in refused.json()["detail"]
    assert {o.key for o in app.state.storage.list(f"scans/{sid}/source")} == {kept}


def test_per_organisation_size_limits(settings, sessions):
    """An organisation's own limit (org_max_upload_bytes, by name) replaces the server's for its
    uploads, above or below it; the 413 comes at creation and names the limit and the setting
    that raises it."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    small, big = f"small-{uuid.uuid4().hex[:6]}", f"big-{uuid.uuid4().hex[:6]}"
    limits = {small: 6 * MiB, big: 64 * MiB}
    app = create_app(settings.model_copy(update={"max_upload_bytes": 16 * MiB, "org_max_upload_bytes": limits}),
                     enqueuer=RecordingEnqueuer(), sessions=sessions)
    with TestClient(app) as client:
        keys = {org: new_key(sessions, org) for org in (small, big, f"other-{uuid.uuid4().hex[:6]}")}
        answers = {}
        for org, auth in keys.items():
            sid = client.post("/v1/scans", json={"name": "p", "classes": ["door"]}, headers=auth).json()["id"]
            answers[org] = [client.post(f"/v1/scans/{sid}/video/uploads", json={"filename": "v.mp4", "size": n},
                                        headers=auth) for n in (10 * MiB, 32 * MiB)]
    other = next(o for o in keys if o.startswith("other-"))
    assert [r.status_code for r in answers[small]] == [413, 413]
    assert [r.status_code for r in answers[big]] == [201, 201]  # above the server's 16 MiB
    assert [r.status_code for r in answers[other]] == [201, 413]  # the server's limit
    detail = answers[small][0].json()["detail"]
    assert f"organisation '{small}'" in detail and f"{6 * MiB} bytes" in detail
    assert "SPLATSCAN_ORG_MAX_UPLOAD_BYTES" in detail
    assert f'SPLATSCAN_ORG_MAX_UPLOAD_BYTES=\'{{"{other}": BYTES}}\'' in answers[other][1].json()["detail"]
