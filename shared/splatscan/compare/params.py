"""The comparison's parameters (frozen, documented, JSON-serialisable)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from splatscan.errors import InputError


@dataclass(frozen=True)
class CompareParams:
    """Registration and matching thresholds. Distances are in the base scan's world units
    (metres for metric scans: synthetic ones, or a capture scaled by the register)."""

    # -- registration ----------------------------------------------------------------------------
    voxel: float = 0.0
    """Voxel of the global (FPFH + RANSAC) step; 0: the base's extent / 120, clamped to [0.08, 0.3]."""
    ransac_iterations: int = 100000
    """RANSAC iterations of the global step (open3d's convergence criteria)."""
    ransac_trials: int = 3
    """Independent RANSAC runs (different seeds; the one that refines to the best fit wins)."""
    icp_voxel: float = 0.05
    """Voxel of the refinement on the static structure (walls, floor, ceiling: Gaussians in no object)."""
    min_overlap: float = 0.65
    """Refuse when less than this share of NEW's structure lies within 3 x icp_voxel of BASE's
    after the best alignment (the scans do not overlap: another building, another floor). Measured:
    re-scans of one building 0.97; two different corridors 0.50 (their floors and some walls fit)."""
    seed: int = 0
    """Seed of the global step (the comparison is reproducible)."""
    # -- matching --------------------------------------------------------------------------------
    max_match_distance: float = 3.0
    """Largest aligned centre distance for a same-label match (beyond: removed + added)."""
    size_weight: float = 0.5
    """Weight of the box-size term (mean |log size ratio|) against distance / max_match_distance."""
    max_size_ratio: float = 3.0
    """A same-label pair whose box sizes differ by more than this factor (mean over axes) is no match."""
    moved_min_m: float = 0.3
    """An asset is moved when its aligned centre moved more than this."""
    relabel_max_distance: float = 1.5
    """Leftover assets of different labels this close (centre to centre) are one asset relabelled
    (swapped for another class at the same place)."""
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
    min_n_masks: int = 0
    """Assets seen in fewer masks are left out of the comparison (listed under 'ignored'); 0 keeps all."""

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict | None) -> "CompareParams":
        d = dict(d or {})
        names = {f.name: f for f in fields(cls)}
        unknown = sorted(set(d) - set(names))
        if unknown:
            raise InputError(f"unknown comparison parameter(s) {unknown}; known: {sorted(names)}")
        out = {}
        for k, v in d.items():
            typ = type(getattr(cls(), k))
            try:
                out[k] = typ(v)
            except (TypeError, ValueError):
                raise InputError(f"comparison parameter {k}={v!r} is not a {typ.__name__}") from None
        return cls(**out)
