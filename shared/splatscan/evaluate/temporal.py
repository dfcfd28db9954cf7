"""Temporal F1 (paper Fig. 7): the association F1 inside consecutive windows of test views.

Windows are consecutive and non-overlapping, in the scan's view order (capture order). Each
window gets its own global Hungarian matching on its own pixels. Partial-window rule: a
trailing window with fewer than ``size`` views is dropped, except when the whole test set is
shorter than ``size``: then the one window holds every test view and is marked partial.
"""

from __future__ import annotations

from splatscan.evaluate.association import ViewOverlap, association_scores

WINDOW_SIZES = (10, 20, 50)
PARTIAL_WINDOW_RULE = ("consecutive non-overlapping windows in view order; a trailing partial window is "
                       "dropped, unless the test set is shorter than the window, then one partial window "
                       "holds all test views")


def windows(n_views: int, size: int) -> list[tuple[int, int, bool]]:
    """(start, stop, partial) index ranges over ``n_views`` ordered views."""
    if size < 1:
        raise ValueError(f"window size must be >= 1, got {size}")
    if n_views == 0:
        return []
    if n_views < size:
        return [(0, n_views, True)]
    return [(s, s + size, False) for s in range(0, n_views - size + 1, size)]


def temporal_f1(overlaps: list[ViewOverlap], sizes: tuple[int, ...] = WINDOW_SIZES) -> dict:
    """{"<size>": {"windows": [{"start", "stop", "first_view", "last_view", "f1", "partial"}],
    "mean_f1": float}} over ``overlaps`` taken in the given order."""
    out: dict[str, dict] = {}
    for size in sizes:
        rows = []
        vals: list[float] = []
        for start, stop, partial in windows(len(overlaps), size):
            chunk = overlaps[start:stop]
            f1: float | None
            if not any(len(o.gt_ids) for o in chunk):
                f1 = None  # no ground-truth object in the window: F1 undefined, left out of the mean
            else:
                f1 = association_scores(chunk)["pooled"].f1
                vals.append(f1)
            rows.append({"start": start, "stop": stop, "first_view": chunk[0].view, "last_view": chunk[-1].view,
                         "f1": f1, "partial": partial})
        out[str(size)] = {"windows": rows, "mean_f1": (sum(vals) / len(vals)) if vals else None}
    return out
