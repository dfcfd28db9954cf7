"""Checking a claimed change against the splats themselves.

A codebook misses objects and splits others, differently in each capture (the detector sees
each object in other views), so "in one inventory, not in the other" is not yet "removed" or
"added". Before a claim is reported, the asset's own Gaussians are looked up in the other
scan's splat (aligned): a Gaussian is *still there* when the other splat has an opaque Gaussian
within ``presence_radius`` of it with a similar colour (RGB distance below ``presence_colour``:
a removed red extinguisher leaves the beige wall behind it, a few centimetres further and
another colour). An asset whose Gaussians are mostly (``presence_min``) still there did not
change; the comparison says so (``class: unchanged``, ``evidence: surfaces``) instead of a
removal or an addition the other codebook only failed to see.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from splatscan.compare.match import Record
    from splatscan.compare.views import Look

Floats = npt.NDArray[np.floating[Any]]


class Surfaces:
    """One splat's opaque Gaussians in the base frame, for presence queries."""

    def __init__(self, means: npt.ArrayLike, colors: npt.ArrayLike) -> None:
        self.means = np.asarray(means, np.float64)
        self.colors = np.asarray(colors, np.float64)
        self.tree = cKDTree(self.means)

    def presence(self, points: Floats, colors: Floats, radius: float, colour_tol: float, k: int = 8) -> float:
        """Share of ``points`` with a Gaussian of this splat within ``radius`` of a similar colour."""
        if len(points) == 0:
            return 0.0
        d, idx = self.tree.query(points, k=k, distance_upper_bound=radius)
        ok = np.isfinite(d)
        idx = np.where(ok, idx, 0)
        cd = np.linalg.norm(self.colors[idx] - colors[:, None, :], axis=2)
        return float(np.mean(np.any(ok & (cd < colour_tol), axis=1)))


def median_spacing(means: Floats, sample: int = 20000, seed: int = 0) -> float:
    """Median distance between a Gaussian and its nearest neighbour (a splat's sampling step)."""
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(means), size=min(sample, len(means)), replace=False)
    tree = cKDTree(means)
    d, _ = tree.query(means[pick], k=2)
    return float(np.median(d[:, 1]))


def asset_points(groups: Mapping[int, npt.NDArray[np.integer[Any]]] | None, oid: int | None, means: Floats,
                 colors: Floats, opaque: npt.NDArray[np.bool_], limit: int = 3000,
                 seed: int = 0) -> tuple[Floats, Floats]:
    """(points, colours) of an asset's opaque Gaussians, at most ``limit`` (a fixed subsample)."""
    if groups is None or oid is None or oid not in groups:
        return np.zeros((0, 3)), np.zeros((0, 3))
    idx = groups[oid]
    idx = idx[(idx < len(means))]
    idx = idx[opaque[idx]]
    if len(idx) > limit:
        idx = np.sort(np.random.default_rng([seed, int(oid)]).choice(idx, size=limit, replace=False))
    return means[idx], colors[idx]


def _half(r: Record, side: str, cls: str, evidence: str) -> Record:
    """One side of a pair claim as its own record (``side``: "base" or "new")."""
    h = dict(r)
    h.update({"class": cls, "displacement_m": None, "distance_m": None, "cost": None, "evidence": evidence,
              "pairing": {"by": "split", "pair": r.get("pairing")}})
    if side == "base":
        h.update({"new_id": None, "label": r["base_label"], "new_center": None, "new_present_before": None})
    else:
        h.update({"base_id": None, "base_label": None, "base_center": None, "base_still_present": None})
    return h


STILL = "surfaces: still in the new splat (not in its inventory)"
BEFORE = "surfaces: already in the baseline splat (not in its inventory)"
GONE = "surfaces: gone from the new splat"
NEW = "surfaces: not in the baseline splat"


def verify(records: list[Record], base_presence: Callable[[int], float], new_presence: Callable[[int], float],
           presence_min: float) -> None:
    """Rewrite claims the splats contradict (in place). ``base_presence(base_id)``: share of the
    base asset's Gaussians still in the new splat; ``new_presence(new_id)``: share of the new
    asset's Gaussians already in the base splat.

    - removed, but still there → unchanged; added, but there before → unchanged;
    - moved or relabelled, but the base asset is still at its place → the pair splits: the base
      asset unchanged, the new one added (or unchanged, when its place was occupied before too);
      a relabelled pair whose base asset is still there is one object the detector renamed
      (unchanged, ``label_changed``);
    - moved or relabelled, the base asset gone but the new one's place occupied before → the base
      asset removed, the new one unchanged."""
    out = []
    for r in records:
        cls = r["class"]
        if r.get("follows") is not None:  # follows another record (a piece, carried): decided with it
            out.append(r)
            continue
        bp = base_presence(r["base_id"]) if r["base_id"] is not None else None
        npb = new_presence(r["new_id"]) if r["new_id"] is not None else None
        r["base_still_present"] = None if bp is None else round(bp, 3)
        r["new_present_before"] = None if npb is None else round(npb, 3)
        b_here = bp is not None and bp >= presence_min
        n_before = npb is not None and npb >= presence_min
        if cls == "removed" and b_here:
            r.update({"class": "unchanged", "evidence": STILL})
        elif cls == "added" and n_before:
            r.update({"class": "unchanged", "evidence": BEFORE})
        elif cls == "relabelled" and b_here and r["distance_m"] is not None and r["distance_m"] <= 0.5 and not n_before:
            r.update({"class": "unchanged", "evidence": "surfaces: the same object, the detector changed its label",
                      "label_changed": True})
        elif cls in ("moved", "relabelled") and b_here:
            out += [_half(r, "base", "unchanged", STILL),
                    _half(r, "new", "unchanged" if n_before else "added", BEFORE if n_before else NEW)]
            continue
        elif cls in ("moved", "relabelled") and n_before:
            out += [_half(r, "base", "removed", GONE), _half(r, "new", "unchanged", BEFORE)]
            continue
        else:
            r.setdefault("evidence", "inventory")
        out.append(r)
    records[:] = out


def check_views(records: list[Record], removed_look: Callable[[Record], Look], added_look: Callable[[Record], Look],
                views_min: int, shown_min: float) -> int:
    """Removed / added claims against the other capture's views (in place; returns how many were
    looked up). ``removed_look(record)`` / ``added_look(record)``: a ``compare.views.Look`` of the
    place in NEW's / BASE's views.

    - fewer than ``views_min`` views see the place: ``unverified`` (``claim`` keeps what was
      claimed) — the other capture never looked there, so it cannot say;
    - at least ``shown_min`` of them show a mask of the label over the place: ``unchanged``
      (the other capture's detector still sees it; its inventory lacks it);
    - else the claim stands, with the views as its evidence."""
    n = 0
    for r in records:
        cls = r["class"]
        if cls not in ("removed", "added") or r.get("follows") is not None:
            continue
        look = removed_look(r) if cls == "removed" else added_look(r)
        n += 1
        r["views"] = look.to_json()
        other = "new" if cls == "removed" else "baseline"
        if look.views < views_min:
            r.update({"class": "unverified", "claim": cls,
                      "evidence": f"views: {look.views} of the {other} capture's views see the place "
                                  f"({look.checked} have it in frame); cannot tell"})
        elif look.share_shown >= shown_min:
            r.update({"class": "unchanged", "claim": cls,
                      "evidence": f"views: {look.shown} of {look.views} {other} views that see the place show "
                                  f"a {r['label'] if cls == 'added' else r['base_label']} there"})
    return n
