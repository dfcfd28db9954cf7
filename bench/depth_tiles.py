"""The depth pass rendered only where 2A reads it (the tiles under each view's masks) and
stopped at each pixel's median, against the full render composited to T_min, on the same views
in the same run, checking that the median depths agree bit for bit.

    python bench/depth_tiles.py --scan SCAN [--views 200] [--clean on]

Writes bench/results/depth_tiles.json (wall and CPU seconds of each pass: ``full_composite``
(every pixel composited to T_min, the baseline), ``full`` (median-only: a pixel stops once its
transmittance is under 0.5), ``tiles_composite`` and ``tiles``; their ratios, the share of
tiles rendered, the views used) and prints a table. Both passes render from the same
prepared splat (cleaned as the default codebook cleans it, with --clean on), so the ratio is
the rendering alone.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
from _results import write_json  # noqa: E402

from splatscan.render import rasterize_batch  # noqa: E402
from splatscan.render.depth_tiles import mask_tiles  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402
from splatscan.scene.cleaning import CleanParams, flight_path, surface_gaussians  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "depth_tiles.json"


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scan", type=Path, required=True)
    ap.add_argument("--views", type=int, default=200, help="views with masks to render (evenly spread)")
    ap.add_argument("--clean", default="on", choices=["on", "off"])
    ap.add_argument("--window", type=int, default=7, help="the 2A window (its half is the halo)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    scan = ScanDir(args.scan)
    views = [v for v in scan.view_names if scan.has_masks(v)]
    pick = np.linspace(0, len(views) - 1, min(args.views, len(views))).round().astype(int)
    views = [views[i] for i in sorted(set(pick))]
    cams = [scan.cameras[v] for v in views]
    scene = scan.gaussians()
    if args.clean == "on":
        keep, _ = surface_gaussians(scene, CleanParams(), flight_path(scan.cameras))
        scene = scene.subset(keep)
    tiles = [mask_tiles([m.bbox for m in scan.read_masks(v).masks], c.width, c.height, args.window // 2)
             for v, c in zip(views, cams, strict=False)]
    # the baseline: the same kernel compositing every pixel to T_min (asking for alpha too
    # turns off the median-only early stop), the depth pass as it ran before that stop
    passes = {"full_composite": (("median_depth", "alpha"), None), "full": (("median_depth",), None),
              "tiles_composite": (("median_depth", "alpha"), tiles), "tiles": (("median_depth",), tiles)}
    for outputs, t in passes.values():  # compile the kernels
        list(rasterize_batch(scene, cams[:2], outputs=outputs, backend="cpu", tiles=None if t is None else t[:2]))
    results, timing = {}, {}
    for name, (outputs, t) in passes.items():
        results[name], wall, cpu = timed(lambda outputs=outputs, t=t: list(
            rasterize_batch(scene, cams, outputs=outputs, backend="cpu", tiles=t)))
        timing[name] = {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2)}
        print(f"{name}: {wall:.1f} s wall", flush=True)
    same = True
    for i, t in enumerate(tiles):
        ref = results["full_composite"][i]["median_depth"]
        keep = np.repeat(np.repeat(t, 16, axis=0), 16, axis=1)[:ref.shape[0], :ref.shape[1]]
        same &= bool(np.array_equal(ref, results["full"][i]["median_depth"], equal_nan=True))
        for name in ("tiles_composite", "tiles"):
            same &= bool(np.array_equal(ref[keep], results[name][i]["median_depth"][keep], equal_nan=True))
    share = float(sum(t.sum() for t in tiles) / sum(t.size for t in tiles))

    def ratio(a, b, key):
        return round(timing[a][key] / timing[b][key], 3)

    doc = {"scan": str(args.scan), "views": len(views), "image": [cams[0].width, cams[0].height],
           "gaussians": len(scene), "clean": args.clean, "tile_share": round(share, 4), **timing,
           "speedup_wall": ratio("full", "tiles", "wall_s"), "speedup_cpu": ratio("full", "tiles", "cpu_s"),
           "median_stop_speedup_wall": {"full": ratio("full_composite", "full", "wall_s"),
                                        "tiles": ratio("tiles_composite", "tiles", "wall_s")},
           "speedup_over_baseline_wall": ratio("full_composite", "tiles", "wall_s"),
           "speedup_over_baseline_cpu": ratio("full_composite", "tiles", "cpu_s"),
           "bit_identical_on_tiles": same,
           "peak_rss_gib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20, 3)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out, doc, indent=1)
    print(f"{'pass':<16} {'wall s':>8} {'cpu s':>8} {'vs full_composite':>18}")
    for name, t in timing.items():
        print(f"{name:<16} {t['wall_s']:>8.1f} {t['cpu_s']:>8.1f} {ratio('full_composite', name, 'wall_s'):>17.2f}x")
    print(f"{100 * share:.1f} % of the tiles; median depth bit-identical to full_composite (tiles: there): {same}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
