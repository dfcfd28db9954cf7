"""Re-anchoring: which asset of this job is the one an edit was made on (on another job).

The splat is the same across codebook runs of one scan, so the Gaussian rows an asset holds are
the strongest evidence: the asset whose rows overlap the edit's ``before`` rows most (Jaccard)
is the one, when that overlap is at least :data:`MIN_JACCARD` and no other asset comes close.
Without rows (an edit record that has none) the re-scan matcher's box evidence decides: the
gap between the boxes, the centre distance and the sorted extents relative to the size
(``splatscan.compare``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from splatscan.compare.descriptors import sorted_extent
from splatscan.compare.match import Asset, box_gap
from splatscan.corrections.edits import AssetState
from splatscan.corrections.state import CorrectedAsset, Rows

MIN_JACCARD = 0.5  # rows shared / rows in either: at least half in common
AMBIGUOUS = 0.8  # a runner-up within this share of the best makes the match ambiguous
MAX_BOX_COST = 0.5  # box evidence: centre distance and extent change, relative to the size


@dataclass(frozen=True)
class Anchor:
    """Where a ``before`` state went: ``asset_id`` (None when not found or ambiguous), the
    evidence (``rows`` or ``box``), its score, and a sentence for a conflict."""

    asset_id: int | None
    reason: str  # "matched", "not_found", "ambiguous"
    evidence: str
    score: float
    detail: str


def jaccard(a: Rows, b: Rows) -> float:
    """|a ∩ b| / |a ∪ b| of two sorted row arrays (0 when both are empty)."""
    if not len(a) and not len(b):
        return 0.0
    inter = int(np.isin(a, b, assume_unique=True).sum())
    return inter / (len(a) + len(b) - inter)


def asset_of_state(s: AssetState) -> Asset:
    lo, hi = np.asarray(s.bbox_min, np.float64), np.asarray(s.bbox_max, np.float64)
    return Asset(s.id, s.label, np.asarray(s.center, np.float64), lo, hi, 0, 0.0)


def asset_of(a: CorrectedAsset) -> Asset:
    lo, hi = np.asarray(a.bbox_min, np.float64), np.asarray(a.bbox_max, np.float64)
    return Asset(a.object_id, a.label, np.asarray(a.center, np.float64), lo, hi, a.n_masks, a.confidence)


def box_cost(s: AssetState, a: CorrectedAsset) -> float:
    """How far apart two boxes are, relative to the edited asset's size: the gap between the boxes,
    the centre distance and the change of the sorted extents; a label change adds 0.25."""
    sa, aa = asset_of_state(s), asset_of(a)
    scale = float(np.linalg.norm(sa.size))
    ext = float(np.abs(sorted_extent(sa.lo, sa.hi) - sorted_extent(aa.lo, aa.hi)).max())
    centre = float(np.linalg.norm(sa.center - aa.center))
    return (box_gap(sa, aa) + 0.5 * centre + 0.5 * ext) / max(scale, 1e-6) + (0.25 if s.label != a.label else 0.0)


def _by_rows(s: AssetState, candidates: Sequence[tuple[CorrectedAsset, Rows]]) -> Anchor:
    want = np.asarray(s.gaussians, np.int64)
    scored = sorted(((jaccard(want, rows), a.object_id) for a, rows in candidates if len(rows)), reverse=True)
    if not scored or scored[0][0] < MIN_JACCARD:
        best = f"{scored[0][0]:.2f} (asset {scored[0][1]})" if scored else "none"
        return Anchor(
            None,
            "not_found",
            "rows",
            scored[0][0] if scored else 0.0,
            f"no asset shares half of asset {s.id}'s {len(want)} Gaussians (best Jaccard {best})",
        )
    if len(scored) > 1 and scored[1][0] >= AMBIGUOUS * scored[0][0]:
        return Anchor(
            None,
            "ambiguous",
            "rows",
            scored[0][0],
            f"assets {scored[0][1]} and {scored[1][1]} both hold asset {s.id}'s Gaussians "
            f"(Jaccard {scored[0][0]:.2f}, {scored[1][0]:.2f})",
        )
    return Anchor(scored[0][1], "matched", "rows", scored[0][0], f"Gaussian Jaccard {scored[0][0]:.2f}")


def _by_box(s: AssetState, candidates: Sequence[tuple[CorrectedAsset, Rows]]) -> Anchor:
    scored = sorted((box_cost(s, a), a.object_id) for a, _ in candidates)
    if not scored or scored[0][0] > MAX_BOX_COST:
        best = f"{scored[0][0]:.2f} (asset {scored[0][1]})" if scored else "none"
        return Anchor(
            None,
            "not_found",
            "box",
            scored[0][0] if scored else float("inf"),
            f"no asset's box is near asset {s.id}'s '{s.label}' box (best cost {best})",
        )
    if len(scored) > 1 and scored[0][0] >= AMBIGUOUS * scored[1][0]:
        return Anchor(
            None,
            "ambiguous",
            "box",
            scored[0][0],
            f"assets {scored[0][1]} and {scored[1][1]} are both near asset {s.id}'s box "
            f"(cost {scored[0][0]:.2f}, {scored[1][0]:.2f})",
        )
    return Anchor(scored[0][1], "matched", "box", scored[0][0], f"box cost {scored[0][0]:.2f}")


def anchor(s: AssetState, candidates: Sequence[tuple[CorrectedAsset, Rows]]) -> Anchor:
    """The candidate (asset, its rows) that is ``s``: by Gaussian rows when ``s`` has them and
    the candidates do, else by boxes."""
    if s.gaussians and any(len(rows) for _, rows in candidates):
        return _by_rows(s, candidates)
    return _by_box(s, candidates)
