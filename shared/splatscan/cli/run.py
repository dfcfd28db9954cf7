"""`splatscan run VIDEO|SCAN|--demo`: the whole pipeline in this process (no servers), with
progress bars; prints the inventory (and metrics with ground truth) and writes an HTML report."""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer

from splatscan.cli.app import app


def _parse_params(items: list[str]) -> dict[str, dict]:
    from splatscan.errors import InputError

    out: dict[str, dict] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        stage, dot, name = key.partition(".")
        if not sep or not dot or not name:
            raise InputError(f"--param {item!r}: expected STAGE.NAME=VALUE, e.g. codebook.tau_object=0.7")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        out.setdefault(stage, {})[name] = value
    return out


def _print_inventory(console, assets, classes: list[str], limit: int = 25) -> None:
    from collections import Counter

    from rich.table import Table

    counts = Counter(a.label for a in assets)
    t = Table(title=f"Asset inventory: {len(assets)} assets")
    for col in ("class", "assets"):
        t.add_column(col, justify="right" if col == "assets" else "left")
    for c in classes:
        t.add_row(c, str(counts.get(c, 0)))
    console.print(t)
    t = Table(title=f"Top {min(limit, len(assets))} assets by confidence")
    for col in ("id", "label", "confidence", "centre x, y, z (m)", "views"):
        t.add_column(col)
    for a in sorted(assets, key=lambda a: -a.confidence)[:limit]:
        t.add_row(str(a.object_id), a.label, f"{a.confidence:.3f}", ", ".join(f"{v:.2f}" for v in a.center),
                  str(len({s.view for s in a.sightings})))
    console.print(t)


@app.command()
def run(source: Path = typer.Argument(None, help="a 360° video, a folder of frames, or a scan directory"),
        demo: bool = typer.Option(False, "--demo",
                                  help="generate a small synthetic scan and use the simulated detector"),
        out: Path = typer.Option(None, "--out", "-o",
                                 help="work folder (default: ./splatscan-run or ./splatscan-demo)"),
        first: str = typer.Option(None, "--from", help="first stage (default: the first one not yet done)"),
        last: str = typer.Option("evaluation", "--to", help="last stage"),
        detector: str = typer.Option(None, "--detector",
                                     help="owlv2-sam or simulated (default: simulated with --demo)"),
        param: list[str] = typer.Option([], "--param", "-p", help="STAGE.NAME=VALUE, e.g. codebook.tau_object=0.7"),
        preset: str = typer.Option("corridor", help="--demo: synthetic scene preset"),
        size: str = typer.Option("small", help="--demo: synthetic scene size (tiny, small, …)"),
        seed: int = typer.Option(0, help="--demo: scene seed"),
        report: Path = typer.Option(None, help="HTML report path (default: OUT/report.html)"),
        shards: str = typer.Option(None, "--shards", help="K | auto: the codebook in K shards (docs/shards.md); "
                                   "= -p codebook.shards=K")) -> None:
    """Run the pipeline end to end in this process and write OUT/result, OUT/report.html."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from splatscan import inventory, pipeline
    from splatscan.errors import InputError
    from splatscan.report import build_report, metrics_summary

    console = Console()
    if demo == (source is not None):
        raise InputError("give either a SOURCE (video, frames folder or scan directory) or --demo")
    out = Path(out or ("splatscan-demo" if demo else "splatscan-run"))
    params = _parse_params(param)
    if shards is not None:
        params.setdefault("codebook", {})["shards"] = shards
    scan_root, result = out / "scan", out / "result"
    video = None
    if demo:
        from splatscan.synthetic import generate_scan

        if not (scan_root / "scan.json").is_file():
            with console.status(f"generating a synthetic {preset}/{size} scan in {scan_root}"):
                generate_scan(scan_root, preset, size, seed, "paper")
        first = first or "detection"
        params.setdefault("detection", {}).setdefault("detector", detector or "simulated")
        params["detection"].setdefault("overwrite", True)
    elif (source / "scan.json").is_file():
        scan_root = source
    else:
        video = source
    if detector and not demo:
        params.setdefault("detection", {})["detector"] = detector

    timings: dict[str, float] = {}
    with Progress(TextColumn("{task.description:<15}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                  TimeElapsedColumn(), TextColumn("{task.fields[msg]}"), console=console) as bars:
        def progress_for(stage: str):
            task = bars.add_task(stage, total=1.0, msg="")

            def update(fraction: float, message: str = "") -> None:
                bars.update(task, completed=fraction, msg=message[:60])
            return update

        t0 = time.perf_counter()
        outcomes = pipeline.run_pipeline(scan_root, result, source=video, first=first, last=last,
                                         params=params, progress_for=progress_for)
    for o in outcomes:
        timings[o.stage] = o.seconds
    console.print(f"pipeline finished in {time.perf_counter() - t0:.1f} s: "
                  + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()))
    if not (result / "codebook.json").is_file():
        console.print(f"no codebook result yet (stopped after '{last}'); scan at {scan_root}")
        return
    from splatscan.scene import ScanDir

    assets = inventory.read_inventory(result)
    _print_inventory(console, assets, ScanDir(scan_root).classes)
    (out / "inventory.csv").write_text(inventory.to_csv(assets))
    metrics = None
    if (result / "metrics.json").is_file():
        metrics = json.loads((result / "metrics.json").read_text())
        from rich.table import Table

        t = Table(title="Metrics against ground truth")
        t.add_column("metric")
        t.add_column("value", justify="right")
        for k, v in metrics_summary(metrics):
            t.add_row(k, f"{v:.3f}")
        console.print(t)
    report = build_report(scan_root, result, report or out / "report.html", metrics=metrics, timings=timings)
    console.print(f"report: {report.resolve()}\ninventory: {(out / 'inventory.csv').resolve()}")
    from splatscan.register.model import has_register

    if has_register(result):
        from splatscan.compare.exports import export
        from splatscan.register.exports import FORMATS

        exports = out / "exports"
        for f in FORMATS.values():
            export(f.name, scan_root, result, exports / (f"register{f.suffix}" if f.suffix else f.name))
        console.print(f"exports ({', '.join(FORMATS)}): {exports.resolve()}")
    if not assets:
        raise InputError("the codebook found no assets")
