"""What a splat holds besides the scene's surfaces, measured against the true surfaces.

The true surfaces are given as a dense sample of surface points (for a synthetic scan, the
generator's surface Gaussians: every one lies on a primitive's face, a few centimetres apart),
so a Gaussian's distance to the nearest sample is its distance to the nearest surface, to
within half the sample spacing. The figures are the ones ``docs/artifacts.md`` models:
Gaussians off any surface by distance, those in free space near the cameras, their opacities
and sizes, a doubled layer just off the surfaces, and faint large haze.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from splatscan.scene import GaussianScene

OFF_SURFACE_BANDS_M = (0.01, 0.03, 0.10, 0.30, 1.0)  # distance bands' upper edges
FREE_SPACE_M = 0.10  # farther than this from every surface: free space
DOUBLED_BAND_M = (0.015, 0.05)  # a second layer just off the surface
CAMERA_RADII_M = (0.5, 1.0, 2.0)
HAZE_MIN_SIZE_M, HAZE_MAX_OPACITY = 0.15, 0.05  # haze: at least this wide (2 sigma), at most this opaque
SOLID_OPACITY = 0.1


def _quantiles(values: npt.NDArray[np.floating], qs=(0.1, 0.5, 0.9)) -> dict[str, float] | None:
    if len(values) == 0:
        return None
    return {f"p{int(100 * q)}": round(float(np.quantile(values, q)), 4) for q in qs}


def _shares(mask_by: dict[str, npt.NDArray[np.bool_]], n: int) -> dict[str, float]:
    return {k: round(float(m.sum()) / max(n, 1), 5) for k, m in mask_by.items()}


def distance_bands(dist: npt.NDArray[np.floating]) -> dict[str, npt.NDArray[np.bool_]]:
    """One mask per band of distance to the surface: ``<1cm``, ``1-3cm``, ... ``>100cm``."""
    out, lo = {}, 0.0
    for hi in OFF_SURFACE_BANDS_M:
        name = f"<{hi * 100:.0f}cm" if lo == 0 else f"{lo * 100:.0f}-{hi * 100:.0f}cm"
        out[name] = (dist >= lo) & (dist < hi)
        lo = hi
    out[f">{lo * 100:.0f}cm"] = dist >= lo
    return out


def splat_artifact_stats(splat: GaussianScene, surface_points: npt.ArrayLike,
                         camera_centres: npt.ArrayLike) -> dict:
    """The artifact figures of ``splat`` (see the module docstring). Shares are of all its
    Gaussians unless named otherwise; sizes are 2 sigma of the largest axis, in metres."""
    pts = np.asarray(surface_points, np.float64)
    centres = np.asarray(camera_centres, np.float64)
    n = len(splat)
    means = splat.means.astype(np.float64)
    dist = cKDTree(pts).query(means, k=1, workers=-1)[0]
    to_cam = cKDTree(centres).query(means, k=1, workers=-1)[0]
    alpha = splat.opacities.astype(np.float64)
    size = 2.0 * splat.scales.max(axis=1).astype(np.float64)
    free = dist >= FREE_SPACE_M
    on = dist < DOUBLED_BAND_M[0]
    doubled = (dist >= DOUBLED_BAND_M[0]) & (dist < DOUBLED_BAND_M[1])
    haze = free & (size >= HAZE_MIN_SIZE_M) & (alpha <= HAZE_MAX_OPACITY)
    solid = alpha >= SOLID_OPACITY
    bands = distance_bands(dist)
    return {
        "gaussians": n,
        "by_distance": _shares(bands, n),
        "by_distance_solid": _shares({k: m & solid for k, m in bands.items()}, n),
        "opacity_weighted_by_distance": {k: round(float(alpha[m].sum() / max(alpha.sum(), 1e-12)), 5)
                                         for k, m in bands.items()},
        "free_space": round(float(free.mean()) if n else 0.0, 5),
        "free_space_near_camera": {f"<{r:g}m": round(float((free & (to_cam < r)).mean()) if n else 0.0, 5)
                                   for r in CAMERA_RADII_M},
        "free_space_camera_distance_m": _quantiles(to_cam[free]),
        "doubled_layer": round(float(doubled.mean()) if n else 0.0, 5),
        "doubled_layer_solid": round(float((doubled & solid).mean()) if n else 0.0, 5),
        "haze": round(float(haze.mean()) if n else 0.0, 5),
        "opacity": {"on_surface": _quantiles(alpha[on]), "doubled": _quantiles(alpha[doubled]),
                    "free_space": _quantiles(alpha[free])},
        "size_m": {"on_surface": _quantiles(size[on]), "doubled": _quantiles(size[doubled]),
                   "free_space": _quantiles(size[free])},
        "surface_samples": len(pts),
    }
