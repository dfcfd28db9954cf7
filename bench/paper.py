"""The paper's Tables 4-7 on synthetic scans (same as `splatscan bench paper`).

    python bench/paper.py --preset corridor --size small --seeds 0,1 [--out DIR]

Writes DIR (default bench/results/paper_<preset>_<size>/) with paper.md, figures and per-seed
results, copies the JSON to bench/results/paper.json and prints the tables (ours against GAGA
and the per-view baseline, measured in the same process).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _results import write_json  # noqa: E402

from splatscan.evaluate.paper import PaperBenchParams, parse_seeds, run_paper_bench
from splatscan.evaluate.tables import ABLATION_STEPS
from splatscan.synthetic.scenes import PRESETS  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="corridor", choices=list(PRESETS))
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--ablations", default=",".join(ABLATION_STEPS), help="comma-separated steps, or ''")
    ap.add_argument("--no-gaga", action="store_true")
    ap.add_argument("--noise", default="paper", choices=["clean", "paper", "harsh"])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    results = Path(__file__).resolve().parent / "results"
    out = args.out or results / f"paper_{args.preset}_{args.size}"
    params = PaperBenchParams(preset=args.preset, size=args.size, seeds=parse_seeds(args.seeds),
                              ablations=tuple(s for s in args.ablations.split(",") if s), with_gaga=not args.no_gaga,
                              noise=args.noise)
    doc = run_paper_bench(out, params)
    results.mkdir(parents=True, exist_ok=True)
    write_json(results / "paper.json", doc, indent=1)
    if (out / "paper.md").is_file():
        shutil.copyfile(out / "paper.md", results / "paper.md")
    print((out / "paper.md").read_text())


if __name__ == "__main__":
    main()
