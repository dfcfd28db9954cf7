"""The artifact model coarsened like an optimiser's splat, and fitted to measured figures
(splatscan.synthetic.artifacts ``coarsen``, splatscan.synthetic.artifact_fit)."""

from dataclasses import replace

import numpy as np
import pytest

from splatscan.errors import InputError
from splatscan.evaluate.splat_artifacts import splat_artifact_stats
from splatscan.synthetic.artifact_fit import fit_artifacts, with_count
from splatscan.synthetic.artifacts import ArtifactSpec, add_artifacts

from .test_artifacts import _room


@pytest.fixture(scope="module")
def room():
    gs = _room(np.random.default_rng(0), spacing=0.06)
    cams = np.stack([np.linspace(1, 3, 12), np.full(12, 2.0), np.full(12, 1.5)], 1)
    return gs, cams


def test_coarsen_keeps_its_share_and_covers_the_same_area(room):
    gs, cams = room
    objects = np.arange(len(gs), dtype=np.int32)
    out, obj, counts = add_artifacts(gs, cams, ArtifactSpec("c", coarsen=0.25), np.random.default_rng(2), objects)
    assert len(out) == len(obj) == len(gs) - counts["coarsened_away"]
    assert abs(len(out) / len(gs) - 0.25) < 0.02
    kept = obj  # the survivors keep their ids, so their sources are known
    grown = out.scales / gs.scales[kept]
    np.testing.assert_allclose(np.sort(grown, axis=1)[:, 1:], 2.0, rtol=1e-5)  # 1/sqrt(0.25), along the surface
    np.testing.assert_allclose(np.sort(grown, axis=1)[:, 0], 1.0, rtol=1e-5)  # not off it
    np.testing.assert_array_equal(out.means, gs.means[kept])


def test_coarsen_out_of_range_is_refused():
    with pytest.raises(InputError, match="coarsen"):
        ArtifactSpec("c", coarsen=0.0)
    with pytest.raises(InputError, match="coarse_scale"):
        ArtifactSpec("c", coarse_scale=-1.0)


def test_with_count_sets_the_share_for_the_wanted_total(room):
    gs, cams = room
    spec = with_count(ArtifactSpec("c", doubled=0.5), gs, len(gs) // 5)
    out = add_artifacts(gs, cams, spec, np.random.default_rng(3))[0]
    p = spec.coarsen  # each Gaussian kept with this chance, each kept surface one doubled at 0.5:
    assert abs(len(out) - len(gs) // 5) < 4 * 1.5 * np.sqrt(len(gs) * p * (1 - p))  # within 4 sd of the binomial
    assert with_count(ArtifactSpec("c"), gs, 10 * len(gs)).coarsen == 1.0


def test_the_fit_recovers_a_known_model(room):
    gs, cams = room
    points = gs.means
    truth = ArtifactSpec("truth", thickness=0.008, doubled=0.45, doubled_offset=(0.02, 0.16), floaters=0.01,
                         floater_placement="distance", doubled_opacity=0.6, coarsen=0.4, coarse_scale=1.3)
    measured = splat_artifact_stats(add_artifacts(gs, cams, truth, np.random.default_rng(5))[0], points, cams)
    fit = fit_artifacts(gs, cams, measured, max_evaluations=60, seed=9)
    untouched = splat_artifact_stats(gs, points, cams)
    base = np.abs(np.array(list(untouched["by_distance"].values())) - list(measured["by_distance"].values())).sum()
    got = np.abs(np.array(list(fit.stats["by_distance"].values())) - list(measured["by_distance"].values())).sum()
    assert got < 0.25 * base  # the fitted bands are far closer to the truth's than the clean splat's are
    assert abs(fit.spec.doubled - truth.doubled) < 0.2
    assert abs(fit.stats["gaussians"] - measured["gaussians"]) < 0.05 * measured["gaussians"]
    assert fit.evaluations <= 60 and fit.residual < 0.05
    assert replace(fit.spec, name="x").coarsen < 0.7


def test_the_fitted_level_is_a_coarse_surface_under_a_thick_shell(room):
    gs, cams = room
    from splatscan.synthetic.artifacts import LEVELS

    out = add_artifacts(gs, cams, LEVELS["fitted"], np.random.default_rng(4))[0]
    stats, clean = splat_artifact_stats(out, gs.means, cams), splat_artifact_stats(gs, gs.means, cams)
    assert len(out) < 0.3 * len(gs)  # a fifth of the Gaussians, each grown to cover the others' share
    shell = stats["by_distance"]["3-10cm"] + stats["by_distance"]["10-30cm"]
    assert shell > 0.25 and clean["by_distance"]["3-10cm"] + clean["by_distance"]["10-30cm"] == 0
    assert stats["free_space_near_camera"]["<1m"] < 0.01  # no lens floaters
