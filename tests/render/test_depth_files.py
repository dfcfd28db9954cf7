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
