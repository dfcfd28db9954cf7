"""Assets of two aligned results, matched and classified (docs/rescans.md).

An asset's position and size come from its Gaussians (``object_gaussians.npz``) in the base
frame: the centre and the extents of the box between the 2nd and 98th percentile on each axis
(stray Gaussians do not move it); codebook.json's centre and box where a result has no npz.

1. Same-label Hungarian matching (scipy ``linear_sum_assignment``): cost = aligned centre
   distance / ``max_match_distance`` + ``size_weight`` x mean |log size ratio|; pairs further
   than ``max_match_distance`` or whose sizes differ by more than ``max_size_ratio`` are no match.
2. Leftovers of different labels within ``relabel_max_distance`` (a second Hungarian) are one
   asset relabelled (swapped for another class at the same place, or the detector changed its mind).
3. Matched pairs are ``moved`` when the centre moved more than ``moved_min_m`` (with the
   displacement vector, base frame), else ``unchanged``; base leftovers are ``removed``, new
   leftovers ``added``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from splatscan.compare.params import CompareParams

CLASSES = ("unchanged", "moved", "removed", "added", "relabelled")
_BIG = 1e9


@dataclass
class Asset:
    id: int
    label: str
    center: np.ndarray  # base frame
    lo: np.ndarray  # base frame, robust box
    hi: np.ndarray
    n_masks: int
    confidence: float

    @property
    def size(self) -> np.ndarray:
        return np.maximum(self.hi - self.lo, 1e-3)


def assets_of(codebook: dict, groups: dict[int, np.ndarray] | None, means: np.ndarray | None, to_base) -> list[Asset]:
    """Assets in the base frame; ``to_base`` maps this result's world points to the base's."""
    out = []
    for o in codebook["objects"]:
        oid = int(o["id"])
        idx = groups.get(oid) if groups is not None else None
        if idx is not None and means is not None and len(idx):
            pts = to_base(means[idx[idx < len(means)]])
        else:
            pts = None
        if pts is not None and len(pts):
            lo, hi = np.percentile(pts, 2, axis=0), np.percentile(pts, 98, axis=0)
        else:
            corners = np.array([[x, y, z] for x in (o["bbox_min"][0], o["bbox_max"][0])
                                for y in (o["bbox_min"][1], o["bbox_max"][1])
                                for z in (o["bbox_min"][2], o["bbox_max"][2])], np.float64)
            c = to_base(corners)
            lo, hi = c.min(axis=0), c.max(axis=0)
        out.append(Asset(oid, str(o["label"]), 0.5 * (lo + hi), lo, hi, int(o.get("n_masks") or 0),
                         float(o.get("confidence") or 0.0)))
    return out


def _pair_cost(b: Asset, n: Asset, params: CompareParams) -> float:
    d = float(np.linalg.norm(n.center - b.center))
    if d > params.max_match_distance:
        return _BIG
    ratio = float(np.mean(np.abs(np.log(n.size / b.size))))
    if ratio > np.log(params.max_size_ratio):
        return _BIG
    return d / params.max_match_distance + params.size_weight * ratio


def _hungarian(cost: np.ndarray) -> list[tuple[int, int]]:
    if cost.size == 0:
        return []
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if cost[r, c] < _BIG]


def match_assets(base: list[Asset], new: list[Asset], params: CompareParams = CompareParams()) -> list[dict]:
    """One record per asset: {class, base_id, new_id, label, base_label, displacement_m, distance_m,
    cost}; base and new ids are each result's codebook ids."""
    records: list[dict] = []
    cost = np.full((len(base), len(new)), _BIG)
    for i, b in enumerate(base):
        for j, n in enumerate(new):
            if b.label == n.label:
                cost[i, j] = _pair_cost(b, n, params)
    pairs = _hungarian(cost)
    used_b, used_n = {i for i, _ in pairs}, {j for _, j in pairs}
    rest_b = [i for i in range(len(base)) if i not in used_b]
    rest_n = [j for j in range(len(new)) if j not in used_n]
    relabel = np.full((len(rest_b), len(rest_n)), _BIG)
    for a, i in enumerate(rest_b):
        for c, j in enumerate(rest_n):
            d = float(np.linalg.norm(new[j].center - base[i].center))
            if base[i].label != new[j].label and d <= params.relabel_max_distance:
                relabel[a, c] = d
    relabelled = [(rest_b[a], rest_n[c]) for a, c in _hungarian(relabel)]
    for i, j in pairs + relabelled:
        b, n = base[i], new[j]
        disp = n.center - b.center
        dist = float(np.linalg.norm(disp))
        if b.label != n.label:
            cls = "relabelled"
        else:
            cls = "moved" if dist > params.moved_min_m else "unchanged"
        records.append({"class": cls, "base_id": b.id, "new_id": n.id, "label": n.label, "base_label": b.label,
                        "displacement_m": [round(float(v), 4) for v in disp], "distance_m": round(dist, 4),
                        "base_center": [round(float(v), 4) for v in b.center],
                        "new_center": [round(float(v), 4) for v in n.center],
                        "cost": round(float(cost[i, j]), 4) if cls != "relabelled" else None})
    done_b = {i for i, _ in pairs + relabelled}
    done_n = {j for _, j in pairs + relabelled}
    for i, b in enumerate(base):
        if i not in done_b:
            records.append({"class": "removed", "base_id": b.id, "new_id": None, "label": b.label,
                            "base_label": b.label, "displacement_m": None, "distance_m": None,
                            "base_center": [round(float(v), 4) for v in b.center], "new_center": None, "cost": None})
    for j, n in enumerate(new):
        if j not in done_n:
            records.append({"class": "added", "base_id": None, "new_id": n.id, "label": n.label, "base_label": None,
                            "displacement_m": None, "distance_m": None, "base_center": None,
                            "new_center": [round(float(v), 4) for v in n.center], "cost": None})
    order = {c: k for k, c in enumerate(("moved", "removed", "added", "relabelled", "unchanged"))}
    records.sort(key=lambda r: (order[r["class"]], r["base_id"] if r["base_id"] is not None else 1 << 30,
                                r["new_id"] if r["new_id"] is not None else 1 << 30))
    return records
