"""The scan a codebook benchmark runs on: --scan SCAN, or a synthetic one (--preset, --size,
--seed) generated once under --work. Shared by bench/codebook.py and bench/robustness.py."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_scan_arguments(ap: argparse.ArgumentParser, *, seed: int, work: str) -> None:
    ap.add_argument("--scan", type=Path, help="an existing scan (else a synthetic one is generated)")
    ap.add_argument("--preset", default="corridor")
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seed", type=int, default=seed)
    ap.add_argument("--work", type=Path, default=Path(work))


def scan_from_arguments(args: argparse.Namespace) -> Path:
    if args.scan is not None:
        return args.scan
    from splatscan.synthetic.generate import generate_scan

    root = args.work / f"{args.preset}-{args.size}-s{args.seed}"
    if not synthesis_complete(root):
        generate_scan(root, preset=args.preset, size=args.size, seed=args.seed, contact_sheet=False, resume=True)
    return root


def synthesis_complete(root: Path) -> bool:
    """Whether ROOT holds a finished synthetic scan; an interrupted one (scan.json is written
    first, synth_summary.json last) is removed, to be generated again, unless its journal lets
    ``generate_scan(..., resume=True)`` continue it."""
    from splatscan.synthetic.generate import JOURNAL

    if (root / JOURNAL).is_file():
        print(f"{root}: an unfinished synthesis: resuming it", flush=True)
        return False
    if (root / "synth_summary.json").is_file():
        return True
    if root.exists():
        import shutil

        print(f"{root}: an unfinished synthesis (no synth_summary.json): generating it again", flush=True)
        shutil.rmtree(root)
    return False
