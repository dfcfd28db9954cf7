"""``splatscan compare``: what changed between a baseline capture and a re-scan (docs/rescans.md)."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app


@app.command()
def compare(
    base_scan: Path = typer.Argument(..., help="The baseline scan directory."),
    base_result: Path = typer.Argument(..., help="The baseline's codebook result (with register/ when registered)."),
    new_scan: Path = typer.Argument(..., help="The re-scan's scan directory."),
    new_result: Path = typer.Argument(..., help="The re-scan's codebook result."),
    out: Path = typer.Option(..., "--out", help="Folder for changes.json, changes.csv and changes_floorplan.png."),
    set_: list[str] | None = typer.Option(None, "--set", help="Override a parameter, e.g. --set moved_min_m=0.5; "
                                             "repeatable (splatscan.compare.params.CompareParams)."),
) -> None:
    """Align the re-scan to the baseline (7-DoF similarity), match assets, list what is new, missing,
    moved and relabelled; matched assets keep the baseline's asset id."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from splatscan.compare.params import CompareParams
    from splatscan.compare.run import read_changes, run_comparison
    from splatscan.errors import InputError

    overrides = {}
    for item in set_ or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        overrides[k.strip()] = v.strip()
    params = CompareParams.from_dict(overrides)
    with Progress(TextColumn("compare"), BarColumn(), TextColumn("{task.fields[msg]}"), TimeElapsedColumn()) as bars:
        task = bars.add_task("compare", total=1.0, msg="")
        summary = run_comparison(base_scan, base_result, new_scan, new_result, out, params,
                                 lambda f, m="": bars.update(task, completed=f, msg=m))
    doc = read_changes(out)
    console = Console()
    q = doc["transform"]
    console.print(f"registration: scale {q['s']:.5f}, fitness {q['fitness']:.3f} "
                  f"(base overlap {q['overlap_base']:.3f}), inlier rmse {q['inlier_rmse']:.4f}, "
                  f"{q['trials']} RANSAC run(s), {len(q.get('hypotheses') or [1])} distinct pose(s) scored")
    t = Table(title=f"{doc['new']['name']} vs {doc['base']['name']}: "
                    + ", ".join(f"{k} {v}" for k, v in doc["summary"].items()))
    for col in ("asset", "change", "label", "base id", "new id", "moved m", "room"):
        t.add_column(col)
    for r in doc["changes"]:
        if r["class"] == "unchanged":
            continue
        label = r["label"] if r["class"] != "relabelled" else f"{r['base_label']} → {r['label']}"
        change = r["class"]
        if r.get("claim") and r["class"] == "unverified":
            change = f"unverified ({r['claim']})"
        if r.get("part_of") is not None:
            change = f"{change} (part of {r['part_of']})"
        room = r.get("base_room") or ""
        if r.get("new_room") and r.get("new_room") != r.get("base_room"):
            room = f"{room} → {r['new_room']}" if room else str(r["new_room"])
        t.add_row(str(r["asset_id"]), change, label, str(r["base_id"] or ""), str(r["new_id"] or ""),
                  f"{r['distance_m']:.2f}" if r["distance_m"] is not None else "", room)
    console.print(t)
    if doc["ignored"]:
        console.print(f"not compared ({len(doc['ignored'])}): classes only in one scan "
                      f"(base only {doc['classes']['base_only']}, new only {doc['classes']['new_only']})")
    console.print(f"{out / 'changes.json'} ({summary['timings_s']['total']:.1f} s); floor plan: "
                  f"{out / doc.get('figure', 'changes_floorplan.png')}")
