"""``splatscan synth``: procedural indoor scans with exact ground truth."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from splatscan.cli.app import app

if TYPE_CHECKING:
    from rich.console import Console

    from splatscan.synthetic.rescan import RescanPlan


@app.command()
def synth(
    out: Path = typer.Option(..., "--out", help="Scan directory to create."),
    preset: str = typer.Option("corridor", help="corridor (Cory 3rd Floor, 8 classes), office (Cory 307, 29 classes), "
                               "offices (a corridor with 3-6 enclosed offices, 29 classes) or storeys (two storeys "
                               "joined by a stairwell, 2-3 rooms each, 29 classes)."),
    size: str = typer.Option("small", help="tiny | small (~160 views, 192 px) | medium (~800, 384 px) | "
                             "full (paper scale, 768 px)."),
    seed: int = typer.Option(0, help="Seed of the layout, trajectory, Gaussians and detector noise."),
    noise: str = typer.Option("paper", help="Simulated detector strength: clean | paper | harsh."),
    artifacts: str = typer.Option("none", help="Artifacts of a trained 3DGS in the Gaussians: none | trained "
                                  "(floaters, haze, doubled surfaces, oversized blobs, fringes at realistic rates) | "
                                  "fitted (refitted to a splat the project's trainer made: a coarse surface under "
                                  "a thick shell) | heavy (a stress level); docs/artifacts.md."),
    overwrite: bool = typer.Option(False, help="Write into a folder that already holds a scan."),
    resume: bool = typer.Option(False, help="Continue an interrupted synthesis in --out (the same arguments): the "
                                "splat and the views already written are kept, the rest rendered; a finished "
                                "scan is left as it is."),
    contact_sheet: bool = typer.Option(True, help="Write contact_sheet.png (RGB, gt masks, noisy masks)."),
    rescan_of: Path = typer.Option(None, "--rescan-of", help="A synthetic scan to capture again: the same building "
                                   "(its preset and size; --preset/--size are ignored), a new flight, a random "
                                   "similarity frame and the --changes, listed in gt/changes.json (docs/rescans.md)."),
    changes: str = typer.Option("", "--changes", help="With --rescan-of: "
                                "moved=N,moved_room=N,removed=N,added=N,swapped=N (moved_room: to another room)."),
    violations: str = typer.Option("", "--violations", help="Plant inspection-check violations: "
                                   "mounting=N,travel=N,sign=N,obstruction=N (travel: corridor preset, 0 or 1); "
                                   "writes gt/violations.json (docs/checks.md)."),
    design: str = typer.Option("", "--design", help="Write the as-designed model gt/design.ifc with planted "
                               "deviations missing=N,displaced=N,other=N,extra=N[,unseen=N] and "
                               "gt/design_deviations.json (docs/design-check.md)."),
) -> None:
    """Generate a synthetic scan: views, COLMAP model, Gaussians, noisy masks and gt/."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from splatscan.synthetic import generate_scan

    console = Console()
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeElapsedColumn(), console=console, transient=True) as bar:
        task = bar.add_task("synth", total=1.0)
        if changes and rescan_of is None:
            from splatscan.errors import InputError

            raise InputError("--changes needs --rescan-of SCAN (the scan to capture again)")
        design_spec = None
        if design:
            from splatscan.design.truth import parse_design_spec

            design_spec = parse_design_spec(design)
        plan = None
        if rescan_of is not None:
            from splatscan.synthetic.rescan import parse_changes, plan_rescan

            bar.update(task, description="planning the re-scan")
            plan = plan_rescan(rescan_of, parse_changes(changes), seed)
            preset, size = plan.base_meta["preset"], plan.base_meta["size"]
        summary = generate_scan(out, preset=preset, size=size, seed=seed, noise=noise, overwrite=overwrite,
                                artifacts=artifacts, rescan=plan, violations=violations or None,
                                contact_sheet=contact_sheet, resume=resume,
                                progress=lambda f, m="": bar.update(task, completed=f, description=m or "synth"))
        if design_spec is not None:
            from splatscan.design.truth import write_design_truth

            bar.update(task, description="writing the design model")
            summary["design"] = write_design_truth(out, design_spec, seed)
    _print_summary(console, summary, artifacts, plan, contact_sheet)


def _print_summary(console: Console, summary: dict, artifacts: str, plan: RescanPlan | None,
                   contact_sheet: bool) -> None:
    """What ``synth`` made: the scan's numbers, the design model and the re-scan's changes, the
    objects per class."""
    from rich.table import Table

    t = Table(title=f"{summary['name']} -> {summary['scan']}", show_header=False)
    t.add_column(style="bold")
    t.add_column()
    t.add_row("views", f"{summary['views']} ({summary['frames']} timesteps x 8, {summary['image_size']} px), "
                       f"{summary['test_views']} test views")
    t.add_row("trajectory", f"{summary['path_length_m']:.1f} m, {summary['mean_step_m']:.2f} m per step")
    t.add_row("objects", f"{summary['objects']} ({summary['objects_seen']} seen)")
    t.add_row("gaussians", f"{summary['gaussians']:,} ({summary['floaters']:,} floaters)")
    if summary["artifacts_added"]:
        added = ", ".join(f"{v:,} {k}" for k, v in summary["artifacts_added"].items())
        t.add_row("artifacts", f"'{artifacts}': {added}")
    t.add_row("masks", f"{summary['masks']} noisy masks for {summary['gt_instances']} true instances "
                       f"(noise '{summary['noise']}')")
    t.add_row("miss rate", f"{summary['miss_rate']:.1%}")
    t.add_row("false positives", f"{summary['false_positive_rate']:.1%} of masks "
                                 f"({summary['false_positives_per_view']:.2f} per view)")
    t.add_row("label confusions", f"{summary['confusion_rate']:.1%} of detections")
    t.add_row("time", ", ".join(f"{k} {v:.1f}s" for k, v in summary["timings_s"].items()))
    console.print(t)
    if "design" in summary:
        console.print(f"design model gt/design.ifc: {summary['design']['elements']} elements, planted "
                      + ", ".join(f"{k} {v}" for k, v in summary["design"]["planted"].items()))
    if plan is not None:
        from collections import Counter

        counts = Counter(r["class"] for r in plan.records)
        console.print(f"re-scan of {plan.base_name}: " + ", ".join(f"{k} {counts.get(k, 0)}" for k in
                      ("unchanged", "moved", "removed", "added", "swapped"))
                      + f"; frame scale {plan.frame_scale:.3f}; gt/changes.json")
        if plan.trajectory.get("changes_not_placed"):
            console.print(f"[yellow]could not place: {plan.trajectory['changes_not_placed']}[/yellow]")
    per = Table(title="objects per class")
    per.add_column("class")
    per.add_column("objects", justify="right")
    for c, k in summary["objects_per_class"].items():
        per.add_row(c, str(k))
    console.print(per)
    if contact_sheet:
        console.print(f"contact sheet: {Path(summary['scan']) / 'contact_sheet.png'}")
