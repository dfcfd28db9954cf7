"""compare.match on random base / new asset sets: labels, boxes (apart, touching, nested),
what the splats say (changed flags), moves that carry nested assets and pieces of those
(pieces of pieces). Every asset gets exactly one record, nothing raises, every ``follows``
names a record whose chain ends at a record of its own, and a scan compared with itself is
all unchanged."""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from splatscan.compare.match import CLASSES, Asset, fold_fragments, match_assets, record_index, root_record
from splatscan.compare.params import CompareParams
from tests.properties.budget import examples

LABELS = ("chair", "door", "window")
coord = st.integers(0, 40).map(lambda v: v * 0.25)  # a 10 m site on a 0.25 m grid: ties and touches
extent = st.integers(1, 8).map(lambda v: v * 0.15)


def _asset(i: int, label: str, lo, hi) -> Asset:
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    return Asset(i, label, 0.5 * (lo + hi), lo, hi, 5, 1.0)


@st.composite
def layouts(draw, parents: tuple = ()) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(label, lo, hi) boxes: free ones, and ones touching or nested in an earlier box (or in
    one of ``parents``, boxes already there)."""
    boxes: list[tuple[str, np.ndarray, np.ndarray]] = list(parents)
    for _ in range(draw(st.integers(0, 9))):
        label = draw(st.sampled_from(LABELS))
        how = draw(st.sampled_from(("free", "touching", "nested")) if boxes else st.just("free"))
        if how == "free":
            lo = np.array([draw(coord), draw(coord), draw(coord)])
            hi = lo + np.array([draw(extent), draw(extent), draw(extent)])
        else:
            _, plo, phi = boxes[draw(st.integers(0, len(boxes) - 1))]
            if how == "nested":  # inside the other box (a window in a door)
                f0 = np.array([draw(st.sampled_from((0.0, 0.1, 0.3))) for _ in range(3)])
                f1 = np.array([draw(st.sampled_from((0.5, 0.8, 1.0))) for _ in range(3)])
                lo, hi = plo + f0 * (phi - plo), plo + f1 * (phi - plo)
            else:  # beside it, faces touching (a piece the codebook split off)
                ax = draw(st.integers(0, 2))
                lo, hi = plo.copy(), phi.copy()
                lo[ax], hi[ax] = phi[ax], phi[ax] + draw(extent)
        boxes.append((label, lo, hi))
    return boxes[len(parents):]


@st.composite
def comparisons(draw):
    """A base set; the new set: the base's assets kept, moved (with what they hold) or dropped,
    plus added ones; changed flags for some assets (None: the splats say nothing)."""
    base_boxes = draw(layouts())
    base = [_asset(10 + k, lab, lo, hi) for k, (lab, lo, hi) in enumerate(base_boxes)]
    new: list[Asset] = []
    shift = np.array([draw(st.sampled_from((0.0, 0.2, 1.0, 4.0, 12.0))), draw(st.sampled_from((0.0, 0.5, 3.0))), 0.0])
    for a in base:
        fate = draw(st.sampled_from(("kept", "moved", "removed")))
        if fate == "removed":
            continue
        d = shift if fate == "moved" else np.zeros(3)
        new.append(_asset(100 + len(new), a.label, a.lo + d, a.hi + d))
    # added assets, some nested in or touching what is there (in a moved door: carried)
    for lab, lo, hi in draw(layouts(tuple((a.label, a.lo, a.hi) for a in new))):
        new.append(_asset(100 + len(new), lab, lo, hi))
    flag = st.sampled_from((None, True, False, False))
    base_here = {a.id: v for a in base if (v := draw(flag)) is not None}
    new_before = {a.id: v for a in new if (v := draw(flag)) is not None}
    return base, new, base_here, new_before


def _moved_door_with_a_split_window():
    """A door moved 3 m; in the re-scan its window is two touching assets, the piece above the
    window and both inside the door: a piece of an asset the move carries."""
    base = [_asset(1, "door", (0, 0, 0), (1, 0.2, 2))]
    new = [_asset(10, "door", (3, 0, 0), (4, 0.2, 2)), _asset(11, "window", (3.2, 0, 0.5), (3.8, 0.2, 1.5)),
           _asset(12, "window", (3.3, 0, 1.5), (3.7, 0.2, 1.7))]
    return base, new, {1: False}, {10: False, 11: False, 12: False}


def _check_records(records: list[dict], base: list[Asset], new: list[Asset]) -> None:
    for side, assets in (("base", base), ("new", new)):
        ids = [r[f"{side}_id"] for r in records if r[f"{side}_id"] is not None]
        assert sorted(ids) == sorted(a.id for a in assets), f"{side}: every asset exactly once"
    index = record_index(records)
    for r in records:
        assert r["class"] in CLASSES
        assert r["base_id"] is not None or r["new_id"] is not None
        f = r["follows"]
        if f is not None:
            assert (f["side"], f["id"]) in index, f"{r} follows an asset without a record"
            assert root_record(index, r)["follows"] is None, "a follows chain ends at a record of its own"


@settings(max_examples=examples(250))
@given(comparisons())
@example(_moved_door_with_a_split_window())
def test_every_asset_gets_exactly_one_record(case):
    base, new, base_here, new_before = case
    records = match_assets(base, new, CompareParams(), base_here, new_before)
    _check_records(records, base, new)
    fold_fragments(records, {a.id: a for a in base}, {a.id: a for a in new}, CompareParams().fragment_gap)
    _check_records(records, base, new)


@settings(max_examples=examples(150))
@given(layouts(), st.sampled_from(("silent", "still")))
def test_a_scan_compared_with_itself_is_all_unchanged(boxes, splats):
    base = [_asset(10 + k, lab, lo, hi) for k, (lab, lo, hi) in enumerate(boxes)]
    new = [_asset(100 + k, a.label, a.lo, a.hi) for k, a in enumerate(base)]
    here = {a.id: True for a in base} if splats == "still" else None
    before = {a.id: True for a in new} if splats == "still" else None
    records = match_assets(base, new, CompareParams(), here, before)
    _check_records(records, base, new)
    assert {r["class"] for r in records} <= {"unchanged"}
    assert all(r["follows"] is None and r["distance_m"] == 0.0 for r in records)


def test_pieces_of_pieces_are_reached():
    """The strategy makes what crashed: a piece whose host a move carries."""
    base, new, here, before = _moved_door_with_a_split_window()
    records = match_assets(base, new, CompareParams(), here, before)
    reasons = {r["new_id"]: r["follows"] and r["follows"]["reason"] for r in records}
    assert reasons == {10: None, 11: "carried", 12: "piece_of"}
