import uuid

from fixtures import new_key

from splatscan.infra.db import ApiKey
from splatscan.infra.keys import authenticate, create_key, hash_key


def test_key_is_stored_hashed_and_authenticates(sessions):
    with sessions.begin() as s:
        row, token = create_key(s, f"org-{uuid.uuid4().hex[:6]}", "pep")
        assert token not in (row.key_hash, row.key_id) and row.key_hash == hash_key(token, "pep")
    with sessions() as s:
        assert authenticate(s, token, "pep").id == row.id
        assert authenticate(s, token, "other-pepper") is None
        assert authenticate(s, token[:-1] + ("A" if token[-1] != "A" else "B"), "pep") is None
        assert authenticate(s, "garbage", "pep") is None
        assert s.get(ApiKey, row.id).key_hash != token


def test_requests_need_a_valid_key(api, auth):
    client, _ = api
    assert client.get("/v1/scans").status_code == 401
    assert client.get("/v1/scans", headers={"Authorization": "Bearer ssk_x_y"}).status_code == 401
    assert client.get("/v1/scans", headers=auth).status_code == 200


def test_other_organisations_scans_answer_404(api, auth, sessions):
    client, _ = api
    scan = client.post("/v1/scans", json={"name": "a", "classes": ["door"]}, headers=auth).json()
    other = new_key(sessions, f"org-{uuid.uuid4().hex[:6]}")
    assert client.get(f"/v1/scans/{scan['id']}", headers=other).status_code == 404
    assert client.get(f"/v1/scans/{scan['id']}/assets", headers=other).status_code == 404
    assert client.get("/v1/scans", headers=other).json()["items"] == []
    assert client.get(f"/v1/scans/{scan['id']}", headers=auth).status_code == 200


def test_keys_cli_prints_a_working_key_once(settings, sessions, monkeypatch, capsys):
    from splatscan.cli.keys import create

    monkeypatch.setenv("SPLATSCAN_DATABASE_URL", settings.database_url)
    monkeypatch.setenv("SPLATSCAN_DATABASE_SCHEMA", settings.database_schema)
    monkeypatch.setenv("SPLATSCAN_API_KEY_PEPPER", "test-pepper")
    create(org="cli-org", name="ci", home=None)
    token = [ln for ln in capsys.readouterr().out.split() if ln.startswith("ssk_")]
    assert len(token) == 1
    with sessions() as s:
        assert authenticate(s, token[0], "test-pepper").organisation.name == "cli-org"
