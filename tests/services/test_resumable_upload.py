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
    video = tmp_path / "site.mp4"
    video.write_bytes(os.urandom(SIZE))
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
    key = f"scans/{sid}/source/video.mp4"
    assert _object_sha256(app.state.storage, key) == sha
    scan = httpx.get(f"{url}/v1/scans/{sid}", headers=auth).json()
    assert scan["video_bytes"] == SIZE and scan["video_sha256"] == sha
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


def test_upload_protocol_limits_repeats_isolation_and_abort(small_api, sessions, auth):
    client, app = small_api
    sid = client.post("/v1/scans", json={"name": "p", "classes": ["door"]}, headers=auth).json()["id"]
    base = f"/v1/scans/{sid}/video/uploads"
    too_big = client.post(base, json={"filename": "v.mp4", "size": 17 * MiB}, headers=auth)
    assert too_big.status_code == 413 and too_big.headers["content-type"].startswith("application/problem+json")
    assert client.post(base, json={"filename": "v.txt", "size": MiB}, headers=auth).status_code == 422
    small_part = client.post(base, json={"filename": "v.mp4", "size": 12 * MiB, "part_size": MiB}, headers=auth)
    assert small_part.status_code == 422 and "part_size" in small_part.json()["detail"]

    body = os.urandom(11 * MiB)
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
