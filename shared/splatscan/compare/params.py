"""The comparison's parameters (frozen, documented, JSON-serialisable)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

from splatscan.errors import InputError


@dataclass(frozen=True)
class CompareParams:
    """Registration and matching thresholds. Distances are in the base scan's world units
    (metres for metric scans: synthetic ones, or a capture scaled by the register)."""

    # -- registration ----------------------------------------------------------------------------
    voxel: float = 0.0
    """Voxel of the global (FPFH + RANSAC) step; 0: the base's extent / 50, clamped to [0.15, 0.4]."""
    ransac_iterations: int = 20000
    """Most RANSAC iterations of the global step; it stops earlier once ``ransac_confidence`` is
    reached (open3d's convergence criteria)."""
    ransac_confidence: float = 0.999
    """RANSAC's stopping confidence (the chance that a sample of inliers was drawn)."""
    ransac_trials: int = 4
    """Independent RANSAC runs, at least; more (up to twice as many) until the best pose was reached
    by two runs. Each distinct pose is scored at the fine grid and the best one refined (a nearly
    symmetric building gives some runs its mirror pose)."""
    icp_voxel: float = 0.05
    """Voxel (at most a third of ``voxel``) of the refinement on the static structure (walls, floor,
    ceiling: Gaussians in no object)."""
    icp_points: int = 20000
    """NEW's points in the finest ICP passes (a fixed random subset of its icp_voxel grid; BASE's whole grid)."""
    min_overlap: float = 0.65
    """Refuse when less than this share of NEW's structure lies within 3 x icp_voxel of BASE's
    after the best alignment (the scans do not overlap: another building, another floor). Measured:
    re-scans of one building 0.97; two different corridors 0.50 (their floors and some walls fit)."""
    seed: int = 0
    """Seed of the global step (the comparison is reproducible)."""
    # -- matching --------------------------------------------------------------------------------
    max_match_distance: float = 3.0
    """Largest aligned centre distance for a same-label match (beyond: removed + added)."""
    max_move_distance: float = 30.0
    """Largest distance of a same-label pair whose both sides the splats confirm changed (the base
    asset gone from its place, the new one not there before): a move, to another room too."""
    size_weight: float = 0.5
    """Weight of the box-size term (mean |log size ratio|) against distance / max_match_distance."""
    max_size_ratio: float = 3.0
    """A same-label pair whose box sizes differ by more than this factor (mean over axes) is no match."""
    moved_min_m: float = 0.3
    """An asset is moved when its aligned centre moved more than this."""
    relabel_max_distance: float = 1.5
    """Assets of different labels this close (centre to centre) may be one asset relabelled
    (swapped for another class at the same place)."""
    relabel_cost: float = 0.5
    """Cost of a relabelled pair in the assignment, plus its distance / ``relabel_max_distance``
    (a same-label pair costs its distance / ``max_match_distance`` plus the size term)."""
    unmatched_cost: float = 1.0
    """Cost of an asset left without a partner (removed or added) in the assignment: a pair is
    formed while it costs less than leaving both of its assets alone."""
    verify_surfaces: bool = True
    """Check each removed / added / moved / relabelled claim against the splats (compare.surfaces):
    an asset whose Gaussians are still in the other splat did not change (the other codebook missed it)."""
    presence_radius: float = 0.0
    """A Gaussian is still there when the other splat has one this close (0: 1.5 x the base's
    median nearest-neighbour spacing)."""
    presence_colour: float = 0.12
    """... and of a colour within this RGB distance (0..1 channels)."""
    presence_min: float = 0.5
    """An asset is still there when at least this share of its Gaussians is."""
    verify_views: bool = True
    """Check each removed / added claim (after the splats) in the other capture's own views
    (compare.views): a claim no view of it sees is ``unverified``; one whose views mostly show a
    mask of the label there did not change."""
    views_min: int = 2
    """Views of the other capture that must see a claimed place for the claim to stand."""
    views_shown_min: float = 0.5
    """Share of those views with a mask of the label over the place above which the object is
    still there (the detector misses about half the time: most views agreeing is not noise)."""
    view_visible_min: float = 0.3
    """A view sees a place when at least this share of the asset's points in its frame are not
    behind the view's rendered depth (an object's far side is hidden by the object itself)."""
    fragment_gap: float = 0.1
    """A leftover removed / added asset whose box is this close to a same-label asset that changed
    the same way is a fragment of that object (``part_of``; compare.match.fold_fragments); 0: off."""
    describe_assets: bool = True
    """Pair a removal and an addition of one class as a move only when their shape and colour
    descriptors agree (compare.descriptors: box extents, mean colour, colour histogram, Gaussian
    size) as closely as those of the assets that stayed agree between the two captures."""
    descriptor_quantile: float = 0.95
    """The quantile of the stayed assets' descriptor distances that sets each part's tolerance ..."""
    descriptor_margin: float = 1.5
    """... times this margin (a moved object is seen from other places than one that stayed)."""
    descriptor_min_pairs: int = 5
    """Fewer stayed pairs than this: the tolerances are the floors below."""
    extent_tolerance_min: float = 0.15
    """Floor of the extent tolerance (mean |log ratio| of the sorted box extents: 0.15 ~ 16 %)."""
    colour_tolerance_min: float = 0.05
    """Floor of the mean-colour tolerance (RGB distance, 0..1 channels)."""
    histogram_tolerance_min: float = 0.15
    """Floor of the colour-histogram tolerance (1 - intersection of the 4x4x4 RGB histograms)."""
    gaussian_size_tolerance_min: float = 0.15
    """Floor of the Gaussian-size tolerance (|log ratio| of the median Gaussian sizes)."""
    descriptor_weight: float = 0.5
    """Weight of the descriptor score (mean distance over tolerance, at most 1 for a move) in a
    move's cost: of two alike candidates the more alike is paired."""
    min_n_masks: int = 0
    """Assets seen in fewer masks are left out of the comparison (listed under 'ignored'); 0 keeps all."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> CompareParams:
        d = dict(d or {})
        names = {f.name: f for f in fields(cls)}
        unknown = sorted(set(d) - set(names))
        if unknown:
            raise InputError(f"unknown comparison parameter(s) {unknown}; known: {sorted(names)}")
        out: dict[str, Any] = {}
        for k, v in d.items():
            typ = type(getattr(cls(), k))
            try:
                out[k] = typ(v)
            except (TypeError, ValueError):
                raise InputError(f"comparison parameter {k}={v!r} is not a {typ.__name__}") from None
        return cls(**out)
