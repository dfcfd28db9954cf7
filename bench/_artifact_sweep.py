"""``bench/robustness.py --sweep``: the artifact model's parameters over a grid, one row per cell.

Each cell is the ``trained`` level (or the one it names) with some parameters changed (``CELLS``): where floaters sit
(uniform in volume, uniform in distance, crowding the lens), their opacity (up to 0.8), size and
share, haze opacity and share, the doubled layer's offset and share, and corners that combine the
worst of each. ``bench/robustness.py`` adds each cell's artifacts as it adds a level's
(``with_artifacts``) and runs the default codebook on every cell's splat (its own depth), the
per-view detector once per scan; the worst cell is the one with the lowest F1. Each cell's splat
is also rendered into evenly spread views and compared with their images: a cell whose splat
renders them more than PLAUSIBLE_PSNR_DROP_DB worse than the surface splat is one no optimiser
converges to (its artifacts would show in every frame), and the worst plausible cell is named
beside the worst cell.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from splatscan.synthetic.artifacts import LEVELS, ArtifactSpec

_LENS_OPAQUE = dict(floater_placement="lens", floater_opacity=(0.05, 0.8), floaters=0.08)
CELLS: dict[str, dict] = {
    "trained": {},
    "floaters-distance": dict(floater_placement="distance"),
    "floaters-lens": dict(floater_placement="lens"),
    "floaters-opacity-0.8": dict(floater_opacity=(0.05, 0.8)),
    "floaters-opaque-0.4-0.8": dict(floater_opacity=(0.4, 0.8)),
    "floaters-large-4-16cm": dict(floater_size=(0.04, 0.16)),
    "floaters-8pct": dict(floaters=0.08),
    "floaters-15pct": dict(floaters=0.15),
    "haze-2pct": dict(haze=0.02),
    "haze-opaque-0.05-0.15": dict(haze=0.02, haze_opacity=(0.05, 0.15)),
    "doubled-far-4-8cm": dict(doubled_offset=(0.04, 0.08)),
    "doubled-30pct": dict(doubled=0.30),
    "lens-opaque-8pct": _LENS_OPAQUE,
    "fitted": dict(level="fitted"),  # the level refitted to a trained splat (bench/fit_artifacts.py)
    "worst-corner": dict(**_LENS_OPAQUE, floater_size=(0.04, 0.16), haze=0.02, haze_opacity=(0.05, 0.15),
                         doubled=0.30, doubled_offset=(0.04, 0.08)),
}


PLAUSIBLE_PSNR_DROP_DB = 6.0  # a cell's splat renders the images this much worse than the surface splat: no
# optimiser converges there (the project's CPU trainer leaves 28.7-33.0 dB; the surface splat renders 30-31)


def render_psnr(scan, n_views: int = 24, background=(0.0, 0.0, 0.0)) -> float:
    """Mean PSNR (dB) of ``scan``'s splat rendered into ``n_views`` evenly spread views against
    their images: how far a cell's artifacts would show in the frames an optimiser fits."""
    from PIL import Image

    from splatscan.render import rasterize_batch

    views = scan.view_names[:: max(1, len(scan.view_names) // n_views)][:n_views]
    renders = rasterize_batch(scan.gaussians(), [scan.cameras[v] for v in views], outputs=("rgb",),
                              background=np.asarray(background, np.float32))
    out = []
    for view, r in zip(views, renders, strict=True):
        path = scan.image_path(view)
        if path is None:
            continue
        img = np.asarray(Image.open(path).convert("RGB"), np.float32) / 255.0
        mse = float(np.mean((np.clip(r["rgb"], 0, 1) - img) ** 2))
        out.append(99.0 if mse == 0 else -10.0 * np.log10(mse))
    return round(float(np.mean(out)), 3) if out else float("nan")


def cell_spec(name: str) -> ArtifactSpec:
    if name not in CELLS:
        raise SystemExit(f"--sweep-cells: unknown cell {name!r}; cells: {', '.join(CELLS)}")
    changes = dict(CELLS[name])
    return replace(LEVELS[changes.pop("level", "trained")], name=f"sweep-{name}", **changes)


def worst_cell(rows: list[dict], plausible_only: bool = False) -> dict | None:
    """The cell of lowest F1, with its margin over the per-view detector's mAP; ``plausible_only``:
    among the cells whose splat renders the images within PLAUSIBLE_PSNR_DROP_DB of the surface
    splat (``render_psnr_drop``)."""
    scored = [r for r in rows if "f1" in r and (not plausible_only or r.get("plausible", True))]
    if not scored:
        return None
    w = min(scored, key=lambda r: r["f1"])
    return {"cell": w["artifacts"], "f1": w["f1"], "map50": w["map50"], "per_view_map50": w["per_view_map50"],
            "map50_over_per_view": round(w["map50"] - w["per_view_map50"], 4),
            "render_psnr_drop": w.get("render_psnr_drop"),
            "met": {"f1_at_least_0.80": w["f1"] >= 0.80,
                    "map50_at_least_per_view_plus_0.10": w["map50"] >= w["per_view_map50"] + 0.10}}


def print_sweep(rows: list[dict], worst: dict | None, worst_plausible: dict | None = None) -> None:
    print(f"\n{'cell':<26} {'F1':>6} {'ids':>9} {'mAP50':>6} {'per-view':>8} {'PSNR drop':>9}")
    for r in rows:
        if "f1" in r:
            drop = r.get("render_psnr_drop")
            print(f"{r['artifacts']:<26} {100 * r['f1']:6.1f} {r['ids_predicted']:>4}/{r['ids_ground_truth']:<4} "
                  f"{100 * r['map50']:6.1f} {100 * r['per_view_map50']:8.1f} "
                  f"{'' if drop is None else f'{drop:6.1f} dB'}{'' if r.get('plausible', True) else ' (implausible)'}")
    for what, w in (("worst cell", worst), ("worst plausible cell", worst_plausible)):
        if w:
            print(f"{what}: {w['cell']} (F1 {100 * w['f1']:.1f}, mAP {100 * w['map50']:.1f}, "
                  f"per-view {100 * w['per_view_map50']:.1f}); met: {w['met']}")
