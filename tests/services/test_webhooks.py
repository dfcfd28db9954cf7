"""Webhooks: a local HTTP server on 127.0.0.1 receives a job.succeeded delivery whose
signature verifies with the webhook's secret; a failed attempt is retried with backoff and
every attempt recorded; retries are given up; URLs to private addresses (and plain http) are
refused, also when the sender connects; organisations see, delete and receive only their own."""

from __future__ import annotations

import hashlib
import hmac
import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import fabricate
import pytest
from archives import tar_gz
from fixtures import RecordingEnqueuer, free_port, new_key

from services.api.inprocess import InProcessEnqueuer
from splatscan.infra import webhooks
from splatscan.infra.worker import WorkerContext

# the first retry waits long enough for a loaded machine to look twice before it is due
TINY = {"webhook_allow_loopback": True, "webhook_retry_delays_s": [1.0, 0.05], "webhook_timeout_s": 2.0}


class Receiver:
    """An HTTP server on 127.0.0.1 answering POSTs with the next of ``statuses`` (the last
    one again when they run out) and keeping what it got."""

    def __init__(self, statuses=(200,)):
        self.statuses, self.received = list(statuses), []
        receiver = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):
                body = self.rfile.read(int(self.headers["Content-Length"]))
                receiver.received.append((self.path, dict(self.headers), body))
                status = receiver.statuses.pop(0) if len(receiver.statuses) > 1 else receiver.statuses[0]
                self.send_response(status)
                self.send_header("Content-Length", "2")
                self.end_headers()
                self.wfile.write(b"ok")

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/hook"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def receiver():
    made = []

    def make(statuses=(200,)):
        made.append(Receiver(statuses))
        return made[-1]
    yield make
    for r in made:
        r.close()


def _app(settings, sessions, **overrides):
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    app = create_app(settings.model_copy(update=overrides), enqueuer=RecordingEnqueuer(), sessions=sessions)
    return TestClient(app), app


def _config(app) -> webhooks.WebhookConfig:
    return webhooks.WebhookConfig.from_settings(app.state.settings)


def _scan(client, auth, tmp_path) -> str:
    sid = client.post("/v1/scans", json={"name": "wh", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    scan = fabricate.make_scan(tmp_path / "scan")
    assert client.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root), headers=auth).status_code == 200
    return sid


def _cancelled_job(client, auth, sid) -> str:
    job = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook"}, headers=auth).json()["id"]
    assert client.post(f"/v1/jobs/{job}/cancel", headers=auth).json()["status"] == "cancelled"
    return job


def _subscribe(client, auth, url, events) -> dict:
    r = client.post("/v1/webhooks", json={"url": url, "events": events}, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()


def test_a_job_succeeded_delivery_is_signed_with_the_webhooks_secret(settings, sessions, auth, receiver, tmp_path):
    client, app = _app(settings, sessions, **TINY)
    server = receiver()
    hook = _subscribe(client, auth, server.url, ["job.succeeded", "stage.started"])
    assert hook["secret"].startswith("whsec_") and hook["events"] == ["job.succeeded", "stage.started"]
    listed = client.get("/v1/webhooks", headers=auth).json()["items"]
    assert [h["id"] for h in listed] == [hook["id"]] and "secret" not in listed[0]  # shown once

    sid = _scan(client, auth, tmp_path)
    runner = InProcessEnqueuer(WorkerContext(sessions, app.state.storage, settings.work_dir), backoff_s=0.01)
    app.state.enqueuer = runner
    job = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook"}, headers=auth).json()["id"]
    runner.join(120)
    assert client.get(f"/v1/jobs/{job}", headers=auth).json()["status"] == "succeeded"

    report = webhooks.deliver_due(sessions, _config(app))
    assert len(report.succeeded) == 2 and not report.retrying and not report.failed
    by_type = {}
    for path, headers, body in server.received:
        assert path == "/hook" and headers["Content-Type"] == "application/json"
        # the receiver's check, written out: HMAC-SHA256(secret, "<t>.<body>") in v1
        fields = dict(p.split("=", 1) for p in headers["SplatScan-Signature"].split(","))
        assert abs(time.time() - int(fields["t"])) < 60
        expected = hmac.new(hook["secret"].encode(), f"{fields['t']}.".encode() + body, hashlib.sha256).hexdigest()
        assert hmac.compare_digest(fields["v1"], expected)
        assert webhooks.verify(hook["secret"], headers["SplatScan-Signature"], body)
        assert not webhooks.verify("whsec_not-the-secret", headers["SplatScan-Signature"], body)
        assert not webhooks.verify(hook["secret"], headers["SplatScan-Signature"], body + b" ")
        payload = json.loads(body)
        assert set(payload) == {"id", "type", "created_at", "data"} and payload["id"].startswith("evt_")
        assert headers["SplatScan-Event-Type"] == payload["type"] and headers["SplatScan-Event-Id"] == payload["id"]
        by_type[payload["type"]] = payload
    assert set(by_type) == {"job.succeeded", "stage.started"}
    assert by_type["job.succeeded"]["data"] == {"job_id": job, "scan_id": sid, "status": "succeeded", "error": None}
    assert by_type["stage.started"]["data"]["stage"] == "codebook"

    deliveries = client.get(f"/v1/webhooks/{hook['id']}/deliveries", headers=auth).json()["items"]
    assert sorted(d["event_type"] for d in deliveries) == ["job.succeeded", "stage.started"]
    for d in deliveries:
        assert d["status"] == "succeeded" and d["attempts"] == 1 and d["last_status_code"] == 200
        assert [a["status_code"] for a in d["attempt_log"]] == [200] and d["delivered_at"]
    assert webhooks.deliver_due(sessions, _config(app)).sent == 0  # nothing is sent twice


def test_a_failed_delivery_is_retried_with_each_attempt_recorded_then_given_up(settings, sessions, auth, receiver,
                                                                                tmp_path):
    client, app = _app(settings, sessions, **TINY)
    flaky = receiver([500, 200])
    down = receiver([503])  # answers 503 every time: given up after the retries
    refused_url = f"http://127.0.0.1:{free_port()}/nobody-listens"
    hooks = {name: _subscribe(client, auth, url, ["job.cancelled"])
             for name, url in (("flaky", flaky.url), ("down", down.url), ("refused", refused_url))}
    _cancelled_job(client, auth, _scan(client, auth, tmp_path))

    cfg = _config(app)
    first = webhooks.deliver_due(sessions, cfg)
    assert len(first.retrying) == 3 and first.sent == 3
    assert webhooks.deliver_due(sessions, cfg).sent == 0  # the retry waits for its backoff
    for _ in range(60):
        time.sleep(0.06)
        webhooks.deliver_due(sessions, cfg)

    def deliveries(name):
        items = client.get(f"/v1/webhooks/{hooks[name]['id']}/deliveries", headers=auth).json()["items"]
        assert len(items) == 1
        return items[0]

    d = deliveries("flaky")
    assert d["status"] == "succeeded" and d["attempts"] == 2
    assert d["last_status_code"] == 200 and d["last_error"] is None
    assert [a["status_code"] for a in d["attempt_log"]] == [500, 200]
    assert d["attempt_log"][0]["error"].startswith("HTTP 500")
    assert len(flaky.received) == 2 and flaky.received[0][2] == flaky.received[1][2]  # the same body again

    d = deliveries("down")  # 1 attempt + 2 retries (webhook_retry_delays_s), then given up
    assert d["status"] == "failed" and d["attempts"] == 3 and d["next_attempt_at"] is None
    assert [a["status_code"] for a in d["attempt_log"]] == [503, 503, 503] and len(down.received) == 3

    d = deliveries("refused")
    assert d["status"] == "failed" and d["last_status_code"] is None and "ConnectionRefused" in d["last_error"]
    assert [a["attempt"] for a in d["attempt_log"]] == [1, 2, 3]


def test_urls_to_private_addresses_and_plain_http_are_refused(settings, sessions, auth, receiver, tmp_path):
    client, _ = _app(settings, sessions)  # the production rule: no loopback
    server = receiver()
    for url in (server.url, "https://127.0.0.1/hook", "https://localhost/hook", "https://10.0.0.5/hook",
                "https://192.168.1.10/hook", "https://172.16.0.1/", "https://169.254.169.254/latest/meta-data",
                "https://[::1]/hook", "https://[::ffff:127.0.0.1]/hook", "https://[fe80::1]/", "https://0.0.0.0/",
                "https://2130706433/hook", "https://100.64.0.1/", "ftp://example.com/", "https://user:pw@8.8.8.8/",
                "https://no-such-host.invalid/hook", "not a url"):
        r = client.post("/v1/webhooks", json={"url": url, "events": ["job.succeeded"]}, headers=auth)
        assert r.status_code == 422, (url, r.status_code, r.text)
    r = client.post("/v1/webhooks", json={"url": "https://8.8.8.8/", "events": ["job.progress"]}, headers=auth)
    assert r.status_code == 422  # not an event type
    assert client.get("/v1/webhooks", headers=auth).json()["items"] == []

    # where loopback is allowed (tests), only loopback: private addresses stay refused
    client2, _ = _app(settings, sessions, webhook_allow_loopback=True)
    for url in ("https://10.0.0.5/hook", "http://8.8.8.8/hook", "https://169.254.169.254/"):
        assert client2.post("/v1/webhooks", json={"url": url, "events": ["job.cancelled"]},
                            headers=auth).status_code == 422, url
    hook = _subscribe(client2, auth, server.url, ["job.cancelled"])
    # production never allows loopback, whatever the setting says
    assert not webhooks.allow_loopback(settings.model_copy(update={"environment": "production",
                                                                   "webhook_allow_loopback": True}))

    # the sender checks again where it connects: a sender without the loopback exception
    # records the refusal and sends nothing
    _cancelled_job(client2, auth, _scan(client2, auth, tmp_path))
    report = webhooks.deliver_due(sessions, webhooks.WebhookConfig(allow_loopback=False))
    assert len(report.retrying) == 1 and server.received == []
    d = client2.get(f"/v1/webhooks/{hook['id']}/deliveries", headers=auth).json()["items"][0]
    assert d["status"] == "pending" and "UnsafeUrl" in d["last_error"] and d["last_status_code"] is None
    assert client2.delete(f"/v1/webhooks/{hook['id']}", headers=auth).status_code == 204  # nothing left pending


def test_another_organisation_cannot_see_delete_or_receive_a_webhook(settings, sessions, auth, receiver, tmp_path):
    client, app = _app(settings, sessions, **TINY)
    mine, theirs = receiver(), receiver()
    hook = _subscribe(client, auth, mine.url, ["job.cancelled"])
    other = new_key(sessions, "org-webhooks-other")
    their_hook = _subscribe(client, other, theirs.url, ["job.cancelled"])

    assert [h["id"] for h in client.get("/v1/webhooks", headers=other).json()["items"]] == [their_hook["id"]]
    assert client.delete(f"/v1/webhooks/{hook['id']}", headers=other).status_code == 404
    assert client.get(f"/v1/webhooks/{hook['id']}/deliveries", headers=other).status_code == 404
    assert client.get("/v1/webhooks").status_code == 401

    job = _cancelled_job(client, auth, _scan(client, auth, tmp_path))  # our job: only our webhook hears of it
    webhooks.deliver_due(sessions, _config(app))
    assert [json.loads(b)["data"]["job_id"] for _, _, b in mine.received] == [job] and theirs.received == []
    assert client.get(f"/v1/webhooks/{their_hook['id']}/deliveries", headers=other).json()["items"] == []

    assert client.delete(f"/v1/webhooks/{hook['id']}", headers=auth).status_code == 204
    assert client.get("/v1/webhooks", headers=auth).json()["items"] == []
    assert client.get(f"/v1/webhooks/{hook['id']}/deliveries", headers=auth).status_code == 404
    assert [h["id"] for h in client.get("/v1/webhooks", headers=other).json()["items"]] == [their_hook["id"]]


@pytest.mark.parametrize("url", [
    "https://[::7f00:1]/",              # IPv4-compatible 127.0.0.1
    "https://[::127.0.0.1]/",
    "https://[::a9fe:a9fe]/",           # IPv4-compatible 169.254.169.254
    "https://[64:ff9b::a9fe:a9fe]/",    # NAT64 to the metadata address
    "https://[64:ff9b::a00:1]/",        # NAT64 to 10.0.0.1
    "https://[64:ff9b:1::808:808]/",    # a site's own NAT64 prefix (RFC 8215)
    "https://[2002:7f00:1::]/",         # 6to4 of 127.0.0.1
    "https://[2002:a9fe:a9fe::1]/",     # 6to4 of 169.254.169.254
    "https://[::ffff:0:a9fe:a9fe]/",    # SIIT (::ffff:0:a.b.c.d)
    "https://[::ffff:0:127.0.0.1]/",
    "https://[2001:0:4136:e378:8000:63bf:80ff:fffe]/",  # Teredo whose client is 127.0.0.1
])
def test_ipv6_forms_embedding_a_private_ipv4_are_refused(settings, sessions, auth, url):
    with pytest.raises(webhooks.UnsafeUrl):
        webhooks.check_url(url, loopback_ok=False)
    client, _ = _app(settings, sessions)
    r = client.post("/v1/webhooks", json={"url": url, "events": ["job.succeeded"]}, headers=auth)
    assert r.status_code == 422 and r.headers["content-type"].startswith("application/problem+json"), r.text


@pytest.mark.parametrize("address", ["64:ff9b::808:808", "2002:808:808::1", "2606:4700:4700::1111"])
def test_ipv6_forms_of_public_addresses_stay_allowed(address):
    assert webhooks._allowed_ip(address, loopback_ok=False)


def test_a_receivers_answer_is_not_shown_only_its_status(settings, sessions, auth, receiver, tmp_path):
    """last_error (and the attempt log) say ``HTTP 500``: what the receiver answered is not the
    organisation's to read (with an address that changed, it may be an internal service's)."""
    client, app = _app(settings, sessions, **TINY)
    failing = receiver([500])  # answers "ok" as its body
    hook = _subscribe(client, auth, failing.url, ["job.cancelled"])
    _cancelled_job(client, auth, _scan(client, auth, tmp_path))
    webhooks.deliver_due(sessions, _config(app))
    d = client.get(f"/v1/webhooks/{hook['id']}/deliveries", headers=auth).json()["items"][0]
    assert d["last_status_code"] == 500 and d["last_error"] == "HTTP 500"
    assert [a["error"] for a in d["attempt_log"]] == ["HTTP 500"]
