"""The artifact model refitted to splats an optimiser made (``bench/trained_splat.py``'s).

    python bench/fit_artifacts.py --work /tmp/splatscan-bench-trained \\
        --fit corridor-medium-s0 --check office-medium-s0

For each ``--fit`` scan: the statistics of its trained splat (``NAME+trained/gaussians.ply``)
against its surface splat's opaque Gaussians, and the ``ArtifactSpec`` whose splat, made from
the surface splat by ``add_artifacts``, measures the same (``splatscan.synthetic.artifact_fit``).
Each fitted spec is then applied to every ``--check`` scan, which it was not fitted on, and its
residual there reported beside the old ``trained`` level's (the Gaussian count, which is the
training's budget rather than an artifact rate, is the checked scan's own). Writes
bench/results/artifact_fit.json and prints a table of the distance bands.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import write_json  # noqa: E402

from splatscan.evaluate.splat_artifacts import splat_artifact_stats  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402
from splatscan.synthetic.artifact_fit import fit_artifacts, modelled_stats, residual, with_count  # noqa: E402
from splatscan.synthetic.artifacts import SURFACE_OPACITY, ArtifactSpec, artifact_spec  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "artifact_fit.json"


class Pair:
    """A scan's surface splat and the figures of its trained sibling."""

    def __init__(self, work: Path, name: str) -> None:
        self.name = name
        self.scan = ScanDir(work / name)
        trained = work / f"{name}+trained" / "gaussians.ply"
        if not trained.is_file():
            raise SystemExit(f"{trained}: no trained splat; run bench/trained_splat.py on {name} first")
        self.surface = self.scan.gaussians()
        points = self.surface.means[self.surface.opacities >= SURFACE_OPACITY]
        self.centres = np.array([c.center for c in self.scan.cameras.values()])
        self.measured = splat_artifact_stats(ScanDir(trained.parent).gaussians(), points, self.centres)

    def model(self, spec: ArtifactSpec) -> dict:
        return modelled_stats(self.surface, self.centres, spec)

    def residual(self, stats: dict) -> float:
        return residual(stats, self.measured)


def band_row(stats: dict) -> str:
    return " ".join(f"{100 * v:6.1f}" for v in stats["by_distance"].values()) + \
        f" | {100 * stats['free_space_near_camera']['<1m']:5.2f} {100 * stats['haze']:5.2f} " \
        f"{100 * (stats['size_m']['on_surface'] or {}).get('p50', 0):5.1f} {stats['gaussians']:>8}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-bench-trained"))
    ap.add_argument("--fit", default="corridor-medium-s0", help="scan names to fit on (comma-separated)")
    ap.add_argument("--check", default="office-medium-s0", help="scan names to check each fit on")
    ap.add_argument("--evaluations", type=int, default=80)
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args()
    fits, checks = [], []
    pairs = {n: Pair(args.work, n) for n in {*args.fit.split(","), *args.check.split(",")} if n}
    for name in args.fit.split(","):
        pair, t0 = pairs[name], time.perf_counter()
        fit = fit_artifacts(pair.surface, pair.centres, pair.measured, max_evaluations=args.evaluations,
                            progress=lambda i, e, n=name: print(f"  fit {n}: {i} evaluations, residual {e:.4f}",
                                                                flush=True) if i % 10 == 0 else None)
        fits.append({"scan": name, **fit.to_dict(), "seconds": round(time.perf_counter() - t0, 1),
                     "old_model_residual": round(pair.residual(pair.model(artifact_spec("trained"))), 5)})
        for other in (n for n in args.check.split(",") if n and n != name):
            o = pairs[other]
            stats = o.model(with_count(fit.spec, o.surface, int(o.measured["gaussians"])))
            checks.append({"fitted_on": name, "scan": other, "residual": round(o.residual(stats), 5),
                           "old_model_residual": round(o.residual(o.model(artifact_spec("trained"))), 5),
                           "stats": stats, "measured": o.measured})
    write_json(args.results, {"benchmark": "artifact_fit", "date_utc": time.strftime("%Y-%m-%d", time.gmtime()),
                              "machine": f"{os.uname().machine}, {os.cpu_count()} cores", "fits": fits,
                              "checks": checks})
    bands = " ".join(f"{k:>6}" for k in next(iter(pairs.values())).measured["by_distance"])
    print(f"\n{'splat':<40} {bands} | free<1m  haze  size        n")
    for f in fits:
        print(f"{f['scan'] + ' trained (measured)':<40} {band_row(f['target'])}")
        print(f"{'  fitted model':<40} {band_row(f['stats'])}   residual {f['residual']:.4f} "
              f"(old trained level {f['old_model_residual']:.4f})")
    for c in checks:
        print(f"{c['scan'] + ' trained (measured)':<40} {band_row(c['measured'])}")
        print(f"{'  model fitted on ' + c['fitted_on']:<40} {band_row(c['stats'])}   residual {c['residual']:.4f} "
              f"(old trained level {c['old_model_residual']:.4f})")
    for f in fits:
        spec = f["spec"]
        print(f"\nfitted on {f['scan']}: " + ", ".join(f"{k}={v}" for k, v in spec.items() if k != "name"))


if __name__ == "__main__":
    main()
