"""The register's floor against the true floors: every preset and size of the generator, and
the dense office with its floor mostly hidden (no floor under the furniture, a tenth of it
left between: the desk tops outnumber it, as in a trained splat of a working office).

    python bench/floor.py --presets corridor,office,offices,storeys,dense-office --sizes tiny,small --seeds 0,1,2

Only the splat and the cameras are made (no images): the frame and the storeys are found on
them exactly as the register stage does. Writes bench/results/floor.json ("runs", "criteria":
every storey's floor within 5 cm, every object in a storey) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))

from splatscan.register.frame import SurfaceSamples, find_frame  # noqa: E402
from splatscan.register.params import RegisterParams  # noqa: E402
from splatscan.register.rooms import find_storeys, storey_at  # noqa: E402
from splatscan.synthetic.artifacts import floor_mostly_hidden  # noqa: E402
from splatscan.synthetic.gaussians import GaussianConfig, sample_gaussians  # noqa: E402
from splatscan.synthetic.scenes import build_scene  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "floor.json"
MAX_ERROR_M = 0.05




def run_one(preset: str, size: str, seed: int, hidden: bool) -> dict:
    t0 = time.perf_counter()
    scene = build_scene(preset, size, seed)
    spec = scene.size
    g, g_obj = sample_gaussians(scene, GaussianConfig(spacing=spec.gaussian_spacing,
                                                      floater_fraction=spec.floater_fraction),
                                np.random.default_rng([seed, 5]))
    if hidden:
        g = floor_mostly_hidden(scene, g, g_obj)
    t1 = time.perf_counter()
    frame, samples, centres = find_frame(g, {c.name: c for c in scene.cameras}, RegisterParams(), synthetic=True)
    samples_b = SurfaceSamples(samples.rows, frame.to_building(samples.means),
                               samples.normals @ (frame.matrix[:3, :3] / frame.scale).T,
                               samples.areas * frame.scale ** 2)
    storeys = find_storeys(samples_b, frame.to_building(centres), RegisterParams().min_storey_height_m)
    t2 = time.perf_counter()
    true = [float(s.elevation) for s in scene.storeys]
    found = [float(s.elevation) for s in storeys]
    errors = [abs(a - b) for a, b in zip(found, true, strict=False)] if len(found) == len(true) else None
    z = [0.5 * (scene.caster.prims[o.prims][:, 3].min() + scene.caster.prims[o.prims][:, 6].max())
         for o in scene.objects if o.prims]
    without = sum(1 for v in z if storey_at(float(v), storeys) is None)
    return {"preset": preset, "size": size, "seed": seed, "floor_hidden": hidden, "gaussians": len(g),
            "objects": len(z), "true_floors": true, "found_floors": found,
            "frame_floor_offset_m": round(float(-frame.matrix[2, 3]), 4),
            "max_error_m": round(max(errors), 4) if errors else None, "objects_without_storey": without,
            "chosen": [s.floor.get("chosen") for s in storeys],
            "timings_s": {"splat": round(t1 - t0, 2), "floor_and_storeys": round(t2 - t1, 2)}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", default="corridor,office,offices,storeys,dense-office")
    ap.add_argument("--sizes", default="tiny,small")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    runs = []
    for size in args.sizes.split(","):
        for preset in args.presets.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                for hidden in ((False, True) if preset == "dense-office" else (False,)):
                    r = run_one(preset, size, seed, hidden)
                    runs.append(r)
                    print(f"{preset:<13} {size:<6} s{seed} {'hidden floor' if hidden else '':<12} "
                          f"true {r['true_floors']} found {r['found_floors']} err {r['max_error_m']} "
                          f"without storey {r['objects_without_storey']} [{sum(r['timings_s'].values()):.1f} s]",
                          flush=True)
    ok_floor = all(r["max_error_m"] is not None and r["max_error_m"] <= MAX_ERROR_M for r in runs)
    ok_storey = all(r["objects_without_storey"] == 0 for r in runs if len(r["true_floors"]) == 1)
    criteria = [{"metric": "every storey's floor within 5 cm of the true floor", "met": ok_floor,
                 "worst_m": max((r["max_error_m"] for r in runs if r["max_error_m"] is not None), default=None),
                 "storey_count_wrong": sum(1 for r in runs if r["max_error_m"] is None)},
                {"metric": "no object of a one-storey scan without a storey", "met": ok_storey}]
    doc = {"bench": "floor", "presets": args.presets, "sizes": args.sizes, "seeds": args.seeds,
           "criteria": criteria, "runs": runs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1))
    for c in criteria:
        print(f"{c['metric']}: {'met' if c['met'] else 'NOT met'}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
