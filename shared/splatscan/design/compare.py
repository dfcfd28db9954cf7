"""Each design element against the register's assets, once the frames are aligned.

In this order, each step a one-to-one assignment (Hungarian, on 3D centre distance) among the
elements and assets the earlier steps left:

1. ``installed``: an asset of the element's class within ``installed_m`` + ``installed_share`` x
   the element's length, or one whose box holds the element's centre or whose centre the
   element's box holds (grown by 0.1 m: a detection of two neighbours as one, or of part of a
   tall thing, has its centre farther off); not one beside the box when an asset of another
   class fills the place (each centre in the other's box), twice as close to the designed
   centre (that one is step 2's);
2. ``other_type``: an asset of another class within the same distance whose centre lies in the
   element's box grown by ``OTHER_TYPE_MARGIN_M``, or by the element's length when smaller (it
   stands at the designed place, not beside it: a desk next to a designed file cabinet is not
   one, nor a bottle 0.3 m from a designed mug; the record names it);
3. ``displaced``: an asset of the element's class within ``displaced_m`` (for an element
   that hangs on a wall, the part of the way off its wall counted ``displaced_across_weight``
   times: ``wall_plane_distance``) and 1.5 m of height
   (the same storey), not a piece of a detection an earlier step took, and not one that the
   designed place holds a thing like, undetected (``likeness``: that asset is another of the
   element's kind); the distance is given;
4. no asset, the capture saw the place (``visibility``) and the detector's masks of the
   element's class cover it in at least ``mask_evidence_views`` of the views that saw it with
   nothing in front of the element's box (``mask_views`` decides which count):
   ``installed`` with no ``asset_id`` (``evidence`` says so: the detector saw it, the register
   has no asset of it);
5. otherwise, when the capture saw the place: ``unverified`` when the splat
   has something standing there (``visibility.Occupancy``: not one flat surface; the detector
   did not say what it is) or too few Gaussians there to tell, else ``missing``; when it did not
   see it: ``not_seen``.

Every asset no element took is ``not_in_design``, except one the codebook is unsure of
(confidence under ``min_confidence``: ``unconfirmed``), one whose centre lies in the box (grown
by 0.1 m) of an element of its class that another asset is installed at (``duplicate``, a piece
of that asset: the design has one thing there), one whose box holds the centre of an
asset of its class that is surer or that an element took, or whose centre that asset's box
holds, grown by 0.1 m (``duplicate``,
a piece of that detection, ``of`` naming it; two extinguishers side by side are two assets), and
one at the same place as an asset of another class that an element took or that is surer (each
centre in the other's box, grown by 0.1 m: one thing the detector gave two classes;
``duplicate``, ``of`` naming that asset), and one whose box is over ``shape_ratio`` times the
largest designed element of its class (``shapes``: ``misshapen``, joined to something else).
Such a box is no displaced element either: a displaced thing keeps the element's size."""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from splatscan.design.params import DesignParams
from splatscan.design.reader import DesignElement
from splatscan.design.shapes import class_extents, fits, shape_problem
from splatscan.design.visibility import THIN_M

STOREY_HEIGHT_GAP_M = 1.5
MASK_EVIDENCE_VIEWS_TRIED = 24  # views that saw a place, looked at for the detector's masks
DUPLICATE_MARGIN_M = 0.1
FLAT_M = 0.02  # an element thinner than this is as flat as the wall it hangs on
ELONGATED = 1.5  # a box this many times longer than wide lies along its wall (a door, a sign)
OTHER_TYPE_MARGIN_M = 0.25  # an other_type asset's centre lies in the element's box grown by this
STATUSES = ("installed", "displaced", "other_type", "missing", "not_seen", "unverified")
ASSET_STATUSES = ("not_in_design", "unconfirmed", "duplicate", "misshapen")


@dataclass
class Placed:
    """A design element in the building frame."""
    element: DesignElement
    center: np.ndarray  # building frame
    yaw_deg: float


def _assign(cost: np.ndarray, limit: np.ndarray) -> list[tuple[int, int]]:
    from scipy.optimize import linear_sum_assignment

    if cost.size == 0:
        return []
    big = 1e6
    c = np.where(cost <= (limit[:, None] if limit.ndim == 1 else limit), cost, big)
    rows, cols = linear_sum_assignment(c)
    return [(int(r), int(k)) for r, k in zip(rows, cols, strict=False) if c[r, k] < big]


def _step(placed, assets, free_e, free_a, same_class: bool, limit_of, extra_ok=None, or_ok=None, metric=None):
    """Assign free elements to free assets; -> [(element index, asset index, distance)].
    ``or_ok(placed, asset)``: such a pair is allowed whatever its distance; ``extra_ok`` is asked
    only of the pairs that could be assigned (class, distance or ``or_ok``); ``metric(placed,
    centres) -> [M]``: the cost the assignment and the limit read instead of the distance (the
    distance is still what is reported)."""
    fe, fa = sorted(free_e), sorted(free_a)
    if not fe or not fa:
        return []
    here = np.array([placed[i].center for i in fe])
    there = np.array([assets[j].center for j in fa], np.float64)
    euclid = np.linalg.norm(here[:, None] - there[None], axis=2)
    d = euclid if metric is None else np.array([metric(placed[i], there) for i in fe])
    same = np.array([[placed[i].element.scan_class == assets[j].label for j in fa] for i in fe])
    ok = same if same_class else ~same
    limit = np.array([limit_of(placed[i]) for i in fe])
    if or_ok is not None:
        overlap = np.array([[or_ok(placed[i], assets[j]) for j in fa] for i in fe])
        limit = np.where(overlap, np.inf, limit[:, None])
    if extra_ok is not None:
        for r, k in zip(*np.nonzero(ok & (d <= (limit[:, None] if limit.ndim == 1 else limit))), strict=True):
            ok[r, k] = extra_ok(placed[fe[r]], assets[fa[k]])
    cost = np.where(ok, d, np.inf)
    return [(fe[r], fa[k], float(euclid[r, k])) for r, k in _assign(cost, limit)]


def wall_plane_distance(p: Placed, centres: np.ndarray, across_weight: float) -> np.ndarray:
    """[M] distance from the placed element to each centre, the part off its wall counted
    ``across_weight`` times for an element that hangs on a wall (box width under ``THIN_M``,
    length at least ``ELONGATED`` times it, so that its length runs along the wall):
    a door, sign or extinguisher put elsewhere is moved along its wall far more often than
    onto the wall across the room; a free-standing element's plain distance."""
    off = np.asarray(centres, np.float64) - p.center
    length, width = float(p.element.size[0]), float(p.element.size[1])
    if width >= THIN_M or length < ELONGATED * width or across_weight == 1.0:  # a square box: which wall?
        return np.asarray(np.linalg.norm(off, axis=1))
    a = np.radians(p.yaw_deg)
    across = -off[:, 0] * np.sin(a) + off[:, 1] * np.cos(a)
    along = off[:, 0] * np.cos(a) + off[:, 1] * np.sin(a)
    return np.asarray(np.sqrt(along ** 2 + (across_weight * across) ** 2 + off[:, 2] ** 2))


def _own_size(p: Placed) -> tuple[float, float]:
    """The placed element's (length, height): what ``shapes.fits`` compares an asset with."""
    return float(p.element.size[0]), float(p.element.size[2])


def _inside(point, box, margin: float = DUPLICATE_MARGIN_M) -> bool:
    """Is ``point`` in the oriented box ``box`` grown by ``margin``?"""
    d = np.subtract(point, box.center)
    a = np.radians(box.yaw_deg)
    du, dv = d[0] * np.cos(a) + d[1] * np.sin(a), -d[0] * np.sin(a) + d[1] * np.cos(a)
    length, width, height = box.size
    return abs(du) <= length / 2 + margin and abs(dv) <= width / 2 + margin and abs(d[2]) <= height / 2 + margin


def _in_place(point, p: Placed, margin: float) -> bool:
    """Is ``point`` in the placed element's box grown by ``margin``?"""
    box = SimpleNamespace(center=p.center, size=p.element.size, yaw_deg=p.yaw_deg)
    return _inside(point, box, margin)


def _piece_of(a, b, margin: float = DUPLICATE_MARGIN_M) -> bool:
    """Is ``a`` a piece of ``b``'s detection (same class, either box holding the other's centre)?"""
    return a.label == b.label and (_inside(a.center, b.obox, margin) or _inside(b.center, a.obox, margin))


def _same_place(a, b, margin: float = DUPLICATE_MARGIN_M) -> bool:
    """Each asset's centre in the other's box (grown by ``margin``): one thing."""
    return _inside(a.center, b.obox, margin) and _inside(b.center, a.obox, margin)


def _not_crowded_out(assets, free_a):
    """``ok(placed, asset)`` for the installed step: a same-class asset whose centre lies outside
    the element's box is not the element when an asset of another class stands at the place
    (each centre in the other's box, grown by 0.1 m: it fills the place, unlike a door's window or
    a sign above it) at most half as far from the designed centre: the thing at the designed place
    is of another type, the one beside it a neighbour (a chair pulled up to the desk that stands
    where the design puts a chair)."""
    def ok(p: Placed, a) -> bool:
        if _in_place(a.center, p, DUPLICATE_MARGIN_M):
            return True
        far = float(np.linalg.norm(np.subtract(a.center, p.center)))
        return not any(assets[k].label != a.label and _in_place(assets[k].center, p, DUPLICATE_MARGIN_M)
                       and _inside(p.center, assets[k].obox, DUPLICATE_MARGIN_M)
                       and float(np.linalg.norm(np.subtract(assets[k].center, p.center))) <= 0.5 * far
                       for k in free_a)
    return ok


def _in_a_taken_place(asset, placed: list[Placed], records: dict[int, dict]) -> int | None:
    """The asset installed at a designed element of ``asset``'s class whose box (grown by 0.1 m)
    holds ``asset``'s centre: the design puts one thing there and that asset is it, so this one is
    a piece of the same thing (a chair's back detected apart from its seat)."""
    for i, r in records.items():
        if (r["status"] == "installed" and r.get("asset_id") is not None and r["asset_class"] == asset.label
                and _in_place(asset.center, placed[i], DUPLICATE_MARGIN_M)):
            return int(r["asset_id"])
    return None


def _asset_record(asset, assets, params: DesignParams, taken: set[int] | frozenset[int] = frozenset(),
                  piece_of: int | None = None, extents: dict[str, tuple[float, float]] | None = None) -> dict:
    rec = {"asset_id": asset.id, "class": asset.label, "status": "not_in_design",
           "confidence": round(asset.confidence, 3), "storey": asset.storey, "room": asset.room,
           "center": [round(float(v), 3) for v in asset.center]}
    if asset.confidence < params.min_confidence:
        rec["status"] = "unconfirmed"
        return rec
    if piece_of is not None:
        rec["status"], rec["of"] = "duplicate", piece_of
        return rec
    problem = shape_problem(asset.label, asset.obox.size, extents or {}, params)
    if problem is not None:
        rec["status"], rec["reason"] = "misshapen", problem
        return rec
    surer = [a for a in assets if a is not asset and (a.id in taken or a.confidence > asset.confidence)
             and _piece_of(asset, a)]
    if surer:
        rec["status"], rec["of"] = "duplicate", max(surer, key=lambda a: (a.id in taken, a.confidence)).id
        return rec
    other = [a for a in assets if a is not asset and a.label != asset.label and _same_place(asset, a)
             and (a.id in taken or a.confidence > asset.confidence)]
    if other:
        rec["status"], rec["of"] = "duplicate", max(other, key=lambda a: (a.id in taken, a.confidence)).id
    return rec


def compare(placed: list[Placed], assets, params: DesignParams, seen_views, mask_views=None,
            occupied=None, alike=None) -> tuple[list[dict], list[dict]]:
    """(element records, asset records). ``seen_views(placed, need) -> [view]``: views that saw
    its place (at most ``need``; None: enough to tell); ``mask_views(placed, views) -> int``: of
    those views, the ones whose detector masks of its class cover it;
    ``occupied(placed) -> float | None``: the splat's spread at the place (None: too few
    Gaussians there); ``alike(placed, asset) -> bool``: an undetected thing like that asset stands
    at the designed place (``likeness``); the callables None: not used)."""
    free_e, free_a = set(range(len(placed))), set(range(len(assets)))
    records: dict[int, dict] = {}

    def near(p: Placed) -> float:
        return params.installed_m + params.installed_share * float(p.element.size[0])

    def take(matches, status):
        for i, j, dist in matches:
            records[i] = {"status": status, "asset_id": assets[j].id, "asset_class": assets[j].label,
                          "distance_m": round(dist, 3)}
            free_e.discard(i)
            free_a.discard(j)

    same_storey = lambda p, a: abs(p.center[2] - a.center[2]) < STOREY_HEIGHT_GAP_M  # noqa: E731
    # a box over the designed place installs it at any distance (two doors detected as one), unless
    # it is over twice the shape limit (a row of chairs detected as one 3.8 m "chair" is none of them)
    overlap = lambda p, a: ((_in_place(a.center, p, DUPLICATE_MARGIN_M)  # noqa: E731
                             or _inside(p.center, a.obox, DUPLICATE_MARGIN_M))
                            and fits(a.obox.size, _own_size(p), params, scale=2.0))
    take(_step(placed, assets, free_e, free_a, True, near, _not_crowded_out(assets, free_a), overlap), "installed")
    # at the designed place: within the element's box grown by 0.25 m, or by its own length when
    # smaller (a bottle 0.3 m from a designed mug stands beside it)
    in_place = lambda p, a: _in_place(a.center, p, min(OTHER_TYPE_MARGIN_M, float(p.element.size[0])))  # noqa: E731
    take(_step(placed, assets, free_e, free_a, False, near, in_place), "other_type")
    # a piece of a detection an element took (its box holds that asset's centre, or the other way
    # round) is no displaced element's asset: it is reported a duplicate
    pieces = {j for j in free_a if any(_piece_of(assets[j], assets[k]) for k in range(len(assets)) if k not in free_a)}
    # the designed object may stand there undetected, like the asset a few metres off: that asset
    # is another of its kind (``alike``), not this element displaced
    extents = class_extents(p.element for p in placed)

    def movable(p: Placed, a) -> bool:  # a displaced thing keeps its size
        return same_storey(p, a) and fits(a.obox.size, _own_size(p), params) and (alike is None or not alike(p, a))

    take(_step(placed, assets, free_e, free_a - pieces, True, lambda p: params.displaced_m, movable,
               metric=lambda p, c: wall_plane_distance(p, c, params.displaced_across_weight)), "displaced")
    for i in sorted(free_e):
        records[i] = _no_asset(placed[i], params, seen_views, mask_views, occupied)
    elements = [_element_record(p, records[i]) for i, p in enumerate(placed)]
    taken = {assets[j].id for j in range(len(assets)) if j not in free_a}
    extra = [_asset_record(assets[j], assets, params, taken, _in_a_taken_place(assets[j], placed, records), extents)
             for j in sorted(free_a)]
    return elements, extra


def _no_asset(p: Placed, params: DesignParams, seen_views, mask_views, occupied) -> dict:
    """Steps 4 and 5 for an element no asset explains."""
    views = seen_views(p, MASK_EVIDENCE_VIEWS_TRIED if mask_views is not None else None)
    n = min(len(views), params.seen_views)
    if n < params.seen_views:
        return {"status": "not_seen", "seen_views": n}
    shown = mask_views(p, views) if mask_views is not None and params.mask_evidence_views > 0 else 0
    if shown >= params.mask_evidence_views > 0:
        return {"status": "installed", "seen_views": n, "mask_views": shown,
                "evidence": "the detector's masks show it; the register has no asset of it"}
    record = {"status": "missing", "seen_views": n, "mask_views": shown}
    if occupied is not None and min(float(v) for v in p.element.size) < FLAT_M:
        record["status"] = "unverified"
        record["evidence"] = "too thin (a poster, a flat sign) for the splat to tell it from a bare wall"
    elif occupied is not None:
        spread = occupied(p)
        record["place_spread_m"] = None if spread is None else round(spread, 4)
        if spread is None:
            record["status"] = "unverified"
            record["evidence"] = "too few Gaussians at the place to tell that it is bare"
        elif spread >= params.occupied_std_m:
            record["status"] = "unverified"
            record["evidence"] = "the splat has something standing at the place; the detector did not say what"
    return record


def _element_record(p: Placed, result: dict) -> dict:
    e = p.element
    return {"global_id": e.global_id, "ifc_class": e.ifc_class, "name": e.name, "type": e.type_name,
            "class": e.scan_class, **result, "center": [round(float(v), 3) for v in p.center],
            "size": [round(float(v), 3) for v in e.size], "yaw_deg": round(float(p.yaw_deg), 2),
            "box_source": e.box_source, "storey": e.storey, "space": e.space, "matched_by": e.matched_by,
            "rule": e.rule}
