"""Which Gaussians of a trained splat stand for surfaces: the codebook's view of the splat.

A trained 3DGS holds, besides its surfaces, Gaussians that only help the photometric loss:
faint haze, near-camera floaters, low-opacity fringes (docs/artifacts.md). Rendered into the
median depth they pull it in front of the surfaces the masks show, and taken as mask inliers
they chain unrelated objects together. ``surface_gaussians`` picks the ones to keep, with
the two tests 3DGS cleaning tools use:

- **opacity**: below ``min_opacity`` a Gaussian is haze or fringe (3DGS itself prunes below
  0.005 and resets opacities to suppress floaters). Applied only while the faint ones are a
  minority (``max_faint_share``): a splat whose surfaces are themselves translucent stacks
  keeps them all, since removing most of a scene is not cleaning it;
- **volume**: a Gaussian at least ``fog_thickness`` thick along its thinnest axis (2 sigma)
  and under ``fog_max_opacity`` fills a volume, not a surface (a surface's Gaussians flatten
  onto it): fog. Faint fog of opacity 0.05-0.15 (corridor medium: 2 % of the surface count, 15-60
  cm across) stacks along every ray until the median depth lands in it; above the opacity
  test's 0.1 half of it stayed, and the default codebook found no object at all (F1 0);
- **isolation** (statistical outlier removal on the centres, scale-aware): a surface Gaussian
  overlaps its neighbours, since together they tile the surface; a floater stands alone in
  free space. A Gaussian is isolated when the mean distance to its ``k`` nearest neighbours
  is above ``isolation`` x the scene's median of that distance and above ``overlap`` x its
  own largest scale;
- **support** (the same radius, counting opacity): floaters gather along the camera path,
  where a drone passes twice and near-camera floaters of every view accumulate, so a floater's
  nearest neighbours are often other floaters and the k-NN distance finds it not isolated
  (office medium with `heavy` artifacts: 78 % of the floaters removed, and the 22 % left
  pulled the median depth in front of the surfaces at 40 % of the mask pixels). A surface is
  mostly opaque Gaussians tiling it. A Gaussian's support is the summed opacity of its
  ``support_k`` nearest neighbours within max(``isolation`` x the median k-NN distance,
  ``overlap`` x its own largest scale); it is unsupported below ``min_support`` x the splat's
  median support (relative, so that a splat of translucent surfaces keeps them: a surface
  tiles whatever its opacity). Measured on that splat: 92 % of its floaters go and no
  Gaussian of an object or of the structure (docs/artifacts.md). The test acts only when what
  it finds beyond the isolation test is a population, at least ``min_unsupported_share`` of
  the splat (recorded as ``support_test``): a few stragglers do not pull the depth in front
  across views, and removing them changed which doors and windows the codebook joined
  (full-size corridor, clean: 1382 more floaters removed, no other Gaussian, F1 86.3 -> 81.2).
  Found here: 0.05-0.1 % on clean splats, 0.16-0.25 % with `trained` artifacts, 0.6-0.9 %
  with `heavy` ones; the threshold sits in the gap.

- **the flight path** (given the camera centres): the aircraft flew there, so nothing solid
  stands within ``path_clearance`` of the path (the polyline through consecutive centres, and
  the centres themselves where consecutive ones lie far apart). Floaters that crowd the lens
  (log-uniform in distance, corridor medium: 8 % of the splat, opacity up to 0.8) lie along the
  path and hold each other up, so the isolation and support tests keep half of those within
  0.3 m of a camera, and a 6 cm blob 0.25 m before a 384 px view covers 45 px of it: with them
  the default codebook's F1 was 0.611 and its mAP@0.5 0.248, with this test 0.971 and 0.861.

- **detached** (with fog and the flight path, before isolation): nothing stands in mid-air. A Gaussian at least
  ``detach_min_opacity`` opaque with no surface element (flat, at least 0.5 opaque) within the
  larger of ``detach_floor`` and twice its own size is left out; packed large floaters (4-16 cm)
  overlap, so isolation and support keep them (the sweep's worst cell: 9,864 of 38,380 kept by
  them, 2,272 after this test). On a splat the trainer made it takes 1.2 % of the splat, 0.28 %
  of the Gaussians on true surfaces. Off when surface elements are under ``min_flat_share``.

The order matters: the support test acts only on a population, so the new tests, run first,
can switch it off (office medium with `heavy` artifacts: F1 0.843 -> 0.818; docs/artifacts.md).

The result is a boolean mask over the PLY's rows; nothing is written back to gaussians.ply.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from splatscan.errors import InputError
from splatscan.scene.gaussians import GaussianScene

if TYPE_CHECKING:
    from splatscan.scene.cameras import Camera


@dataclass(frozen=True)
class CleanParams:
    min_opacity: float = 0.1
    """Gaussians below this opacity are haze or fringes (when they are a minority)."""
    max_faint_share: float = 0.25
    """The opacity test applies only when at most this share of the Gaussians is below it."""
    k: int = 8
    """Neighbours of the isolation test."""
    isolation: float = 3.0
    """Isolated: mean k-NN distance above this many times the scene's median k-NN distance..."""
    overlap: float = 3.0
    """... and above this many times the Gaussian's own largest scale (it overlaps nobody)."""
    min_support: float = 0.2
    """... or when its neighbours within that radius hold less opacity than this share of what
    the splat's median Gaussian's hold (0: off)."""
    support_k: int = 16
    """Neighbours whose opacity the support test sums."""
    min_unsupported_share: float = 0.004
    """The support test removes its finds only when they are at least this share of the splat."""
    max_removed_share: float = 0.5
    """Refuse a cleaning that would remove more than this share of the splat."""
    fog_thickness: float = 0.15
    """Metres (2 sigma of the thinnest axis): a translucent Gaussian this thick in every
    direction is fog (0: off)..."""
    fog_max_opacity: float = 0.5
    """... when its opacity is below this."""
    detach_floor: float = 0.1
    """Metres: a Gaussian with no surface element (a flat, opaque Gaussian) within the larger of
    this and twice its own size stands in mid-air, detached from every surface (0: off)."""
    detach_min_opacity: float = 0.3
    """... when at least this opaque: fainter ones do not hold the median depth."""
    flat_ratio: float = 0.3
    """A surface element's thinnest axis is under this share of its largest."""
    min_flat_share: float = 0.2
    """The detachment test runs only when surface elements are at least this share of the splat."""
    path_clearance: float = 0.3
    """Metres around the flight path in which nothing solid stands (an indoor inspection drone
    with its guard is 0.3-0.5 m across; 0: off)."""
    path_max_gap: float = 1.0
    """Consecutive camera centres farther apart than this (m) are not joined by the path (a
    second flight, or views not in capture order): the clearance then holds around the centres."""

    def __post_init__(self) -> None:
        for name in ("min_opacity", "max_faint_share", "max_removed_share", "min_support", "min_unsupported_share"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise InputError(f"clean {name} = {getattr(self, name)}: must be in [0, 1)")
        if not 0.0 <= self.fog_max_opacity <= 1.0 or self.fog_thickness < 0:
            raise InputError("clean fog_max_opacity must be in [0, 1] and fog_thickness >= 0 (metres)")
        if self.path_clearance < 0 or self.path_max_gap < 0:
            raise InputError("clean path_clearance and path_max_gap must be >= 0 (metres)")
        if self.k < 1 or self.support_k < 1 or self.isolation <= 0 or self.overlap <= 0 or self.min_support < 0:
            raise InputError("clean k and support_k must be >= 1, isolation and overlap > 0, min_support >= 0")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


Mask = npt.NDArray[np.bool_]


def flight_path(cameras: Mapping[str, Camera]) -> npt.NDArray[np.float64]:
    """[P, 3] the camera centres in the scan's view order, each repeated centre once (the views
    of one 360-degree frame share theirs)."""
    centres = np.array([c.center for c in cameras.values()], np.float64).reshape(-1, 3)
    if len(centres) < 2:
        return centres
    moved = np.r_[True, np.linalg.norm(np.diff(centres, axis=0), axis=1) > 1e-6]
    return centres[moved]


def near_flight_path(points: npt.NDArray[np.floating], path: npt.NDArray[np.float64], clearance: float,
                     max_gap: float) -> Mask:
    """[N] bool: ``points`` within ``clearance`` of the polyline through ``path`` (segments
    longer than ``max_gap`` left out; their ends still count)."""
    if clearance <= 0 or len(path) == 0 or len(points) == 0:
        return np.zeros(len(points), bool)
    step = clearance / 4.0  # samples this close: a point's distance to them exceeds its distance to
    samples = [path]        # the path by under 1 %
    if len(path) > 1:
        a, b = path[:-1], path[1:]
        length = np.linalg.norm(b - a, axis=1)
        joined = (length <= max_gap) & (length > step)
        for k in np.flatnonzero(joined):
            t = np.arange(step, length[k], step) / length[k]
            samples.append(a[k] + t[:, None] * (b[k] - a[k]))
    d = cKDTree(np.concatenate(samples)).query(np.asarray(points, np.float64), k=1,
                                               distance_upper_bound=clearance, workers=-1)[0]
    near: Mask = d < clearance
    return near


def surface_gaussians(gs: GaussianScene, params: CleanParams = CleanParams(),
                      path: npt.NDArray[np.float64] | None = None) -> tuple[Mask, dict[str, Any]]:
    """(keep [N] bool, report) for the Gaussians of ``gs``; the report counts what each test
    removed and says whether the opacity test applied. ``path``: ``flight_path`` of the scan's
    cameras (without it the flight-path test does not run)."""
    keep, _, report = classify_gaussians(gs, params, path)
    return keep, report


def classify_gaussians(gs: GaussianScene, params: CleanParams = CleanParams(),
                       path: npt.NDArray[np.float64] | None = None) -> tuple[Mask, Mask, dict[str, Any]]:
    """(keep [N] bool, isolated [N] bool, report): ``keep`` as ``surface_gaussians``; the ones
    left out and not isolated are the faint ones (for pictures of what the cleaning did; those
    on the flight path count as isolated)."""
    n = len(gs)
    keep = np.ones(n, bool)
    report: dict[str, Any] = {"gaussians": n, "params": params.to_dict()}
    if n == 0:
        return keep, np.zeros(0, bool), {**report, "faint": 0, "isolated": 0, "kept": 0, "opacity_test": False,
                                         "on_flight_path": 0, "fog": 0}
    on_path = near_flight_path(gs.means, path, params.path_clearance, params.path_max_gap) \
        if path is not None else np.zeros(n, bool)
    report["on_flight_path"] = int(on_path.sum())
    report["flight_path_test"] = path is not None and params.path_clearance > 0
    opacity = gs.opacities
    faint = opacity < params.min_opacity
    share = float(faint.mean())
    report["faint_share"] = round(share, 4)
    report["opacity_test"] = bool(0.0 < share <= params.max_faint_share)
    if report["opacity_test"]:
        keep &= ~faint
    report["faint"] = int(n - keep.sum())
    fog = (2.0 * gs.scales.min(axis=1) >= params.fog_thickness) & (opacity < params.fog_max_opacity) & keep \
        if params.fog_thickness > 0 else np.zeros(n, bool)
    report["fog"] = int(fog.sum())
    keep &= ~fog & ~on_path
    detached = _detached(gs, params, keep, report)
    keep &= ~detached
    isolated = on_path | detached
    rows = np.flatnonzero(keep)
    unsupported = 0
    report["support_test"] = False
    if rows.size > params.k + 1:
        pts = gs.means[rows].astype(np.float64)
        support_k = min(params.support_k, rows.size - 1) if params.min_support > 0 else 0
        mean_d, near_d, near_opacity = _neighbours(cKDTree(pts), pts, opacity[rows], params.k, support_k)
        median = float(np.median(mean_d))
        largest = gs.scales[rows].max(axis=1)
        iso = (mean_d > params.isolation * median) & (mean_d > params.overlap * largest)
        if support_k:
            radius = np.maximum(params.isolation * median, params.overlap * largest)
            support = np.where(near_d <= radius[:, None], near_opacity, 0.0).sum(1)
            weak = support < params.min_support * float(np.median(support))
            unsupported = int((weak & ~iso).sum())
            report["support_test"] = unsupported >= params.min_unsupported_share * n
            if report["support_test"]:
                iso |= weak
        isolated[rows[iso]] = True
        report["median_knn_m"] = round(median, 5)
    keep &= ~isolated
    report["isolated"] = int((isolated & ~on_path & ~detached).sum())
    report["unsupported"] = unsupported  # found by the support test alone (removed if support_test)
    report["kept"] = int(keep.sum())
    if n - report["kept"] > params.max_removed_share * n:
        raise InputError(f"cleaning the splat would remove {1 - report['kept'] / n:.0%} of its {n} Gaussians "
                         f"(faint {report['faint']}, fog {report['fog']}, isolated {report['isolated']}, on the "
                         f"flight path {report['on_flight_path']}): this is not a splat with artifacts but one "
                         f"whose surfaces look like them; run the codebook with clean=off")
    return keep, isolated, report


def _detached(gs: GaussianScene, params: CleanParams, keep: Mask, report: dict[str, Any]) -> Mask:
    """[N] bool: the ``keep`` Gaussians with no surface element (flat: thinnest axis under
    ``flat_ratio`` of the largest, at least 0.5 opaque) within max(``detach_floor``, twice their
    own size); off (none, ``detach_test`` false) when surface elements are under
    ``min_flat_share`` of the kept ones, as in a splat of round Gaussians."""
    out = np.zeros(len(gs), bool)
    report["detach_test"], report["detached"] = False, 0
    if params.detach_floor <= 0 or not keep.any():
        return out
    scales = gs.scales
    largest = scales.max(axis=1)
    flat = keep & (scales.min(axis=1) < params.flat_ratio * largest) & (gs.opacities >= 0.5)
    report["flat_share"] = round(float(flat.sum() / keep.sum()), 4)
    if flat.sum() < max(params.min_flat_share * keep.sum(), 2):
        return out
    rows = np.flatnonzero(keep & (gs.opacities >= params.detach_min_opacity))
    radius = np.maximum(params.detach_floor, 4.0 * largest[rows])  # twice the 2-sigma size
    d, nn = cKDTree(gs.means[flat]).query(gs.means[rows], k=2, workers=-1)
    flat_rows = np.flatnonzero(flat)
    nearest = np.where(flat_rows[nn[:, 0]] == rows, d[:, 1], d[:, 0])  # not itself (at least 2 flat ones)
    out[rows[nearest > radius]] = True
    report["detach_test"], report["detached"] = True, int(out.sum())
    return out


def _neighbours(tree: cKDTree, pts: npt.NDArray[np.float64], opacity: npt.NDArray[np.float32], k: int,
                support_k: int, chunk: int = 200_000,
                ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float32]]:
    """One k-NN query for both tests, in chunks: ([N] mean distance to the ``k`` nearest others,
    [N, support_k] distances to the ``support_k`` nearest others and [N, support_k] their
    opacities; +inf and 0 where a point has fewer neighbours)."""
    want = max(k, support_k)
    mean_d = np.empty(len(pts))
    near_d = np.empty((len(pts), support_k))
    near_opacity = np.zeros((len(pts), support_k), opacity.dtype)
    for a in range(0, len(pts), chunk):
        d, nn = tree.query(pts[a:a + chunk], k=want + 1, workers=-1)
        d, nn = d[:, 1:], nn[:, 1:]
        mean_d[a:a + chunk] = d[:, :k].mean(axis=1)
        near_d[a:a + chunk] = d[:, :support_k]
        near_opacity[a:a + chunk] = opacity[np.minimum(nn[:, :support_k], len(pts) - 1)]
    return mean_d, near_d, near_opacity
