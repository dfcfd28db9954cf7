"""``splatscan edit``: correct a result's inventory (relabel, delete, restore, box, attributes,
merge, split, add), list and revert the corrections, and write a corrected result directory.
The edits are kept in RESULT/edits.json (append-only)."""

from __future__ import annotations

import getpass
import json
from pathlib import Path
from typing import Any

import typer

from splatscan.cli.app import app
from splatscan.errors import InputError

ACTIONS = ("relabel", "delete", "restore", "box", "attributes", "merge", "split", "add", "list", "revert", "apply")
USAGE = """ACTION and its ARGS:
  relabel ID LABEL | delete ID | restore ID | box ID --min x,y,z --max x,y,z [--center x,y,z]
  attributes ID key=value ... (key= removes it) | merge ID ID ... | split ID VIEW X Y W H
  add LABEL VIEW X Y W H | list | revert EDIT_ID | apply --out CORRECTED"""


def _need(args: list[str], n: int, action: str, what: str) -> list[str]:
    if len(args) != n:
        raise InputError(f"{action}: expected {what}, got {' '.join(args) or 'nothing'}")
    return args


def _int(v: str, where: str) -> int:
    try:
        return int(v)
    except ValueError:
        raise InputError(f"{where}: expected an asset id (an integer), got {v!r}") from None


def _nums(v: str, n: int, where: str) -> list[float]:
    try:
        out = [float(x) for x in v.replace(",", " ").split()]
    except ValueError:
        raise InputError(f"{where}: expected {n} numbers, got {v!r}") from None
    if len(out) != n:
        raise InputError(f"{where}: expected {n} numbers, got {v!r}")
    return out


def _value(v: str) -> str | float | None:
    if v == "":
        return None
    try:
        return float(v) if any(c in v for c in ".eE") else int(v)
    except ValueError:
        return v


def _requests(action: str, args: list[str], box: dict[str, Any], classes: list[str]) -> list[Any]:
    """The action's arguments as the API's request bodies, parsed by the same functions."""
    from splatscan.corrections import parse_add, parse_merge, parse_patch, parse_revert, parse_split

    if action == "relabel":
        i, label = _need(args, 2, action, "ID LABEL")
        return parse_patch(_int(i, "ID"), {"label": label}, classes=classes)
    if action in ("delete", "restore"):
        return parse_patch(_int(_need(args, 1, action, "ID")[0], "ID"), {"deleted": action == "delete"})
    if action == "box":
        return parse_patch(_int(_need(args, 1, action, "ID")[0], "ID"), {"box": box})
    if action == "attributes":
        if len(args) < 2 or not all("=" in a for a in args[1:]):
            raise InputError("attributes: expected ID key=value ... (key= removes the key)")
        attrs = {k: _value(v) for k, _, v in (a.partition("=") for a in args[1:])}
        return parse_patch(_int(args[0], "ID"), {"attributes": attrs})
    if action == "merge":
        if len(args) < 2:
            raise InputError("merge: expected two or more asset ids")
        return [parse_merge({"asset_ids": [_int(a, "ID") for a in args]})]
    if action == "split":
        i, view, *b = _need(args, 6, action, "ID VIEW X Y W H")
        return [parse_split(_int(i, "ID"), {"view": view, "box": _nums(" ".join(b), 4, "X Y W H")})]
    if action == "add":
        label, view, *b = _need(args, 6, action, "LABEL VIEW X Y W H")
        return [parse_add({"label": label, "view": view, "box": _nums(" ".join(b), 4, "X Y W H")}, classes=classes)]
    if action == "revert":
        return [parse_revert({"edit": _need(args, 1, action, "EDIT_ID")[0]})]
    raise InputError(f"action: '{action}' is not one of {', '.join(ACTIONS)}")


def _print_list(edits: list[Any], corrected: Any) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(
        title=f"{len(edits)} edits; {corrected.assets_corrected} assets corrected, {len(corrected.conflicts)} conflicts"
    )
    for col in ("id", "kind", "assets", "payload", "author", "created", "state"):
        t.add_column(col)
    conflicts = {c.edit_id: c for c in corrected.conflicts}
    for e in edits:
        state = (
            "reverted"
            if e.id in corrected.reverted
            else f"conflict: {conflicts[e.id].reason}"
            if e.id in conflicts
            else "applied"
        )
        payload = {k: v for k, v in e.payload.items() if k not in ("sightings", "found")}
        t.add_row(
            e.id, e.kind, ",".join(map(str, e.asset_ids)), json.dumps(payload)[:60], e.author, e.created_at, state
        )
    Console().print(t)
    for c in corrected.conflicts:
        Console().print(f"[yellow]{c.edit_id}[/] ({c.kind}): {c.reason}: {c.detail}", highlight=False)


@app.command(epilog=USAGE)
def edit(
    scan: Path = typer.Argument(..., help="scan directory"),
    result: Path = typer.Argument(..., help="result directory (edits are kept in RESULT/edits.json)"),
    action: str = typer.Argument(..., help=" | ".join(ACTIONS)),
    args: list[str] = typer.Argument(None, help="the action's arguments (see below)"),
    bbox_min: str = typer.Option(None, "--min", help="box: bbox_min x,y,z"),
    bbox_max: str = typer.Option(None, "--max", help="box: bbox_max x,y,z"),
    center: str = typer.Option(None, "--center", help="box: centre x,y,z (alone: moves the box)"),
    author: str = typer.Option(None, help="who makes the edit (default: the user name)"),
    comment: str = typer.Option(None, help="why"),
    out: Path = typer.Option(None, "--out", help="apply: the corrected result directory to write"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of tables"),
) -> None:
    """Correct a result's inventory; the edits are audited records in RESULT/edits.json."""
    from splatscan.corrections import append_edit, apply_edits, load_base, materialise, new_edit, read_edits
    from splatscan.scene import ScanDir

    sd = ScanDir(scan)
    path = result / "edits.json"
    edits = read_edits(path)
    if action == "apply":
        if out is None:
            raise InputError("apply: --out CORRECTED is required (the corrected result directory to write)")
        summary = materialise(sd, result, edits, out)
        typer.echo(
            json.dumps(summary, indent=1)
            if as_json
            else f"{out}: {summary['assets_corrected']} assets corrected by {summary['applied']} of "
            f"{summary['n_edits']} edits, {len(summary['conflicts'])} conflicts ({summary['seconds']} s)"
        )
        return
    base = load_base(result, means=sd.gaussians().means if sd.path_gaussians.is_file() else None)
    if action == "list":
        corrected = apply_edits(base, edits)
        if as_json:
            typer.echo(json.dumps({"edits": [e.to_json() for e in edits], "corrections": corrected.summary()}))
        else:
            _print_list(edits, corrected)
        return
    box = {
        k: _nums(v, 3, f"--{n}")
        for k, v, n in (("bbox_min", bbox_min, "min"), ("bbox_max", bbox_max, "max"), ("center", center, "center"))
        if v is not None
    }
    for req in _requests(action, list(args or []), box, sd.classes):
        e = new_edit(req, base, edits, scan=sd, author=author or getpass.getuser() or "cli", comment=comment)
        edits = append_edit(path, e)
        typer.echo(
            json.dumps(e.to_json())
            if as_json
            else f"{e.id}: {e.kind} {','.join(map(str, e.asset_ids))} -> "
            + "; ".join(f"asset {s.id} '{s.label}'{' (deleted)' if s.deleted else ''}" for s in e.after)
        )
