"""The web app's resumable upload in headless Chromium (see test_browser.py for the browser): a
video sent in parts, the page reloaded mid-way (parts after the first two held by the server, as
a link that stalls does), the same file chosen again: only the missing parts are sent, the
stored video is byte-identical. Screenshots go to tests/ui/screenshots/ (not committed)."""

from __future__ import annotations

import asyncio
import hashlib
import re
import sys
import threading
import uuid
from pathlib import Path

import pytest
from fixtures import PG_URL, RecordingEnqueuer, new_key, served
from machine import core_share
from scenes import empty_scan
from test_browser import CHROMIUM, DRIVER, browser, by, console_errors, shot, wait  # noqa: F401

from splatscan.infra.settings import Settings, StorageSettings

sys.path.insert(0, str(Path(__file__).parents[1] / "services"))
from test_resumable_upload import site_video  # noqa: E402

pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="chromium and chromium-driver are not installed "
                                                                  "(apt-get install -y chromium chromium-driver)")
MiB = 1024 * 1024
PART = 5 * MiB
PART_ROUTE = re.compile(r"/v1/scans/[^/]+/video/uploads/[^/]+/parts/(\d+)$")


class PartGate:
    """The app behind a gate that, while ``stalling``, lets only the parts in ``through`` reach
    it and holds every other part request unanswered (a link that stalls) until ``release``;
    a held request is then answered 503 without being read. Every part request is logged as
    (phase, number, Content-Length)."""

    def __init__(self, app, through: set[int]):
        self.app, self.through = app, through
        self.stalling, self.phase, self.log, self.held = True, "first", [], 0
        self.released = threading.Event()

    async def __call__(self, scope, receive, send):
        match = PART_ROUTE.search(scope.get("path", "")) if scope["type"] == "http" else None
        if match and scope["method"] == "PUT":
            number = int(match.group(1))
            length = int(dict(scope["headers"]).get(b"content-length", b"0"))
            self.log.append((self.phase, number, length))
            if self.stalling and number not in self.through:
                self.held += 1
                while not self.released.is_set():
                    await asyncio.sleep(0.05)
                await send({"type": "http.response.start", "status": 503, "headers": []})
                await send({"type": "http.response.body", "body": b""})
                return
        await self.app(scope, receive, send)


@pytest.fixture(scope="module")
def gated(pg_schema, sessions, tmp_path_factory):
    """(base URL, app, gate): the API with the web app behind a PartGate, 5 MiB parts."""
    from services.api.app import create_app

    tmp = tmp_path_factory.mktemp("upload")
    settings = Settings(environment="test", database_url=PG_URL, database_schema=pg_schema[1],
                        storage=StorageSettings(backend="local", root=tmp / "objects"), work_dir=tmp / "work",
                        api_key_pepper="test-pepper", max_upload_bytes=64 * MiB, upload_part_bytes=PART,
                        rate_limit_per_s=200.0, rate_limit_burst=600)
    app = create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)
    gate = PartGate(app, through={1, 2})
    with served(gate) as base:
        yield base, app, gate, tmp
        gate.released.set()


def _sign_in(d, base: str, token: str) -> None:
    d.get(base + "/")
    d.execute_script("sessionStorage.setItem('splatscan.key', arguments[0])", token)
    d.get(base + "/#/")
    d.refresh()


def _row(d, sid: str):
    return d.find_element("css selector", f'[data-testid="scan-row"][data-scan="{sid}"]')


def _stored_parts(storage, sid: str) -> set[int]:
    found = (re.search(r"/part-(\d+)$", o.key) for o in storage.list(f"uploads/{sid}"))
    return {int(m.group(1)) for m in found if m}


def test_an_upload_interrupted_by_a_reload_resumes_with_the_same_file(browser, gated, sessions):
    from fastapi.testclient import TestClient

    d, (base, app, gate, tmp) = browser, gated
    auth = new_key(sessions, f"up-{uuid.uuid4().hex[:6]}")
    sid = empty_scan(TestClient(app), auth, name="Site walk")
    video = site_video(tmp / "walk.mp4", 4 * PART + MiB)  # 5 parts: 4 of 5 MiB and one of 1 MiB
    size, sha = video.stat().st_size, hashlib.sha256(video.read_bytes()).hexdigest()
    budget = 30 / core_share()  # seconds for a step that moves a few MiB over loopback, scaled to the load

    _sign_in(d, base, auth["Authorization"].split()[1])
    row = wait(d, lambda d: _row(d, sid), budget, "the scan's row")
    row.find_element("css selector", "input[type=file]").send_keys(str(video))
    # two parts land, the next ones hang: the page shows what is stored
    wait(d, lambda d: _stored_parts(app.state.storage, sid) == {1, 2} and gate.held >= 1, budget,
         "two parts stored, the rest held")
    parts = wait(d, lambda d: "2 of 5 parts stored" in _row(d, sid).find_element(*by("upload-parts")).text
                 and _row(d, sid).find_element(*by("upload-parts")), budget, "the parts count")
    assert parts.is_displayed()
    bar = _row(d, sid).find_element("css selector", '.progress[aria-label^="upload progress"]')
    assert int(bar.get_attribute("aria-valuenow")) >= 40
    assert "2 of 5 parts stored" in bar.get_attribute("aria-valuetext")
    shot(d, "20-upload-mid-way")

    d.refresh()  # the page goes away mid-upload; the held requests are cut off with it
    gate.stalling, gate.phase = False, "after reload"
    d.get_log("browser")  # the aborted part requests are what this step expects
    row = wait(d, lambda d: _row(d, sid), budget, "the scan's row after the reload")
    assert row.find_element("css selector", f"#vid-{sid}").text == "—"
    row.find_element("css selector", "input[type=file]").send_keys(str(video))  # the same file again
    msg = wait(d, lambda d: "Uploaded walk.mp4" in _row(d, sid).find_element(*by("upload-msg")).text
               and _row(d, sid).find_element(*by("upload-msg")), budget, "the resumed upload's end")
    assert "resumed: 3 of 5 parts sent this time" in msg.text
    wait(d, lambda d: d.find_element("id", f"vid-{sid}").text.endswith("MB"), budget, "the Video column")
    shot(d, "21-upload-resumed")

    after = [(n, length) for phase, n, length in gate.log if phase == "after reload"]
    assert sorted(n for n, _ in after) == [3, 4, 5], f"only the missing parts are sent again: {gate.log}"
    resent = sum(length for _, length in after)
    assert resent == size - 2 * PART, resent
    scan = TestClient(app).get(f"/v1/scans/{sid}", headers=auth).json()
    assert scan["video_bytes"] == size  # the page sends no checksum: ingestion computes and records it
    with app.state.storage.open(_video_key(app, sid)) as f:
        assert hashlib.sha256(f.read()).hexdigest() == sha, "the stored video is byte-identical"
    assert not _stored_parts(app.state.storage, sid), "no parts left behind"
    assert d.execute_script("return Object.keys(localStorage).filter(k => k.startsWith('splatscan.upload:'))") == []
    assert console_errors(d) == []


def _video_key(app, sid: str) -> str:
    from splatscan.infra.db import Scan

    with app.state.sessions() as s:
        return s.get(Scan, sid).video_key
