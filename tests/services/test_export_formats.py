"""The export formats are one registry (``splatscan.register.exports.FORMATS``): a format added
there, and nowhere else, is listed by the CLI and the API, written by ``splatscan export`` and
served by ``GET /v1/scans/{id}/exports/{format}``; the web app offers what the API lists."""

import json
import re
from pathlib import Path

import pytest
from test_register_api import fake_register, inventory_scan, registered, write_register  # noqa: F401
from typer.testing import CliRunner

from splatscan.register import exports
from splatscan.register.exports import ExportFormat, ExportInput

ROOT = Path(__file__).parents[2]


def _write_toy(x: ExportInput) -> list[Path]:
    """One line per asset: its id and label, and its change class when a comparison applies."""
    x.out.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"{a.id} {a.label}" + (f" {x.changes[a.id].change}" if x.changes and a.id in x.changes else "")
             for a in x.register.assets]
    x.out.write_text("\n".join([f"toy export of {x.register.scan}", *lines]) + "\n")
    return [x.out]


@pytest.fixture
def toy_format():
    fmt = exports.add_format(ExportFormat("toy", "Toy listing (.txt)", "text/plain", ".txt", _write_toy))
    yield fmt
    exports.remove_format("toy")


def test_a_format_added_to_the_registry_is_listed_and_written_by_the_cli(toy_format, tmp_path):
    from test_register_api import fabricated_register

    from splatscan.cli import _load_commands, app

    _load_commands()
    result = tmp_path / "result"
    write_register(result, fabricated_register())
    (tmp_path / "scan").mkdir()
    listed = CliRunner().invoke(app, ["export-formats"], terminal_width=200)
    assert listed.exit_code == 0 and "Toy listing" in listed.output, listed.output
    out = tmp_path / "exports"
    out.mkdir()
    run = CliRunner().invoke(app, ["export", str(tmp_path / "scan"), str(result), "-f", "toy", "-o", str(out)])
    assert run.exit_code == 0, run.output
    text = (out / "fabricated.txt").read_text()  # a file format given a folder: <scan><suffix> in it
    assert text.startswith("toy export of fabricated\n1 door")
    refused = CliRunner().invoke(app, ["export", str(tmp_path / "scan"), str(result), "-f", "toys", "-o", str(out)])
    assert refused.exit_code != 0 and "toy" in str(refused.exception)


def test_a_format_added_to_the_registry_is_listed_and_served_by_the_api(api, auth, registered, toy_format):
    client, _ = api
    sid, cb, _ = registered
    listed = client.get("/v1/export-formats", headers=auth)
    assert listed.status_code == 200
    formats = {f["name"]: f for f in listed.json()["formats"]}
    assert list(formats)[:2] == ["json", "coco"] and set(exports.FORMATS) <= set(formats)
    assert formats["toy"] == {"name": "toy", "title": "Toy listing (.txt)", "media_type": "text/plain",
                              "file_suffix": "txt", "folder": False, "carries_changes": True, "needs": "register"}
    assert formats["ply"]["folder"] and formats["ply"]["media_type"] == "application/zip"
    assert formats["csv"]["needs"] == "inventory" and formats["ifc"]["needs"] == "register"
    r = client.get(f"/v1/scans/{sid}/exports/toy", headers=auth)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/plain; charset=utf-8")
    assert r.headers["content-disposition"].endswith(f"-register-{cb[:8]}.txt") or \
        f"-register-{cb[:8]}.txt" in r.headers["content-disposition"]
    assert r.text.startswith("toy export of fabricated\n1 door")
    missing = client.get(f"/v1/scans/{sid}/exports/toys", headers=auth)
    assert missing.status_code == 404 and "toy" in json.dumps(missing.json())


def test_an_added_format_name_is_refused_twice(toy_format):
    with pytest.raises(Exception, match="exists already"):
        exports.add_format(ExportFormat("toy", "again", "text/plain", ".txt", _write_toy))


def test_the_web_app_reads_the_formats_from_the_api():
    """No list of formats in the web app: its downloads are GET /v1/export-formats'."""
    app_js = (ROOT / "services/api/web/app.js").read_text()
    assert "/v1/export-formats" in app_js
    for name in exports.FORMATS:
        assert not re.search(rf"""["']{re.escape(name)}["']""", app_js), f"the web app names the format {name!r}"
