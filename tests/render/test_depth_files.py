"""render_depth_files and the ``splatscan render`` command on a tiny hand-made scan."""

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from splatscan.render import rasterize, render_depth_files
from splatscan.scene import Camera, GaussianScene, ScanDir


@pytest.fixture()
def scan(tmp_path):
    sd = ScanDir.create(tmp_path / "scan", "tiny", ["door"])
    cams = [Camera(f"v{i}", 32, 24, 30.0, 30.0, 16.0, 12.0, np.eye(3), np.array([0.1 * i, 0.0, 0.0]))
            for i in range(3)]
    sd.write_cameras(cams, points=np.zeros((1, 3)))
    g = np.stack(np.meshgrid(np.linspace(-2, 2, 30), np.linspace(-1.5, 1.5, 24)), -1).reshape(-1, 2)
    n = len(g)
    means = np.column_stack([g, np.full(n, 2.0)])
    sd.write_gaussians(GaussianScene.from_activated(means, np.tile([0.1, 0.1, 0.005], (n, 1)),
                                                    np.tile([1.0, 0, 0, 0], (n, 1)), np.full(n, 0.9),
                                                    np.random.default_rng(0).uniform(0, 1, (n, 3))))
    return ScanDir(sd.root)


def test_depth_files_written_and_resumed(scan):
    calls = []
    summary = render_depth_files(scan, backend="cpu", progress=lambda f, m="": calls.append(f))
    assert summary["rendered"] == 3 and summary["skipped"] == 0 and calls[-1] == 1.0
    for v in scan.view_names:
        d = scan.read_depth(v)  # validates float32 [H, W]
        assert np.allclose(d[np.isfinite(d)], 2.0, atol=1e-5) and np.isfinite(d).mean() > 0.9
    scan.depth_path("v1").unlink()
    again = render_depth_files(scan, backend="cpu")
    assert again["rendered"] == 1 and again["skipped"] == 2
    assert render_depth_files(scan, backend="cpu", resume=False)["rendered"] == 3


def test_cli_preview_and_depth(scan, tmp_path):
    from splatscan.cli import _load_commands
    from splatscan.cli.app import app

    _load_commands()
    runner = CliRunner()
    png = tmp_path / "v0.png"
    res = runner.invoke(app, ["render", str(scan.root), "--view", "v0", "--out", str(png), "--backend", "cpu"])
    assert res.exit_code == 0, res.output
    img = np.asarray(Image.open(png))
    assert img.shape == (24, 3 * 32 + 8, 3)
    colour = rasterize(scan.gaussians(), scan.cameras["v0"], outputs=("rgb",), backend="cpu")["rgb"]
    assert np.abs(img[:, :32].astype(float) / 255 - np.clip(colour, 0, 1)).max() < 1 / 255 + 1e-6
    res = runner.invoke(app, ["render", str(scan.root), "--depth", "--backend", "cpu"])
    assert res.exit_code == 0, res.output
    assert "3 view(s) rendered" in res.output
    assert all(scan.depth_path(v).is_file() for v in scan.view_names)
    res = runner.invoke(app, ["render", str(scan.root), "--depth", "--backend", "cpu"])
    assert "0 view(s) rendered, 3 already present" in res.output


def test_bad_arguments_are_clear(scan):
    from splatscan.errors import InputError

    cam = scan.cameras["v0"]
    with pytest.raises(InputError, match="unknown backend"):
        rasterize(scan.gaussians(), cam, backend="opengl")
    with pytest.raises(InputError, match="unknown output"):
        rasterize(scan.gaussians(), cam, outputs=("normals",))
    import torch
    if not torch.cuda.is_available():
        with pytest.raises(InputError, match="needs a CUDA GPU"):
            rasterize(scan.gaussians(), cam, backend="gsplat")


def _add_haze(scan, layers: int = 3, opacity: float = 0.25, grid: tuple[int, int] = (10, 8)):
    """Translucent sheets at z = 1 in front of the opaque plane at z = 2: together they take the
    transmittance below 0.5 (0.75^3 = 0.42), each alone does not. Fewer, wider Gaussians than
    the plane, as haze is: a third of the scene."""
    gs = scan.gaussians()
    g = np.stack(np.meshgrid(np.linspace(-1.5, 1.5, grid[0]), np.linspace(-1, 1, grid[1])), -1).reshape(-1, 2)
    sheets = [np.column_stack([g, np.full(len(g), 1.0 + 0.01 * k)]) for k in range(layers)]
    haze = np.concatenate(sheets)
    n = len(haze)
    extra = GaussianScene.from_activated(haze, np.tile([0.25, 0.25, 0.005], (n, 1)), np.tile([1.0, 0, 0, 0], (n, 1)),
                                         np.full(n, opacity), np.full((n, 3), 0.8))
    scan.write_gaussians(gs.concatenated(extra))


def test_min_opacity_keeps_the_depth_on_the_surface_behind_haze(scan):
    from splatscan.scene.depth_record import read_depth_record

    _add_haze(scan)
    render_depth_files(scan, backend="cpu")
    centre = scan.read_depth("v0")[10:14, 14:18]
    assert np.allclose(centre, 1.0, atol=0.05)  # Luiten's median depth stops in the haze
    assert read_depth_record(scan)["min_opacity"] == 0.0
    out = render_depth_files(scan, backend="cpu", resume=False, min_opacity=0.3)
    assert out["rendered"] == 3 and out["min_opacity"] == 0.3
    assert np.allclose(scan.read_depth("v0")[10:14, 14:18], 2.0, atol=1e-4)
    assert read_depth_record(scan)["min_opacity"] == 0.3


def test_depth_of_another_min_opacity_is_refused_not_mixed(scan):
    from splatscan.codebook.build import ensure_depth
    from splatscan.errors import InputError

    render_depth_files(scan, backend="cpu", views=["v0"], min_opacity=0.3)
    with pytest.raises(InputError, match=r"rendered with min_opacity 0.3 .*--no-resume --min-opacity 0"):
        render_depth_files(scan, backend="cpu")  # resuming would mix 0.3 and 0 depth
    with pytest.raises(InputError, match="min_opacity 0.3"):
        ensure_depth(scan, scan.view_names)  # the codebook would read 0.3 depth as Luiten's
    assert ensure_depth(scan, scan.view_names, min_opacity=0.3) == 2
    with pytest.raises(InputError, match=r"must be .auto. or in \[0, 1\)"):
        render_depth_files(scan, backend="cpu", min_opacity=1.0)


def test_supplied_depth_without_record_counts_as_luitens(scan):
    from splatscan.codebook.build import ensure_depth
    from splatscan.errors import InputError

    for v in scan.view_names:
        scan.write_depth(v, np.full((24, 32), 2.0, np.float32))
    assert ensure_depth(scan, scan.view_names) == 0
    with pytest.raises(InputError, match=r"has no depth/render.json \(supplied depth"):
        ensure_depth(scan, scan.view_names, min_opacity=0.2)
    assert np.all(scan.read_depth("v1") == 2.0)  # nothing overwritten


def test_min_opacity_that_would_remove_most_of_the_scene_is_refused(scan):
    from splatscan.errors import InputError
    from splatscan.scene.depth_record import record_path

    with pytest.raises(InputError, match=r"would leave out 100% of the Gaussians.*translucent"):
        render_depth_files(scan, backend="cpu", min_opacity=0.95)
    assert not scan.depth_path("v0").is_file() and not record_path(scan).is_file()


def test_auto_leaves_out_haze_only_when_it_is_a_small_minority(scan):
    from splatscan.scene.depth_record import haze_threshold, read_depth_record

    assert haze_threshold(np.r_[np.full(95, 0.9), np.full(5, 0.1)]) == 0.3  # haze among opaque surfaces
    assert haze_threshold(np.r_[np.full(60, 0.9), np.full(40, 0.2)]) == 0.0  # translucent surfaces
    assert haze_threshold(np.full(10, 0.9)) == 0.0  # nothing to leave out
    _add_haze(scan, layers=3, opacity=0.28, grid=(5, 5))  # 75 haze Gaussians among 720 opaque ones
    render_depth_files(scan, backend="cpu", min_opacity="auto")
    assert read_depth_record(scan)["min_opacity"] == 0.3
    assert np.allclose(scan.read_depth("v0")[10:14, 14:18], 2.0, atol=1e-4)


def test_auto_uses_supplied_depth_as_it_is(scan):
    from splatscan.codebook.build import ensure_depth

    _add_haze(scan, layers=1, opacity=0.2)
    scan.write_depth("v0", np.full((24, 32), 2.5, np.float32))  # supplied, no record
    assert ensure_depth(scan, scan.view_names, min_opacity="auto") == 2
    assert np.all(scan.read_depth("v0") == 2.5)


def test_cli_min_opacity(scan):
    from splatscan.cli import _load_commands
    from splatscan.cli.app import app
    from splatscan.scene.depth_record import read_depth_record

    _load_commands()
    runner = CliRunner()
    _add_haze(scan, layers=3, opacity=0.28, grid=(5, 5))
    res = runner.invoke(app, ["render", str(scan.root), "--depth", "--backend", "cpu", "--min-opacity", "auto"])
    assert res.exit_code == 0, res.output
    assert "opacity >= 0.3" in res.output and read_depth_record(scan)["min_opacity"] == 0.3
    res = runner.invoke(app, ["render", str(scan.root), "--depth", "--backend", "cpu", "--min-opacity", "lots"])
    assert res.exit_code != 0 and "expected 'auto' or a number" in str(res.exception)
    assert "depth" not in res.output  # refused before any rendering started
