"""Idempotency-Key on POST /v1/scans and POST …/jobs: same key and body → the same response,
nothing created twice; same key, other body → 422; keys are per organisation."""

import fabricate
from archives import tar_gz
from fixtures import new_key


def test_creating_a_scan_twice_with_one_key_creates_one_scan(api, auth, sessions):
    client, _ = api
    body = {"name": "idem", "classes": fabricate.CLASSES}
    first = client.post("/v1/scans", json=body, headers={**auth, "Idempotency-Key": "k-1"})
    again = client.post("/v1/scans", json=body, headers={**auth, "Idempotency-Key": "k-1"})
    assert first.status_code == again.status_code == 201
    assert again.json() == first.json() and again.headers["idempotent-replayed"] == "true"
    names = [s["name"] for s in client.get("/v1/scans", headers=auth).json()["items"]]
    assert names.count("idem") == 1
    other = client.post("/v1/scans", json={**body, "name": "else"}, headers={**auth, "Idempotency-Key": "k-1"})
    assert other.status_code == 422 and "another request body" in other.json()["detail"]
    # another organisation's identical key is its own
    b = new_key(sessions, "idem-org-b")
    other_org = client.post("/v1/scans", json=body, headers={**b, "Idempotency-Key": "k-1"})
    assert other_org.json()["id"] != first.json()["id"]
    # without a key every POST creates
    assert client.post("/v1/scans", json=body, headers=auth).json()["id"] != first.json()["id"]


def test_starting_a_job_twice_with_one_key_enqueues_once(api, auth, tmp_path):
    client, app = api
    sid = client.post("/v1/scans", json={"name": "ij", "classes": fabricate.CLASSES}, headers=auth).json()["id"]
    scan = fabricate.make_scan(tmp_path / "scan")
    assert client.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root), headers=auth).status_code == 200
    h = {**auth, "Idempotency-Key": "job-1"}
    first = client.post(f"/v1/scans/{sid}/jobs", json={}, headers=h)
    again = client.post(f"/v1/scans/{sid}/jobs", json={}, headers=h)
    assert first.status_code == again.status_code == 202 and first.json()["id"] == again.json()["id"]
    assert len(app.state.enqueuer.sent) == 1
    assert client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook"}, headers=h).status_code == 422
    # a refused request releases its key: the retry runs
    r = client.post(f"/v1/scans/{sid}/jobs", json={}, headers={**auth, "Idempotency-Key": "job-2"})
    assert r.status_code == 409  # one active job per scan
    client.post(f"/v1/jobs/{first.json()['id']}/cancel", headers=auth)
    reply = client.post(f"/v1/scans/{sid}/jobs", json={}, headers={**auth, "Idempotency-Key": "job-2"})
    assert reply.status_code == 202
