"""Step 3B: spatial outlier removal with HDBSCAN(ε̂) (Malzer & Baum) on each object's centres.

ε̂ is the elbow of the sorted k-dist curve (k = minPts), found with kneed (curve='convex',
direction='increasing', offline); when kneed finds no knee, the point of the min-max-normalised
curve farthest below its chord is used (reference/metrics.md §4). The contrib ``hdbscan``
package is used: sklearn's HDBSCAN fails with cluster_selection_epsilon under numpy 2.
contrib ``min_samples`` excludes the point itself, like the k-dist's k-th neighbour.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from splatscan.codebook.objects import CodebookObject


@dataclass(frozen=True)
class OutlierParams:
    min_pts: int = 6  # the paper's minPts for 3D data
    min_membership: float = 0.05  # drop points with HDBSCAN membership probability below this
    knee_sensitivity: float = 1.0  # kneed's S (its default)
    max_points: int = 8000  # fit on a random subsample above this (0: all); the rest take their nearest
    # not in the paper: HDBSCAN makes any >= minPts group of floaters its own cluster; clusters
    # smaller than this fraction of the object's largest one are dropped as outliers too (0: keep all)
    min_cluster_fraction: float = 0.1
    seed: int = 0


def kdist_curve(points: np.ndarray, k: int) -> np.ndarray:
    """Sorted distances of every point to its k-th nearest other point. points: [n, 3]."""
    d, _ = cKDTree(points).query(points, k=k + 1)
    return np.sort(d[:, k])


def elbow_epsilon(points: np.ndarray, k: int, *, sensitivity: float = 1.0) -> float:
    """ε̂ at the elbow of the sorted k-dist curve (kneed's knee_y, chord fallback)."""
    from kneed import KneeLocator

    y = kdist_curve(points, k)
    if y.size < 3 or y[-1] <= y[0]:
        return float(y[-1]) if y.size else 0.0
    x = np.arange(y.size, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kl = KneeLocator(x, y, S=sensitivity, curve="convex", direction="increasing", online=False)
    if kl.knee_y is not None:
        return float(kl.knee_y)
    xn = x / x[-1]
    yn = (y - y[0]) / (y[-1] - y[0])
    return float(y[int(np.argmax(xn - yn))])


def inlier_mask(points: np.ndarray, params: OutlierParams = OutlierParams()) -> npt.NDArray[np.bool_]:
    """[n] bool: True for the points HDBSCAN(ε̂) keeps (not noise, membership >= min)."""
    import hdbscan

    n = points.shape[0]
    if n <= 2 * params.min_pts:
        return np.ones(n, bool)
    rng = np.random.default_rng(params.seed)
    fit_idx = np.sort(rng.choice(n, params.max_points, replace=False)) if 0 < params.max_points < n else np.arange(n)
    fit = points[fit_idx].astype(np.float64)
    eps = elbow_epsilon(fit, params.min_pts, sensitivity=params.knee_sensitivity)
    clusterer = hdbscan.HDBSCAN(min_cluster_size=params.min_pts, min_samples=params.min_pts,
                                cluster_selection_epsilon=float(eps), allow_single_cluster=True)
    labels: npt.NDArray[np.intp] = clusterer.fit_predict(fit)
    keep_fit: npt.NDArray[np.bool_] = (labels >= 0) & (clusterer.probabilities_ >= params.min_membership)
    if params.min_cluster_fraction > 0 and keep_fit.any():
        sizes = np.bincount(labels[keep_fit])
        small = np.flatnonzero(sizes < params.min_cluster_fraction * sizes.max())
        keep_fit &= ~np.isin(labels, small)
    if fit_idx.size == n:
        return keep_fit
    nearest: npt.NDArray[np.intp]
    _, nearest = cKDTree(fit).query(points, k=1)
    return keep_fit[nearest]


def remove_spatial_outliers(objects: list[CodebookObject], means: np.ndarray,
                            params: OutlierParams = OutlierParams()) -> list[CodebookObject]:
    """Each object's Gaussians minus HDBSCAN(ε̂)'s noise and low-membership points.
    means: [N, 3] Gaussian centres."""
    out = []
    for o in objects:
        keep = inlier_mask(means[o.gaussians], params) if o.gaussians.size else np.zeros(0, bool)
        out.append(CodebookObject(o.label, list(o.masks), o.gaussians[keep], dict(o.label_scores), o.confidence))
    return out
