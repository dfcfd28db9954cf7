"""The artifact model's rates fitted to a splat an optimiser made.

Given a scan's surface splat (the generator's, on the true surfaces) and the figures
``splat_artifact_stats`` measured on a trained splat of the same scan, find the
``ArtifactSpec`` whose splat, made from the surface splat by ``add_artifacts``, measures the
same: the share of Gaussians in each band of distance to a surface, the free space near the
cameras, haze, and the Gaussian count (which fixes ``coarsen``). Every evaluation draws the
artifacts with the same random stream, so the objective is deterministic and Nelder-Mead can
descend it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

from splatscan.evaluate.splat_artifacts import splat_artifact_stats
from splatscan.scene import GaussianScene
from splatscan.synthetic.artifacts import SURFACE_OPACITY, ArtifactSpec, add_artifacts

# the fitted rates, their bounds, and the spec field each one sets
FITTED = {
    "thickness": (0.0, 0.05),
    "doubled": (0.0, 0.9),
    "doubled_offset_high": (0.03, 0.30),
    "floaters": (0.0, 0.10),
    "haze": (0.0, 0.05),
    "coarse_scale": (0.5, 3.0),
}
BAND_WEIGHT, CAMERA_WEIGHT, HAZE_WEIGHT, SIZE_WEIGHT = 1.0, 4.0, 4.0, 0.3


def modelled_stats(surface: GaussianScene, camera_centres: np.ndarray, spec: ArtifactSpec, seed: int = 0) -> dict:
    """``splat_artifact_stats`` of ``surface`` with ``spec``'s artifacts (random stream ``seed``),
    against ``surface``'s opaque Gaussians."""
    centres = np.asarray(camera_centres, np.float64)
    gs = add_artifacts(surface, centres, spec, np.random.default_rng(seed))[0]
    return splat_artifact_stats(gs, surface.means[surface.opacities >= SURFACE_OPACITY], centres)


def residual(stats: dict, measured: dict) -> float:
    """Root-mean-square difference of the two figures' ``target_vector``."""
    return float(np.sqrt(np.mean((target_vector(stats) - target_vector(measured)) ** 2)))


def target_vector(stats: dict) -> np.ndarray:
    """What the fit matches: the distance bands' shares, the free space within each radius of a
    camera, haze (weighted: they are small shares that matter to the method) and the log of the
    surface Gaussians' median size."""
    bands = [BAND_WEIGHT * v for v in stats["by_distance"].values()]
    near = [CAMERA_WEIGHT * v for v in stats["free_space_near_camera"].values()]
    size = SIZE_WEIGHT * np.log(max((stats["size_m"]["on_surface"] or {}).get("p50", 1e-3), 1e-3))
    return np.array([*bands, *near, HAZE_WEIGHT * stats["haze"], size], np.float64)


@dataclass(frozen=True)
class ArtifactFit:
    spec: ArtifactSpec
    stats: dict  # the fitted model's figures
    target: dict  # the measured figures it was fitted to
    residual: float  # root-mean-square difference of target_vector
    evaluations: int

    def to_dict(self) -> dict:
        return {"spec": self.spec.to_dict(), "residual": round(self.residual, 5), "evaluations": self.evaluations,
                "stats": self.stats, "target": self.target}


def spec_from(x: np.ndarray, base: ArtifactSpec, surface: GaussianScene, n_target: int) -> ArtifactSpec:
    """The spec of parameter vector ``x`` (FITTED's order, clipped to the bounds); ``coarsen``
    makes the splat hold ``n_target`` Gaussians."""
    v = {k: float(np.clip(x[i], *FITTED[k])) for i, k in enumerate(FITTED)}
    lo = min(base.doubled_offset[0], v["doubled_offset_high"])
    spec = replace(base, thickness=v["thickness"], doubled=v["doubled"], doubled_offset=(lo, v["doubled_offset_high"]),
                   floaters=v["floaters"], haze=v["haze"], coarse_scale=v["coarse_scale"])
    return with_count(spec, surface, n_target)


def with_count(spec: ArtifactSpec, surface: GaussianScene, n_target: int) -> ArtifactSpec:
    """``spec`` with the ``coarsen`` share that makes ``add_artifacts`` turn ``surface`` into a
    splat of ``n_target`` Gaussians. The count is the training's budget, not an artifact rate: a
    spec fitted on one scan is carried to another with that scan's count."""
    n_surface = int((surface.opacities >= SURFACE_OPACITY).sum())
    added = spec.doubled + spec.floaters + spec.haze + spec.fringe
    share = n_target / max(len(surface) + n_surface * added, 1)
    return replace(spec, coarsen=float(np.clip(share, 1e-3, 1.0)))


def fit_artifacts(surface: GaussianScene, camera_centres: np.ndarray, measured: dict, *, name: str = "fitted",
                  base: ArtifactSpec | None = None, seed: int = 0, max_evaluations: int = 80,
                  progress: Callable[[int, float], None] | None = None) -> ArtifactFit:
    """Fit FITTED's rates (and ``coarsen``) of ``base`` to ``measured`` (``splat_artifact_stats``
    of a trained splat against ``surface``'s opaque Gaussians)."""
    base = replace(base or ArtifactSpec(name, floater_placement="distance", doubled_opacity=0.6), name=name)
    seen: list[tuple[float, ArtifactSpec, dict]] = []

    def objective(x: np.ndarray) -> float:
        spec = spec_from(x, base, surface, int(measured["gaussians"]))
        stats = modelled_stats(surface, camera_centres, spec, seed)
        err = residual(stats, measured)
        seen.append((err, spec, stats))
        if progress is not None:
            progress(len(seen), err)
        return err

    x0 = np.array([0.01, 0.3, 0.1, 0.02, 0.005, 1.5])
    step = np.array([(hi - lo) / 4 for lo, hi in FITTED.values()])
    minimize(objective, x0, method="Nelder-Mead",
             options={"maxfev": max_evaluations, "initial_simplex": np.vstack([x0, x0 + np.diag(step)]),
                      "xatol": 1e-3, "fatol": 1e-4})
    err, spec, stats = min(seen, key=lambda s: s[0])
    return ArtifactFit(spec, stats, measured, err, len(seen))
