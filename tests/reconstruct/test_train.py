"""3DGS on CPU over the torch rasterizer: a few steps on the tiny SfM scan."""

import numpy as np
import pytest
import torch

from splatscan.errors import InputError
from splatscan.reconstruct.densify import SimpleStrategy
from splatscan.reconstruct.train import TrainParams, split_views, train_gaussians
from splatscan.scene import read_ply


def test_split_holds_out_whole_frames():
    views = [f"f{i:05d}_c{k}" for i in range(10) for k in range(8)]
    train, test = split_views(views, 8)
    assert len(test) == 8 and {v[:6] for v in test} == {"f00004"}
    assert not set(train) & set(test) and len(train) + len(test) == 80
    assert split_views(["a", "b"], 0) == (["a", "b"], [])


def test_cpu_training_improves_heldout_psnr_and_writes_inria_ply(room_sfm, tmp_path):
    scan, _, _ = room_sfm
    params = TrainParams(iterations=60, downscale=5, sh_degree=1, sh_degree_interval=30, test_every=4,
                         refine_start=10, refine_every=10, max_init_points=300, max_eval_views=2, max_gaussians=1500,
                         lr_means=1.6e-3, threads=1)
    summary = train_gaussians(scan, params, report_dir=tmp_path)
    assert summary["renderer"] == "torch"
    print(summary)
    assert summary["psnr"] > summary["psnr_init"] + 2.5, summary
    assert 300 < summary["n_gaussians"] <= 1500  # densification grew the model
    g = read_ply(scan.path_gaussians)
    assert len(g) == summary["n_gaussians"] and g.sh_degree == 1
    assert np.isfinite(g.means).all()
    assert (tmp_path / "heldout_side_by_side.png").is_file()
    with pytest.raises(InputError, match="device"):
        train_gaussians(scan, TrainParams(device="tpu"))


def test_simple_strategy_clones_splits_and_prunes():
    n = 6
    means = torch.zeros(n, 3) + torch.arange(n)[:, None] * 0.1 + torch.tensor([0, 0, 2.0])
    params = {"means": torch.nn.Parameter(means),
              "scales": torch.nn.Parameter(torch.log(torch.tensor([[0.001] * 3] * 3 + [[0.5] * 3] * 3))),
              "quats": torch.nn.Parameter(torch.tensor([[1.0, 0, 0, 0]] * n)),
              "opacities": torch.nn.Parameter(torch.tensor([0.0, 0, -10, 0, 0, 0])),
              "sh0": torch.nn.Parameter(torch.zeros(n, 1, 3)), "shN": torch.nn.Parameter(torch.zeros(n, 3, 3))}
    opts = {k: torch.optim.Adam([v], lr=1e-3) for k, v in params.items()}
    sum(v.sum() for v in params.values()).backward()
    for o in opts.values():
        o.step()
    params["means"].grad = torch.zeros(n, 3)
    params["means"].grad[[0, 3]] = 1.0  # high screen-space gradient: Gaussian 0 small, 3 large

    class Cam:
        R, t, fx, fy, cx, cy, width, height = np.eye(3), np.zeros(3), 50.0, 50.0, 16.0, 16.0, 32, 32

    strat = SimpleStrategy(refine_start_iter=0, refine_every=1, reset_every=10_000)
    state = strat.initialize_state(scene_scale=1.0)
    out = strat.step_post_backward(params, opts, state, 1, {"camera": Cam()})
    assert out["cloned"] == 1 and out["split"] == 1
    # 6 - 1 pruned (opacity) - 1 split original + 1 clone + 2 split halves = 7
    assert params["means"].shape[0] == 7 and all(v.shape[0] == 7 for v in params.values())
    for k, o in opts.items():
        assert o.param_groups[0]["params"][0] is params[k]
        assert o.state[params[k]]["exp_avg"].shape == params[k].shape


def test_cpu_training_without_an_iteration_count_fits_its_budget_and_says_so(room_sfm, tmp_path):
    """The service's default: on the CPU the iteration count comes from the measured speed and
    the time budget (30k steps would run for days), and the stage message states it."""
    from splatscan.reconstruct.train import CALIBRATION_STEPS, cpu_downscale

    scan, _, _ = room_sfm
    messages = []
    params = TrainParams(device="auto", cpu_budget_s=6.0, sh_degree=0, test_every=4, max_init_points=200,
                         max_eval_views=1, max_gaussians=500, threads=1)
    t0 = __import__("time").perf_counter()
    summary = train_gaussians(scan, params, progress=lambda f, m="": messages.append(m), report_dir=tmp_path)
    wall = __import__("time").perf_counter() - t0
    assert summary["device"] == "cpu" and summary["downscale"] == cpu_downscale(scan.cameras) == 1
    assert CALIBRATION_STEPS <= summary["iterations"] < 30_000
    plans = [m for m in messages if m.startswith("CPU training:")]
    assert "s/step measured" in plans[0]
    assert f"{summary['iterations']} iterations" in plans[-1]  # the last plan is the one carried out
    assert summary["seconds"] < 4 * 6.0 + 10, (summary, wall)  # the budget, not 30k steps
    assert any("left" in m for m in messages[-3:])
    # every step reports: the progress callback is where a cancelled job's training stops
    assert sum(m.startswith("step ") for m in messages) == summary["iterations"]
    with pytest.raises(InputError, match="auto, cpu, cuda"):
        train_gaussians(scan, TrainParams(device="gpu"))


def test_a_slower_pace_shortens_the_plan_and_the_budget_bounds_it():
    from splatscan.reconstruct.train import FULL_ITERATIONS, replanned_total

    # 100 steps in 10 s of a 60 s budget: 500 more at 0.1 s/step, 250 more at 0.2
    assert replanned_total(99, 10.0, 0.1, 60.0) == 600
    assert replanned_total(99, 10.0, 0.2, 60.0) == 350
    assert replanned_total(99, 70.0, 0.1, 60.0) == 101  # over budget: one more step ends it
    assert replanned_total(99, 1.0, 1e-6, 3600.0) == FULL_ITERATIONS


def test_the_cpu_downscale_brings_the_long_side_under_640():
    from types import SimpleNamespace

    from splatscan.reconstruct.train import cpu_downscale

    assert cpu_downscale({"a": SimpleNamespace(width=640, height=640)}) == 1
    assert cpu_downscale({"a": SimpleNamespace(width=1920, height=1920)}) == 4
    assert cpu_downscale({"a": SimpleNamespace(width=1280, height=960)}) == 2
