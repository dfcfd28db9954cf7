"""The depth pass rendered only where 2A reads it (the tiles under each view's masks) against
the full render, on the same views in the same run, checking that the tiles agree bit for bit.

    python bench/depth_tiles.py --scan SCAN [--views 200] [--clean on]

Writes bench/results/depth_tiles.json (wall and CPU seconds of each pass, their ratio, the
share of tiles rendered, the views used) and prints a table. Both passes render from the same
prepared splat (cleaned as the default codebook cleans it, with --clean on), so the ratio is
the rendering alone.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))

from splatscan.render import rasterize_batch  # noqa: E402
from splatscan.render.depth_tiles import mask_tiles  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402
from splatscan.scene.cleaning import CleanParams, surface_gaussians  # noqa: E402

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
        keep, _ = surface_gaussians(scene, CleanParams())
        scene = scene.subset(keep)
    tiles = [mask_tiles([m.bbox for m in scan.read_masks(v).masks], c.width, c.height, args.window // 2)
             for v, c in zip(views, cams)]
    list(rasterize_batch(scene, cams[:2], outputs=("median_depth",), backend="cpu"))  # compile the kernels
    list(rasterize_batch(scene, cams[:2], outputs=("median_depth",), backend="cpu", tiles=tiles[:2]))
    full, full_wall, full_cpu = timed(lambda: list(rasterize_batch(scene, cams, outputs=("median_depth",),
                                                                   backend="cpu")))
    part, part_wall, part_cpu = timed(lambda: list(rasterize_batch(scene, cams, outputs=("median_depth",),
                                                                   backend="cpu", tiles=tiles)))
    same = True
    for f, p, t in zip(full, part, tiles):
        keep = np.repeat(np.repeat(t, 16, axis=0), 16, axis=1)[:f["median_depth"].shape[0], :f["median_depth"].shape[1]]
        same &= bool(np.array_equal(f["median_depth"][keep], p["median_depth"][keep], equal_nan=True))
    share = float(sum(t.sum() for t in tiles) / sum(t.size for t in tiles))
    doc = {"scan": str(args.scan), "views": len(views), "image": [cams[0].width, cams[0].height],
           "gaussians": len(scene), "clean": args.clean, "tile_share": round(share, 4),
           "full": {"wall_s": round(full_wall, 2), "cpu_s": round(full_cpu, 2)},
           "tiles": {"wall_s": round(part_wall, 2), "cpu_s": round(part_cpu, 2)},
           "speedup_wall": round(full_wall / part_wall, 3), "speedup_cpu": round(full_cpu / part_cpu, 3),
           "bit_identical_on_tiles": same,
           "peak_rss_gib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20, 3)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1))
    print(f"{'pass':<8} {'wall s':>8} {'cpu s':>8}\n{'full':<8} {full_wall:>8.1f} {full_cpu:>8.1f}\n"
          f"{'tiles':<8} {part_wall:>8.1f} {part_cpu:>8.1f}\nspeed-up {doc['speedup_wall']:.2f}x wall, "
          f"{doc['speedup_cpu']:.2f}x CPU; {100 * share:.1f} % of the tiles; bit-identical there: {same}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
