"""``splatscan edit``: every kind from the command line into RESULT/edits.json, list, revert, apply."""

from __future__ import annotations

import json
import shutil

from typer.testing import CliRunner

from splatscan.cli import _load_commands
from splatscan.cli.app import app
from splatscan.corrections import read_edits
from splatscan.inventory import read_inventory


def _run(*args: str) -> str:
    _load_commands()
    r = CliRunner().invoke(app, ["edit", *map(str, args)])
    assert r.exit_code == 0, (r.output, r.exception)
    return r.output


def test_every_kind_from_the_command_line(tiny, tmp_path):
    scan, out = tiny
    result = tmp_path / "result"
    shutil.copytree(out, result, ignore=shutil.ignore_patterns("edits.json"))
    inv = read_inventory(result)
    other = "door" if inv[1].label != "door" else "window"
    s = inv[0].best_sighting()
    x, y, w, h = s.bbox
    _run(scan, result, "relabel", 2, other, "--comment", "a door, seen closer", "--author", "ana")
    _run(scan, result, "delete", 3)
    _run(scan, result, "restore", 3)
    _run(scan, result, "box", 6, "--min", "0,0,0", "--max", "1,1,1")
    _run(scan, result, "attributes", 6, "tag=A-6", "condition=2", "note=")
    _run(scan, result, "merge", 4, 5)
    _run(scan, result, "split", 1, s.view, x, y, w / 2, h)
    _run(scan, result, "add", "door", "f0002_c2", 10, 10, 30, 30)
    edits = read_edits(result / "edits.json")
    assert [e.kind for e in edits] == ["relabel", "delete", "restore", "box", "attributes", "merge", "split", "add"]
    assert edits[0].author == "ana" and edits[0].comment == "a door, seen closer"
    _run(scan, result, "revert", edits[5].id)
    listed = json.loads(_run(scan, result, "list", "--json"))
    assert len(listed["edits"]) == 9 and listed["corrections"]["reverted"] == 1
    done = _run(scan, result, "apply", "--out", tmp_path / "corrected")
    assert "assets corrected" in done
    corrected = {a.object_id: a for a in read_inventory(tmp_path / "corrected")}
    assert corrected[2].label == other and 3 in corrected and 5 in corrected  # the merge was reverted
    doc = json.loads((tmp_path / "corrected" / "codebook.json").read_text())
    assert doc["corrections"]["n_edits"] == 9 and doc["corrections"]["conflicts"] == []


def test_bad_arguments_are_named(tiny, tmp_path):
    scan, out = tiny
    _load_commands()
    for args, words in [
        (["relabel", "2"], "ID LABEL"),
        (["relabel", "x", "door"], "ID"),
        (["relabel", "2", "sofa"], "not one of"),
        (["paint", "2"], "action"),
        (["apply"], "--out"),
        (["box", "2", "--min", "0,0"], "--min"),
    ]:
        r = CliRunner().invoke(app, ["edit", str(scan), str(out), *args])
        assert r.exit_code != 0 and words in str(r.exception), (args, r.exception)
