"""Every inventory job keeps its assets (?job= reads an older one; the default is the current
one), immutable inventories are cached (strong ETags, 304, Cache-Control), and every download
takes any scan name (RFC 6266 filename*)."""

import csv
import io
import tarfile
import time
from urllib.parse import unquote

import fabricate
import pytest

from splatscan.infra import records
from splatscan.infra.db import Job
from splatscan.inventory import AssetRecord


def _publish(app, sid, n, label="door"):
    recs = [AssetRecord(i + 1, label, 0.5 + i / 100, {}, 1, 10, (i, 0.0, 1.0), (i - 0.1, -0.1, 0.9),
                        (i + 0.1, 0.1, 1.1))
            for i in range(n)]
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        records.replace_views(s, sid, [("v00", 96, 72, None)])
        records.replace_inventory(s, sid, job.id, recs, {})
        return job.id


@pytest.fixture
def two_inventories(api, auth):
    client, app = api
    sid = client.post("/v1/scans", json={"name": "hist", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    first = _publish(app, sid, 3)
    second = _publish(app, sid, 5, label="lamp")
    return sid, first, second


def test_each_inventory_job_keeps_its_assets(api, auth, two_inventories):
    client, _ = api
    sid, first, second = two_inventories
    latest = client.get(f"/v1/scans/{sid}/assets", headers=auth).json()["items"]
    assert len(latest) == 5 and {a["label"] for a in latest} == {"lamp"}
    older = client.get(f"/v1/scans/{sid}/assets", params={"job": first}, headers=auth).json()["items"]
    assert len(older) == 3 and {a["label"] for a in older} == {"door"}
    assert client.get(f"/v1/scans/{sid}/assets/2", params={"job": first}, headers=auth).json()["job_id"] == first
    summary = client.get(f"/v1/scans/{sid}/assets/summary", params={"job": first}, headers=auth).json()
    assert summary == {"job_id": first, "total": 3, "by_label": [{"label": "door", "count": 3}]}
    inv = client.get(f"/v1/scans/{sid}/inventories", headers=auth).json()["items"]
    assert [(i["job_id"], i["current"]) for i in inv] == [(second, True), (first, False)]
    unknown = "0" * 32
    assert client.get(f"/v1/scans/{sid}/assets", params={"job": unknown}, headers=auth).status_code == 404
    assert client.get(f"/v1/scans/{sid}/exports/csv", params={"job": unknown}, headers=auth).status_code == 404


def test_immutable_inventories_answer_304_and_say_how_long_to_cache(api, auth, two_inventories):
    client, app = api
    sid, first, _ = two_inventories
    for path in ("assets", "assets/1", "exports/csv", "exports/json", "exports/coco"):
        url = f"/v1/scans/{sid}/{path}"
        named = client.get(url, params={"job": first}, headers=auth)
        assert named.status_code == 200 and named.headers["etag"].startswith('"')
        # an asset's details carry its register placement, an asset list its change classes: a
        # later register run or comparison changes them
        assert ("immutable" in named.headers["cache-control"]) == (path not in ("assets", "assets/1"))
        again = client.get(url, params={"job": first}, headers={**auth, "If-None-Match": named.headers["etag"]})
        assert again.status_code == 304 and again.content == b""
        latest = client.get(url, headers=auth)
        assert latest.headers["cache-control"] == "private, no-cache"
    # "the latest" changes when a new inventory is published: the old ETag no longer matches
    url = f"/v1/scans/{sid}/assets"
    before = client.get(url, headers=auth).headers["etag"]
    _publish(app, sid, 2, label="monitor")
    # what a codebook worker does after it published: every API process drops its "latest"
    from splatscan.infra.keys import announce_inventory_change

    assert announce_inventory_change(app.state.settings.broker_url, app.state.settings.queue_prefix, sid)
    deadline = time.monotonic() + 5
    while (after := client.get(url, headers={**auth, "If-None-Match": before})).status_code == 304:
        assert time.monotonic() < deadline, "the announcement never reached the API process"
        time.sleep(0.05)
    assert after.status_code == 200 and {a["label"] for a in after.json()["items"]} == {"monitor"}


@pytest.mark.parametrize("name", ["大楼", "Flur – 3", 'quote"and;semicolon', "Gebäude/Süd"])
def test_every_download_takes_a_non_ascii_scan_name(api, auth, name, settings, tmp_path):
    client, app = api
    sid = client.post("/v1/scans", json={"name": name, "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    job = _publish(app, sid, 2)
    from splatscan.infra import layout
    from splatscan.infra.storage import put_tree

    out = tmp_path / "out"
    out.mkdir()
    (out / "codebook.json").write_text("{}")
    put_tree(app.state.storage, layout.result_prefix(sid, job), out)
    for path in ("exports/csv", "exports/json", "exports/coco", "result"):
        r = client.get(f"/v1/scans/{sid}/{path}", headers=auth)
        assert r.status_code == 200, (path, r.text)
        disposition = r.headers["content-disposition"]
        disposition.encode("latin-1")  # a header must be latin-1: the ASCII fallback and the %-encoded name are
        assert unquote(disposition.split("filename*=UTF-8''")[1]).startswith(name)
    rows = list(csv.DictReader(io.StringIO(client.get(f"/v1/scans/{sid}/exports/csv", headers=auth).text)))
    assert len(rows) == 2
    with tarfile.open(fileobj=io.BytesIO(client.get(f"/v1/scans/{sid}/result", headers=auth).content)) as t:
        assert t.getnames() == ["result/codebook.json"]


def test_the_result_archive_streams_with_bounded_memory(tmp_path):
    """Members are read while the client reads; nothing holds the whole archive."""
    import io as _io

    from services.api.downloads import stream_tar_gz

    blob = bytes(range(256)) * 4096  # 1 MiB, incompressible enough
    opened = []

    def opener(i):
        opened.append(i)
        return _io.BytesIO(blob)

    gen = stream_tar_gz(((f"m{i}", len(blob), lambda i=i: opener(i)) for i in range(50)), chunk_queue=4)
    first = next(gen)
    assert first and len(opened) < 50  # the producer waits for the reader
    data = first + b"".join(gen)
    with tarfile.open(fileobj=_io.BytesIO(data)) as t:
        assert len(t.getnames()) == 50
