"""The trained-3DGS artifacts added to synthetic Gaussians (splatscan.synthetic.artifacts)."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from splatscan.errors import InputError
from splatscan.scene import GaussianScene, ScanDir
from splatscan.synthetic.artifacts import LEVELS, ArtifactSpec, add_artifacts, artifact_spec


def _room(rng, spacing=0.03):
    """Gaussians on the floor and four walls of a 4 x 4 x 2.5 m room, flat discs facing in."""
    pts, quats = [], []
    g = np.arange(0, 4, spacing)
    h = np.arange(0, 2.5, spacing)
    u, v = np.meshgrid(g, g, indexing="ij")
    pts.append(np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], 1))  # floor, normal z
    quats.append(np.tile([1.0, 0, 0, 0], (u.size, 1)))
    u, v = np.meshgrid(g, h, indexing="ij")
    for x in (0.0, 4.0):  # walls x = const: normal x (disc rotated 90 deg about y)
        pts.append(np.stack([np.full(u.size, x), u.ravel(), v.ravel()], 1))
        quats.append(np.tile([np.cos(np.pi / 4), 0, np.sin(np.pi / 4), 0], (u.size, 1)))
    n = sum(len(p) for p in pts)
    p = np.concatenate(pts)
    colours = np.where((p[:, 2] > 1.0) & (p[:, 0] == 0.0), 0.9, rng.uniform(0.2, 0.6, n))[:, None] * np.ones((1, 3))
    return GaussianScene.from_activated(p, np.tile([0.015, 0.015, 0.0015], (n, 1)), np.concatenate(quats),
                                        np.full(n, 0.95), colours)


@pytest.fixture(scope="module")
def room():
    rng = np.random.default_rng(0)
    gs = _room(rng)
    cams = np.stack([np.linspace(1, 3, 12), np.full(12, 2.0), np.full(12, 1.5)], 1)
    return gs, cams


def test_none_changes_nothing(room):
    gs, cams = room
    out, obj, counts = add_artifacts(gs, cams, artifact_spec("none"), np.random.default_rng(1), np.zeros(len(gs)))
    assert out is gs and set(counts.values()) == {0}


def test_trained_adds_each_artifact_at_its_rate_where_it_belongs(room):
    gs, cams = room
    n = len(gs)
    spec = LEVELS["trained"]
    objects = np.arange(n, dtype=np.int32)
    out, obj, counts = add_artifacts(gs, cams, spec, np.random.default_rng(1), objects)
    assert counts["floaters"] == round(spec.floaters * n) and counts["haze"] == round(spec.haze * n)
    assert counts["doubled"] == round(spec.doubled * n) and counts["fringe"] == round(spec.fringe * n)
    assert len(out) == n + sum(counts[k] for k in ("floaters", "haze", "doubled", "fringe")) == len(obj)
    assert np.array_equal(obj[:n], objects)  # the originals keep their ids; doubled copies their source's
    start = n + counts["doubled"]
    assert np.all(np.isin(obj[n:start], objects)) and np.all(obj[start:] == -1)
    # floaters (after the fringes) are inside the room, 0.2-1.6 m from a camera, 1-8 cm across
    f0 = start + counts["fringe"]
    fl = out.subset(np.arange(f0, f0 + counts["floaters"]))
    d = np.linalg.norm(fl.means[:, None] - cams[None], axis=2).min(axis=1)
    assert d.max() <= 1.6 + 1e-4 and np.all((fl.means > -0.01) & (fl.means < [4.01, 4.01, 2.51]))
    assert np.all((fl.opacities >= 0.05 - 1e-3) & (fl.opacities <= 0.6 + 1e-3))
    assert np.all((2 * fl.scales >= 0.01 - 1e-4) & (2 * fl.scales <= 0.08 + 1e-4))
    haze = out.subset(np.arange(f0 + counts["floaters"], len(out)))
    assert np.all(haze.opacities <= 0.05 + 1e-3) and np.all(2 * haze.scales >= 0.15 - 1e-3)
    # a doubled copy sits 2-4 cm off its source along the normal, at half its opacity
    from scipy.spatial import cKDTree

    copies = out.subset(np.arange(n, start))
    near, _ = cKDTree(out.means[:n]).query(copies.means)  # originals on (thickened) planes: ~ the offset
    assert np.mean((near > 0.012) & (near < 0.045)) > 0.9
    assert np.all(copies.opacities < 0.5)
    assert out.opacities[:n].min() < gs.opacities.min()  # oversized blobs are fainter


def test_artifacts_are_seeded(room):
    gs, cams = room
    a, _, _ = add_artifacts(gs, cams, LEVELS["heavy"], np.random.default_rng(5))
    b, _, _ = add_artifacts(gs, cams, LEVELS["heavy"], np.random.default_rng(5))
    assert np.array_equal(a.means, b.means) and np.array_equal(a.opacity_logits, b.opacity_logits)


def test_unknown_level_and_a_scene_without_surfaces_are_refused(room):
    gs, cams = room
    with pytest.raises(InputError, match="choose one of none, trained, fitted, heavy"):
        artifact_spec("medium")
    faint = GaussianScene.from_activated(gs.means[:100], gs.scales[:100], gs.rotations[:100], np.full(100, 0.1),
                                         np.full((100, 3), 0.5))
    with pytest.raises(InputError, match="too few"):
        add_artifacts(faint, cams, ArtifactSpec("x", floaters=0.1), np.random.default_rng(0))


def test_synth_artifacts_match_the_robustness_bench(tmp_path):
    """`synth --artifacts trained` and bench/robustness.py's with_artifacts on the clean scan
    give the same splat (same function, same seed, from the same files)."""
    import importlib.util
    from pathlib import Path

    from splatscan.cli import _load_commands
    from splatscan.cli.app import app

    _load_commands()
    for level in ("none", "trained"):
        res = CliRunner().invoke(app, ["synth", "--size", "tiny", "--seed", "2", "--artifacts", level,
                                       "--no-contact-sheet", "--out", str(tmp_path / level)])
        assert res.exit_code == 0, res.output
    assert "artifacts" in res.output and "floaters" in res.output
    meta = json.loads((tmp_path / "trained" / "scan.json").read_text())["synthetic"]
    assert meta["artifacts"] == "trained"
    spec = importlib.util.spec_from_file_location("robustness", Path(__file__).parents[2] / "bench" / "robustness.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    made = bench.with_artifacts(ScanDir(tmp_path / "none"), tmp_path / "work", "trained").gaussians()
    synth = ScanDir(tmp_path / "trained").gaussians()
    assert len(made) == len(synth) > len(ScanDir(tmp_path / "none").gaussians())
    assert np.allclose(made.means, synth.means, atol=1e-5) and np.array_equal(made.opacity_logits, synth.opacity_logits)
    objects = np.load(tmp_path / "trained" / "gt" / "gaussian_objects.npy")
    assert objects.shape == (len(synth),)


def test_floater_placements_crowd_the_lens_as_named():
    from splatscan.synthetic.artifacts import floater_distances

    rng = np.random.default_rng(3)
    medians = {p: float(np.median(floater_distances(p, 20_000, rng))) for p in ("volume", "distance", "lens")}
    for d in (floater_distances(p, 1000, rng) for p in medians):
        assert d.min() >= 0.2 and d.max() <= 1.6
    # uniform in volume: median cbrt((0.2^3 + 1.6^3) / 2) = 1.27 m; in distance 0.9; log-uniform 0.57
    assert abs(medians["volume"] - 1.27) < 0.02 and abs(medians["distance"] - 0.9) < 0.02
    assert abs(medians["lens"] - 0.566) < 0.02


def test_a_sweep_cell_sets_where_floaters_sit_and_how_opaque(room):
    gs, cams = room
    n = len(gs)
    spec = ArtifactSpec("cell", floaters=0.05, floater_placement="lens", floater_opacity=(0.7, 0.8),
                        floater_size=(0.02, 0.03))
    out, _, counts = add_artifacts(gs, cams, spec, np.random.default_rng(2))
    added = out.subset(np.arange(n, len(out)))
    assert counts["floaters"] == len(added) == round(0.05 * n)
    assert added.opacities.min() >= 0.7 - 1e-4 and added.opacities.max() <= 0.8 + 1e-4
    near = np.linalg.norm(added.means[:, None, :] - cams[None], axis=2).min(axis=1)
    assert np.median(near) < 0.8  # crowding the lens (uniform in volume would put the median near 1.2 m)


@pytest.mark.parametrize("bad", [dict(floater_placement="fog"), dict(floater_opacity=(0.5, 0.2)),
                                 dict(floaters=-0.1), dict(floater_opacity=(0.1, 1.0))])
def test_an_impossible_sweep_cell_is_refused(bad):
    with pytest.raises(InputError, match="artifacts 'x'"):
        ArtifactSpec("x", **bad)
