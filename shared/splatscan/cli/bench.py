"""``splatscan bench ...``: quality benchmarks. Other modules may add commands to ``bench_app``."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app

bench_app = typer.Typer(help="Benchmarks that reproduce the paper's tables on synthetic scans.", no_args_is_help=True)
app.add_typer(bench_app, name="bench")


@bench_app.command("paper")
def paper(
    out: Path = typer.Option(..., "--out", help="folder for scans, results, tables and figures"),
    preset: str = typer.Option("corridor", help="synthetic preset: corridor | office | offices | storeys"),
    size: str = typer.Option("medium", help="synthetic size: small | medium (| full where the generator has it)"),
    seeds: str = typer.Option("0,1,2", help="comma-separated seeds; each gets a fresh scan"),
    ablations: str = typer.Option("all", help="comma-separated steps to ablate (depth,semantic,filter1,spatial,"
                                  "filter2,object_filter,outliers), 'all' or 'none'"),
    gaga: bool = typer.Option(True, help="run the GAGA baseline"),
    noise: str = typer.Option("paper", help="synthetic detector noise: clean | paper | harsh"),
    variant: list[str] = typer.Option([], "--variant", help="an extra run of ours with other codebook parameters, "
                                      "NAME:key=value[,key=value]; repeatable (e.g. sep:separate_in_view=on)"),
    codebook_preset: str = typer.Option("paper", "--codebook-preset", help="the codebook preset of every run: paper "
                                        "(the paper's method exactly, for its tables) | default (ours as shipped)"),
    set_: list[str] = typer.Option([], "--set", help="a codebook parameter for every run of ours (ablations and "
                                   "variants too), key=value; repeatable"),
) -> None:
    """Ours, GAGA, the per-view baseline and every ablation on fresh synthetic seeds: the paper's
    Tables 4-7 (OUT/paper.md, OUT/paper.json), the temporal F1 plot and qualitative PNGs."""
    from rich.console import Console

    from splatscan.errors import InputError
    from splatscan.evaluate.paper import PaperBenchParams, parse_seeds, parse_variant, run_paper_bench
    from splatscan.evaluate.tables import ABLATION_STEPS
    from splatscan.synthetic.scenes import PRESETS

    if preset not in PRESETS:
        raise InputError(f"--preset: '{preset}' is not one of {', '.join(PRESETS)}")
    steps = {"all": ABLATION_STEPS, "none": ()}.get(ablations)
    if steps is None:
        steps = tuple(s.strip() for s in ablations.split(",") if s.strip())
        bad = [s for s in steps if s not in ABLATION_STEPS]
        if bad:
            raise InputError(f"--ablations: unknown step(s) {bad}; choose from {list(ABLATION_STEPS)}")
    variants = tuple(parse_variant(v) for v in variant)
    if len({n for n, _ in variants}) != len(variants):
        raise InputError("--variant: each variant needs its own name")
    from splatscan.codebook.build import CodebookParams

    sets: list[tuple[str, str]] = []
    for item in set_:
        if "=" not in item:
            raise InputError(f"--set {item}: expected key=value")
        key, value = item.split("=", 1)
        sets.append((key.strip(), value.strip()))
    CodebookParams.from_overrides(CodebookParams.from_preset(codebook_preset), **dict(sets))  # fail before work
    params = PaperBenchParams(preset=preset, size=size, seeds=parse_seeds(seeds), ablations=steps, with_gaga=gaga,
                              noise=noise, variants=variants, codebook_preset=codebook_preset,
                              codebook_set=tuple(sets))
    console = Console()
    run_paper_bench(out, params, log=lambda msg: console.print(msg, highlight=False))
    print((out / "paper.md").read_text())  # plain markdown: wide tables stay readable and copyable
