"""The design check's settings (``splatscan design-check``, the ``design_check`` stage)."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class DesignParams:
    max_ifc_mb: float = 200.0
    """Largest design model read, in MB (10^6 bytes); a larger file is refused before parsing."""
    frame: str = "auto"
    """auto: fit the design's frame to the register's building frame (storeys, then a robust
    rigid 2D fit of same-class positions); building: the design is already in the building
    frame (a model exported from this register), only checked."""
    installed_m: float = 0.5
    """An asset of the element's class within this distance (plus ``installed_share`` of the
    element's length) of the designed place makes it installed."""
    installed_share: float = 0.3
    """Share of the element's box length added to ``installed_m`` (a 2 m counter may sit 0.8 m off)."""
    displaced_m: float = 3.0
    """An unmatched asset of the element's class on its storey at most this far is the element, displaced."""
    displaced_across_weight: float = 2.0
    """For an element that hangs on a wall (box width under 0.3 m), the way from the designed
    place to a displaced asset counts its part off the wall this many times (a door moved along
    its wall before one on the wall across the corridor); 1: the plain distance."""
    shape_ratio: float = 2.5
    """An asset whose box is more than this many times the largest designed element of its class
    in length or height (plus ``shape_margin_m``) is ``misshapen``: joined to something else, no
    displaced element's and not reported ``not_in_design`` (a merge of two neighbours is twice one)."""
    shape_margin_m: float = 0.2
    """Added to ``shape_ratio`` times the designed size (a 0.3 m sign may read 0.95 m long)."""
    align_inlier_m: float = 0.4
    """A same-class position pair within this distance after the fit counts for it."""
    align_max_rms_m: float = 0.25
    """The alignment is trusted only when the matched pairs' RMS residual is at most this."""
    align_min_pairs: int = 4
    """... and at least this many pairs agree."""
    align_min_share: float = 0.25
    """... and they are at least this share of the smaller of the design's and the scan's counts."""
    seen_views: int = 3
    """A place is seen when at least this many views look at it unobstructed and meet a surface there."""
    mask_evidence_views: int = 2
    """An element with no asset whose class the detector's masks (SCAN/masks) show at its place in
    at least this many views is installed (the detector saw it; the register has no asset of it);
    0: never."""
    occupied_std_m: float = 0.01
    """A seen place with no asset where the Gaussians at one wall, floor or ceiling (or those
    clear of them) have a smallest principal spread of at least this (not a flat surface) is
    ``unverified``, not ``missing``."""
    min_confidence: float = 0.25
    """Assets the codebook is less sure of are ``unconfirmed``, never ``not_in_design`` (as in the checks)."""
    max_view_range_m: float = 10.0
    """Views farther than this from a place do not count as having seen it."""

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def max_ifc_bytes(self) -> int:
        return int(self.max_ifc_mb * 1e6)
