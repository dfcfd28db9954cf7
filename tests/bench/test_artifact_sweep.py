"""bench/robustness.py --sweep's grid: every cell is a valid artifact model, and the worst cell
is the one of lowest F1, judged against the per-view detector."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

from _artifact_sweep import CELLS, cell_spec, worst_cell  # noqa: E402

from splatscan.synthetic.artifacts import LEVELS  # noqa: E402


def test_every_cell_is_its_level_with_its_changes():
    placements = set()
    for name, changes in CELLS.items():
        changes = dict(changes)
        base = LEVELS[changes.pop("level", "trained")].to_dict()
        spec = cell_spec(name).to_dict()
        assert {k for k in spec if spec[k] != base[k]} - {"name"} == set(changes)
        placements.add(spec["floater_placement"])
    assert placements == {"volume", "distance", "lens"}
    assert max(cell_spec(c).floater_opacity[1] for c in CELLS) == 0.8


def test_the_worst_cell_is_the_lowest_f1_and_says_what_it_misses():
    rows = [{"artifacts": "a", "f1": 0.9, "map50": 0.7, "per_view_map50": 0.4},
            {"artifacts": "b", "f1": 0.78, "map50": 0.45, "per_view_map50": 0.4},
            {"artifacts": "c", "refused": "no depth"}]
    w = worst_cell(rows)
    assert w["cell"] == "b" and w["map50_over_per_view"] == 0.05
    assert w["met"] == {"f1_at_least_0.80": False, "map50_at_least_per_view_plus_0.10": False}
    assert worst_cell([{"artifacts": "c", "refused": "x"}]) is None


def test_the_worst_plausible_cell_leaves_out_splats_that_render_their_images_badly():
    rows = [{"artifacts": "a", "f1": 0.9, "map50": 0.7, "per_view_map50": 0.4, "plausible": True,
             "render_psnr_drop": 3.0},
            {"artifacts": "b", "f1": 0.5, "map50": 0.2, "per_view_map50": 0.4, "plausible": False,
             "render_psnr_drop": 11.0}]
    assert worst_cell(rows)["cell"] == "b"
    w = worst_cell(rows, plausible_only=True)
    assert w["cell"] == "a" and w["render_psnr_drop"] == 3.0
