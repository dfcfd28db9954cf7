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

A record that is no change of its own but follows another asset's record says so in ``follows``:
``{"side": "base" | "new", "id": <that asset's codebook id on this side>, "reason": ...}``
(``piece_of``: one object the codebook split, matched as its host; ``carried``: inside a moved
asset's box, moved with it; ``fragment``: a leftover touching a changed asset of its label,
``fold_fragments``); ``None`` for every other record. Every asset has exactly one record on its
side, so ``follows`` always names an existing record (``record_index``); the comparison turns it
into ``{"asset_id", "reason"}`` once the stable ids are given (compare.run).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, TypedDict

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from splatscan.compare.descriptors import Descriptor, Tolerances, calibrate
from splatscan.compare.descriptors import compare as compare_descriptors
from splatscan.compare.params import CompareParams

CLASSES = ("unchanged", "moved", "removed", "added", "relabelled")
FOLLOW_REASONS = ("piece_of", "carried", "fragment")
_BIG = 1e9
F64 = npt.NDArray[np.float64]
Record = dict[str, Any]
"""One asset's record (changes.json's ``changes``; JSON values, keys added as the comparison goes)."""
Pairing = dict[str, Any]
"""What decided a record (its ``pairing``: ``by`` and the evidence measured)."""


class Follows(TypedDict):
    """A record's ``follows`` before the stable ids are given (``follows``)."""

    side: str
    id: int
    reason: str


@dataclass
class Asset:
    id: int
    label: str
    center: F64  # base frame
    lo: F64  # base frame, robust box
    hi: F64
    n_masks: int
    confidence: float
    descriptor: Descriptor | None = None  # its Gaussians' colours and sizes (compare.descriptors)

    @property
    def size(self) -> F64:
        out: F64 = np.maximum(self.hi - self.lo, 1e-3)
        return out


def assets_of(codebook: Mapping[str, Any], groups: Mapping[int, npt.NDArray[np.integer[Any]]] | None,
              means: npt.NDArray[np.floating[Any]] | None,
              to_base: Callable[[npt.NDArray[np.floating[Any]]], F64]) -> list[Asset]:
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


def _pair_cost(b: Asset, n: Asset, params: CompareParams, gate: float | None = None,
               scale: float | None = None) -> float:
    """Distance over ``scale`` (``max_match_distance``) plus the size term; _BIG beyond the gate."""
    d = float(np.linalg.norm(n.center - b.center))
    if d > (params.max_match_distance if gate is None else gate):
        return _BIG
    ratio = float(np.mean(np.abs(np.log(n.size / b.size))))
    if ratio > np.log(params.max_size_ratio):
        return _BIG
    return d / (params.max_match_distance if scale is None else scale) + params.size_weight * ratio


def _move_cost(b: Asset, n: Asset, params: CompareParams, far: float) -> float:
    """A pair whose both places changed: gated at ``far`` (a move to another room), costing the
    near pairs' distance term up to ``max_match_distance`` plus the distance over ``far``, so that
    it grows with the distance all the way and a far candidate never undercuts a nearer one
    (under 2 x ``unmatched_cost`` up to ``far``); plus the size term."""
    base = _pair_cost(b, n, params, far, scale=far)
    if base >= _BIG:
        return base
    d = float(np.linalg.norm(n.center - b.center))
    return base + min(d, params.max_match_distance) / params.max_match_distance


def _hungarian(cost: F64) -> list[tuple[int, int]]:
    if cost.size == 0:
        return []
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=False) if cost[r, c] < _BIG]


def _assign(cost: F64, unmatched: float) -> list[tuple[int, int]]:
    """Minimum-cost pairs of ``cost`` [B, N] (_BIG: no pair), each asset left alone costing
    ``unmatched``: the square problem with one dummy partner per asset."""
    nb, nn = cost.shape
    if nb == 0 or nn == 0:
        return []
    full = np.full((nb + nn, nn + nb), _BIG)
    full[:nb, :nn] = cost
    full[:nb, nn:][np.diag_indices(nb)] = unmatched
    full[nb:, :nn][np.diag_indices(nn)] = unmatched
    full[nb:, nn:] = 0.0
    rows, cols = linear_sum_assignment(full)
    return sorted((int(r), int(c)) for r, c in zip(rows, cols, strict=False) if r < nb and c < nn and cost[r, c] < _BIG)


def _mixed(bh: bool | None, nb: bool | None) -> bool:
    """One side still where it was, the other new where it is: not one object."""
    return bh is not None and nb is not None and bh != nb


def match_assets(base: list[Asset], new: list[Asset], params: CompareParams | None = None,
                 base_here: Mapping[int, bool | None] | None = None,
                 new_before: Mapping[int, bool | None] | None = None,
                 tolerances: Tolerances | None = None) -> list[Record]:
    """One record per asset: {class, base_id, new_id, label, base_label, displacement_m, distance_m,
    cost, pairing}; base and new ids are each result's codebook ids.

    ``base_here`` / ``new_before`` ({id: bool}, from the splats, compare.surfaces): whether a base
    asset is still at its place in the new splat, whether a new asset's place was occupied in the
    base splat. With them, a pair whose one side stayed and whose other side is new is no match
    (it would pair an object that did not change with one that did), and a pair whose both sides
    changed — gone from one place, new at another — may be as far apart as ``max_move_distance``
    (a move to another room) when the two assets' descriptors are alike (compare.descriptors;
    ``tolerances``: calibrated on these assets when not given); without them every pair is gated
    by ``max_match_distance``. ``pairing`` says what decided each record (docs/rescans.md)."""
    params = params or CompareParams()
    base_here, new_before = base_here or {}, new_before or {}
    base_parts = split_parts(base, {a.id: base_here.get(a.id) is False for a in base}, params.fragment_gap)
    new_parts = split_parts(new, {a.id: new_before.get(a.id) is False for a in new}, params.fragment_gap)
    if params.describe_assets and tolerances is None:
        tolerances = calibrate(base, new, base_here, new_before, params)
    ev = _Evidence(with_parts(base, base_parts), with_parts(new, new_parts),
                   tolerances if params.describe_assets else None)
    records = _match_whole(base, new, params, base_here, new_before, set(base_parts), set(new_parts), ev)
    # every asset that is no piece has a record now (its own, or one carried by a move); a
    # piece's host is never a piece itself (split_parts), but it may be carried: the piece then
    # takes the class of the record at the end of its host's chain
    index = record_index(records)
    for side, assets, parts in (("base", base, base_parts), ("new", new, new_parts)):
        for k, h in parts.items():
            a, host_id = assets[k], assets[h].id
            root = root_record(index, index[(side, host_id)])
            records.append({**_follower_record(a, side, root, follows(side, host_id, "piece_of")),
                            "evidence": f"part: of {side} asset {host_id} ({a.label}), one object split by the "
                                        f"codebook (touching its box, both changed)"})
    return _sorted(records)


def with_parts(assets: list[Asset], parts: dict[int, int]) -> list[Asset]:
    """``assets`` with each host of pieces (``split_parts``) as the whole object: its box the union
    of the pieces' boxes, its descriptor theirs merged (what a descriptor comparison sees)."""
    out = list(assets)
    for k, h in parts.items():
        a, host = assets[k], out[h]
        desc = host.descriptor
        if desc is not None and a.descriptor is not None:
            desc = desc.merged(a.descriptor)
        lo, hi = np.minimum(host.lo, a.lo), np.maximum(host.hi, a.hi)
        out[h] = replace(host, lo=lo, hi=hi, center=0.5 * (lo + hi), descriptor=desc)
    return out


def follows(side: str, asset_id: int, reason: str) -> Follows:
    """A record's ``follows``: the asset (codebook id on ``side``) whose record it follows, and why."""
    if reason not in FOLLOW_REASONS:
        raise ValueError(f"follows: reason {reason!r} is none of {FOLLOW_REASONS}")
    return {"side": side, "id": int(asset_id), "reason": reason}


def record_index(records: list[Record]) -> dict[tuple[str, int], Record]:
    """{(side, codebook id): the record of that asset} over ``records``."""
    index: dict[tuple[str, int], Record] = {}
    for r in records:
        for side in ("base", "new"):
            if r.get(f"{side}_id") is not None:
                index[(side, r[f"{side}_id"])] = r
    return index


def followed(index: Mapping[tuple[str, int], Record], r: Record) -> Record | None:
    """The record ``r`` follows (None for a record of its own, or when that record is gone)."""
    f = r.get("follows")
    return None if f is None else index.get((f["side"], f["id"]))


def root_record(index: Mapping[tuple[str, int], Record], r: Record) -> Record:
    """The end of ``r``'s ``follows`` chain: the record whose class it takes (``r`` itself for a
    record of its own)."""
    seen = {id(r)}
    while (host := followed(index, r)) is not None and id(host) not in seen:
        seen.add(id(host))
        r = host
    return r


def _follower_record(a: Asset, side: str, host: Record, follow: Follows) -> Record:
    """The record of asset ``a`` (on ``side``) that follows ``host``'s record: its class and move."""
    centre = [round(float(v), 4) for v in a.center]
    return {"class": host["class"], "base_id": a.id if side == "base" else None,
            "new_id": a.id if side == "new" else None, "label": a.label,
            "base_label": a.label if side == "base" else None,
            "displacement_m": host["displacement_m"], "distance_m": host["distance_m"],
            "base_center": centre if side == "base" else None, "new_center": centre if side == "new" else None,
            "cost": None, "follows": follow, "pairing": None}


def split_parts(assets: list[Asset], changed: dict[int, bool], gap: float) -> dict[int, int]:
    """{index of a part: index of its host}: a same-label asset whose box touches (within ``gap``)
    or overlaps a larger one's, where both changed on their side (``changed``: gone from the base's
    place, new at the new one's), is a piece of that object the codebook made an asset of its own
    (one changed object, not two changed side by side). Matched as one asset, the host; the part
    follows it. One stacked on the other (``stacked``: one footprint, any height apart) is a piece
    too: the codebook split an object above and below a part it did not hold (a door above and
    below its window, a floor lamp's base and shade). Assets still at their place are left as they
    are: an object the codebook merged with its neighbours holds them in its box without being them."""
    order = sorted(range(len(assets)), key=lambda k: (-float(np.prod(assets[k].size)), assets[k].id))
    host: dict[int, int] = {}
    for pos, k in enumerate(order):
        a = assets[k]
        for h in order[:pos]:
            b = assets[h]
            if h in host or b.label != a.label:
                continue
            if gap > 0 and changed.get(a.id) and changed.get(b.id) and (box_gap(a, b) <= gap or stacked(a, b)):
                host[k] = h
                break
    return host


@dataclass
class _Evidence:
    """What the descriptors say about the pairs (``match_assets``): the assets as whole objects
    (``with_parts``), the tolerances (None: descriptors not used), and per pair / leftover what
    was measured."""

    base: list[Asset]
    new: list[Asset]
    tolerances: Tolerances | None
    pairs: dict[tuple[int, int], Pairing] = field(default_factory=dict)
    rejected: dict[tuple[str, int], list[dict[str, Any]]] = field(default_factory=dict)

    def move(self, i: int, j: int, cost: float, params: CompareParams) -> float:
        """The cost of a move between base ``i`` and new ``j`` whose both places changed, after the
        descriptors: farther than ``max_match_distance`` apart they must be alike (else _BIG); a
        nearer pair's descriptors only add to its cost (a piece-split or half-seen object's
        colours drift, and a near move needs no identity check beyond its place). Records the
        evidence."""
        if self.tolerances is None or cost >= _BIG:
            return cost
        b, n = self.base[i], self.new[j]
        dist = compare_descriptors(b, n)
        if dist is None:
            self.pairs[(i, j)] = {"by": "both_changed", "descriptor": None, "alike": None}
            return cost
        rounded = {k: round(v, 4) for k, v in dist.items()}
        score = self.tolerances.score(dist)
        apart = float(np.linalg.norm(n.center - b.center))
        if not self.tolerances.alike(dist) and apart <= params.max_match_distance:
            self.pairs[(i, j)] = {"by": "both_changed", "descriptor": rounded, "alike": False,
                                  "score": round(score, 4), "near": True}
            return cost + params.descriptor_weight * score
        if not self.tolerances.alike(dist):
            far = round(apart, 3)
            why = self.tolerances.beyond(dist)
            self.rejected.setdefault(("base", i), []).append({"new_id": n.id, "distance_m": far, "beyond": why})
            self.rejected.setdefault(("new", j), []).append({"base_id": b.id, "distance_m": far, "beyond": why})
            return _BIG
        self.pairs[(i, j)] = {"by": "both_changed", "descriptor": rounded, "alike": True,
                              "score": round(score, 4)}
        return cost + params.descriptor_weight * score

    def of_pair(self, i: int, j: int) -> Pairing:
        """What decided a same-label pair (a relabelled one is ``same_place``, _pair_record)."""
        return self.pairs.get((i, j), {"by": "near"})

    def of_leftover(self, side: str, k: int) -> Pairing:
        rej = sorted(self.rejected.get((side, k), []), key=lambda r: r["distance_m"])
        return {"by": "unpaired", **({"rejected": rej[:3]} if rej else {})}


def _costs(base: list[Asset], new: list[Asset], params: CompareParams, base_here: Mapping[int, bool | None],
           new_before: Mapping[int, bool | None], skip_b: set[int], skip_n: set[int],
           ev: _Evidence) -> tuple[F64, F64]:
    """[B, N] costs of same-label pairs and of relabellings at one place (_BIG: no pair)."""
    far = max(params.max_move_distance, params.max_match_distance)  # the gate and scale of a move between rooms
    cost = np.full((len(base), len(new)), _BIG)  # same-label pairs
    swap = np.full((len(base), len(new)), _BIG)  # different labels at one place
    for i, b in enumerate(base):
        for j, n in enumerate(new):
            bh, nb = base_here.get(b.id), new_before.get(n.id)
            if i in skip_b or j in skip_n or _mixed(bh, nb):
                continue
            if b.label != n.label:
                # at the very place (same_place): another object there now; relabellings
                # between neighbours are for the leftovers (below)
                d = float(np.linalg.norm(n.center - b.center))
                if d <= params.relabel_max_distance and same_place(b, n):
                    swap[i, j] = params.relabel_cost + d / params.relabel_max_distance
                continue
            if bh is False and nb is False:  # both sides changed: a move, to another room too, if alike
                cost[i, j] = ev.move(i, j, _move_cost(b, n, params, far), params)
            else:
                cost[i, j] = _pair_cost(b, n, params)
    return cost, swap


def _carried(base: list[Asset], new: list[Asset], params: CompareParams, base_here: Mapping[int, bool | None],
             new_before: Mapping[int, bool | None], pairs: list[tuple[int, int]], rest_b: list[int],
             rest_n: list[int]) -> tuple[dict[int, tuple[int, int]], dict[int, tuple[int, int]]]:
    """What a moved asset carries: an unmatched asset mostly inside its box on the same side (a
    window in a door, or a piece of it the codebook labelled on its own) moved with it (only
    moves the splats do not contradict: a carrier still at its place did not move). Carried on
    both sides with one label: that pair moved too (appended to ``pairs``)."""
    moved = [(i, j) for i, j in pairs if float(np.linalg.norm(new[j].center - base[i].center)) > params.moved_min_m
             and base_here.get(base[i].id) is not True and new_before.get(new[j].id) is not True]
    carried_b = {i: h for i in rest_b if base_here.get(base[i].id) is not True
                 for h in moved[::-1] if _inside(base[i], base[h[0]]) >= 0.5}
    carried_n = {j: h for j in rest_n if new_before.get(new[j].id) is not True
                 for h in moved[::-1] if _inside(new[j], new[h[1]]) >= 0.5}
    for i, h in list(carried_b.items()):
        for j, h2 in list(carried_n.items()):
            if h2 == h and new[j].label == base[i].label:
                pairs.append((i, j))
                del carried_b[i], carried_n[j]
                break
    return carried_b, carried_n


def _relabel_leftovers(base: list[Asset], new: list[Asset], params: CompareParams,
                       base_here: Mapping[int, bool | None], new_before: Mapping[int, bool | None],
                       rest_b: list[int], rest_n: list[int]) -> list[tuple[int, int]]:
    """Leftovers of different labels close together: one asset relabelled (a second Hungarian)."""
    relabel = np.full((len(rest_b), len(rest_n)), _BIG)
    for a, i in enumerate(rest_b):
        for c, j in enumerate(rest_n):
            d = float(np.linalg.norm(new[j].center - base[i].center))
            if base[i].label != new[j].label and d <= params.relabel_max_distance \
                    and not _mixed(base_here.get(base[i].id), new_before.get(new[j].id)):
                relabel[a, c] = d
    return [(rest_b[a], rest_n[c]) for a, c in _hungarian(relabel)]


def _pair_record(b: Asset, n: Asset, params: CompareParams, cost: float, pairing: Pairing) -> Record:
    disp = n.center - b.center
    dist = float(np.linalg.norm(disp))
    if b.label != n.label:
        cls = "relabelled"
    else:
        cls = "moved" if dist > params.moved_min_m else "unchanged"
    return {"class": cls, "base_id": b.id, "new_id": n.id, "label": n.label, "base_label": b.label,
            "displacement_m": [round(float(v), 4) for v in disp], "distance_m": round(dist, 4),
            "base_center": [round(float(v), 4) for v in b.center],
            "new_center": [round(float(v), 4) for v in n.center],
            "cost": round(float(cost), 4) if cls != "relabelled" else None, "follows": None,
            "pairing": pairing if cls != "relabelled" else {"by": "same_place"}}


def _leftover_record(a: Asset, side: str, pairing: Pairing) -> Record:
    centre = [round(float(v), 4) for v in a.center]
    base = side == "base"
    return {"class": "removed" if base else "added", "base_id": a.id if base else None,
            "new_id": None if base else a.id, "label": a.label, "base_label": a.label if base else None,
            "displacement_m": None, "distance_m": None, "base_center": centre if base else None,
            "new_center": None if base else centre, "cost": None, "follows": None, "pairing": pairing}


def _match_whole(base: list[Asset], new: list[Asset], params: CompareParams, base_here: Mapping[int, bool | None],
                 new_before: Mapping[int, bool | None], skip_b: set[int], skip_n: set[int],
                 ev: _Evidence) -> list[Record]:
    """``match_assets`` on the assets that are no part of another (indices not in skip_b / skip_n)."""
    cost, swap = _costs(base, new, params, base_here, new_before, skip_b, skip_n, ev)
    # one assignment over both kinds of pair: a relabelling at a place competes with a move that
    # would take one of its assets (a chair swapped for a trash can is not the chair that moved
    # beside it); an asset left alone costs unmatched_cost
    joint = _assign(np.minimum(cost, swap), params.unmatched_cost)
    pairs = [(i, j) for i, j in joint if cost[i, j] <= swap[i, j]]
    swapped_first = [(i, j) for i, j in joint if cost[i, j] > swap[i, j]]
    used_b, used_n = {i for i, _ in pairs}, {j for _, j in pairs}
    rest_b = [i for i in range(len(base)) if i not in used_b and i not in skip_b]
    rest_n = [j for j in range(len(new)) if j not in used_n and j not in skip_n]
    carried_b, carried_n = _carried(base, new, params, base_here, new_before, pairs, rest_b, rest_n)
    # a carried asset moved with its carrier: it is relabelled with nothing
    paired_b, paired_n = {a for a, _ in pairs}, {b for _, b in pairs}
    swapped_first = [(i, j) for i, j in swapped_first if i not in carried_b and j not in carried_n
                     and i not in paired_b and j not in paired_n]
    taken_b = paired_b | {a for a, _ in swapped_first}
    taken_n = paired_n | {b for _, b in swapped_first}
    rest_b = [i for i in rest_b if i not in carried_b and i not in taken_b]
    rest_n = [j for j in rest_n if j not in carried_n and j not in taken_n]
    relabelled = swapped_first + _relabel_leftovers(base, new, params, base_here, new_before, rest_b, rest_n)
    records: list[Record] = []
    by_pair = {}
    for i, j in pairs + relabelled:
        records.append(_pair_record(base[i], new[j], params, float(cost[i, j]), ev.of_pair(i, j)))
        by_pair[(i, j)] = records[-1]
    for side, carried, assets in (("base", carried_b, base), ("new", carried_n, new)):
        for k, h in carried.items():
            a, host = assets[k], by_pair[h]
            records.append({**_follower_record(a, side, host, follows(side, host[side + "_id"], "carried")),
                            "evidence": f"carried: inside {side} asset {host[side + '_id']} ({host['label']}), "
                                        f"which {host['class']}"})
    done_b = {i for i, _ in pairs + relabelled} | set(carried_b) | skip_b
    done_n = {j for _, j in pairs + relabelled} | set(carried_n) | skip_n
    records += [_leftover_record(b, "base", ev.of_leftover("base", i)) for i, b in enumerate(base) if i not in done_b]
    records += [_leftover_record(n, "new", ev.of_leftover("new", j)) for j, n in enumerate(new) if j not in done_n]
    return records


def _sorted(records: list[Record]) -> list[Record]:
    order = {c: k for k, c in enumerate(("moved", "removed", "added", "relabelled", "unchanged"))}
    return sorted(records, key=lambda r: (order[r["class"]], r["base_id"] if r["base_id"] is not None else 1 << 30,
                                          r["new_id"] if r["new_id"] is not None else 1 << 30))


def stacked(a: Asset, b: Asset) -> bool:
    """Whether one box stands above the other on one footprint: on each horizontal axis they
    overlap over at least half of the shorter extent (z is up)."""
    overlap = np.minimum(a.hi[:2], b.hi[:2]) - np.maximum(a.lo[:2], b.lo[:2])
    return bool(np.all(overlap >= 0.5 * np.minimum(a.size[:2], b.size[:2])))


def same_place(a: Asset, b: Asset) -> bool:
    """Whether two assets stand at one place: on each horizontal axis their boxes overlap over at
    least half of the shorter of the two extents; vertically they do too, or come within the
    taller one's height of each other (z is up). One box nested in the other passes; so does an
    object of another height or width put where the other stood: a file cabinet where a chair
    was (the chair's seat and back over the cabinet's lower half, neither box mostly inside the
    other), an exit sign hung below the ceiling where a flat ceiling lamp was (centred on it,
    just below it). Neighbours side by side do not."""
    overlap = np.minimum(a.hi, b.hi) - np.maximum(a.lo, b.lo)
    short, tall = np.minimum(a.size, b.size), max(float(a.size[2]), float(b.size[2]))
    return bool(np.all(overlap[:2] >= 0.5 * short[:2]) and (overlap[2] >= 0.5 * short[2] or -overlap[2] <= tall))


def _inside(a: Asset, h: Asset) -> float:
    """Share of ``a``'s box volume inside ``h``'s box."""
    inter = np.prod(np.maximum(0.0, np.minimum(a.hi, h.hi) - np.maximum(a.lo, h.lo)))
    return float(inter / max(np.prod(a.size), 1e-12))


def box_gap(a: Asset, b: Asset) -> float:
    """Distance between two assets' boxes (0 when they touch or overlap)."""
    d = np.maximum(0.0, np.maximum(a.lo - b.hi, b.lo - a.hi))
    return float(np.linalg.norm(d))


def fold_fragments(records: list[Record], base: Mapping[int, Asset], new: Mapping[int, Asset], gap: float) -> int:
    """Mark the records of object fragments (in place); returns how many.

    A codebook sometimes splits one object into two assets of one label. When one of them is
    matched and the other is left over, the leftover looks like a change of its own (a removal
    next to a move, a second addition next to an addition). A leftover ``removed`` base asset
    whose box touches (within ``gap``) a same-label base asset that is itself gone from its place
    (removed, moved, relabelled), or a leftover ``added`` new asset touching a same-label new
    asset that is itself new there (added, moved, relabelled), is part of that object: its
    record keeps its class and ids and ``follows`` the other record (reason ``fragment``; its
    ``part_of`` once the ids are given), and the summary and the evaluation count the object once."""
    # a leftover's class -> the side its ids are on, and the classes a host of it may have
    sides = {"removed": ("base", base, {"removed", "moved", "relabelled"}),
             "added": ("new", new, {"added", "moved", "relabelled"})}
    n = 0
    for r in records:
        if r["class"] not in sides:
            continue
        side, ids, hosting = sides[r["class"]]
        key = f"{side}_id"
        if r[key] not in ids:
            continue
        a = ids[r[key]]
        if r.get("follows") is not None:
            continue
        hosts = [q for q in records if q is not r and q["class"] in hosting and q.get("follows") is None
                 and q[key] in ids and ids[q[key]].label == a.label and box_gap(a, ids[q[key]]) <= gap]
        if not hosts:
            continue
        host = min(hosts, key=lambda q: box_gap(a, ids[q[key]]))
        r["follows"] = follows(side, host[key], "fragment")
        r["evidence"] = (f"fragment: touches {side} asset {host[key]} ({a.label}), which is "
                         f"{host['class']} too; one object split in two by the codebook")
        n += 1
    return n
