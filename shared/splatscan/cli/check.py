"""``splatscan check``: the inspection rules on a registered result -> checks.json."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app


@app.command()
def check(
    scan: Path = typer.Argument(..., help="Scan directory (gaussians.ply: the floor and wall evidence)."),
    result: Path = typer.Argument(..., help="Its registered result directory (register/register.json)."),
    rules: list[Path] | None = typer.Option(None, "--rules", help="A rule file (YAML; repeat for several). "
                                               "Default: the built-in nfpa10 and osha-exit-signs rule sets."),
    out: Path | None = typer.Option(None, "--out", help="Where checks.json and checks/ go (default: RESULT)."),
    cell: float = typer.Option(0.1, "--cell", help="Walkable grid resolution, metres."),
) -> None:
    """Fire-safety checks (extinguisher travel distance, mounting height, obstruction; exit
    signs at doors and their visibility) with pass / fail / cannot decide per asset."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from splatscan.checks.run import CheckParams, read_checks, run_checks

    params = CheckParams(rules=tuple(str(r) for r in rules or ()), cell_m=cell)
    with Progress(TextColumn("checks"), BarColumn(), TextColumn("{task.fields[msg]}"), TimeElapsedColumn()) as bars:
        task = bars.add_task("checks", total=1.0, msg="")
        run_checks(scan, result, params, lambda f, m="": bars.update(task, completed=f, msg=m), write_to=out)
    dest = out or result
    doc = read_checks(dest)
    t = Table(title=f"{doc['scan']}: {len(doc['rules'])} rules")
    for col in ("rule", "source", "status", "pass", "fail", "cannot decide"):
        t.add_column(col, justify="right" if col in ("pass", "fail", "cannot decide") else "left")
    colour = {"pass": "green", "fail": "red", "cannot_decide": "yellow"}
    for r in doc["rules"]:
        c = r["counts"]
        t.add_row(r["id"], f"{r['source']['standard']}", f"[{colour[r['status']]}]{r['status'].replace('_', ' ')}[/]",
                  str(c["pass"]), str(c["fail"]), str(c["cannot_decide"]))
    console = Console()
    console.print(t)
    for r in doc["rules"]:
        for st in r.get("storeys", []):
            console.print(f"{r['id']} {st['storey']}: {st['uncovered_m2']:.1f} m² of {st['walkable_m2']:.1f} m² "
                          f"walkable beyond the travel distance ({100 * (st['uncovered_share'] or 0):.1f}%), "
                          f"heat map {Path(dest) / st.get('heatmap', '')}")
    console.print(f"checks: {Path(dest) / 'checks.json'}\nfloor plan of failures: {Path(dest) / doc['floorplan']}")
