"""Checking change claims: fragments of one object (compare.match.fold_fragments) and the other
capture's own views (compare.views, compare.surfaces.check_views). No scans: assets, looks and
cameras are made up here."""

import numpy as np

from splatscan.compare.match import (
    Asset,
    box_gap,
    fold_fragments,
    match_assets,
    record_index,
    root_record,
    same_place,
    stacked,
)
from splatscan.compare.params import CompareParams
from splatscan.compare.surfaces import check_views
from splatscan.compare.views import Look, ViewEvidence


def _asset(i, label, lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return Asset(i, label, 0.5 * (lo + hi), lo, hi, 5, 1.0)


def test_box_gap():
    a = _asset(1, "door", (0, 0, 0), (1, 0.1, 2))
    assert box_gap(a, _asset(2, "door", (1.0, 0, 0), (2, 0.1, 2))) == 0.0
    assert abs(box_gap(a, _asset(3, "door", (1.3, 0, 0), (2, 0.1, 2))) - 0.3) < 1e-9


def test_a_split_object_that_moved_is_one_move_not_a_move_and_a_removal():
    """The baseline's codebook split a cupboard in two (1, 2); the re-scan has it once, moved 1.5 m."""
    base = [_asset(1, "cupboard", (0, 0, 0), (0.6, 0.5, 1.0)), _asset(2, "cupboard", (0, 0, 1.0), (0.6, 0.5, 2.0)),
            _asset(3, "cupboard", (5, 0, 0), (5.6, 0.5, 2.0))]
    new = [_asset(11, "cupboard", (1.5, 0, 0), (2.1, 0.5, 2.0)), _asset(13, "cupboard", (5, 0, 0), (5.6, 0.5, 2.0))]
    recs = match_assets(base, new, CompareParams())
    by = {r["base_id"]: r for r in recs}
    assert by[3]["class"] == "unchanged" and by[1]["class"] in ("moved", "removed")
    assert sorted(r["class"] for r in recs) == ["moved", "removed", "unchanged"]
    n = fold_fragments(recs, {a.id: a for a in base}, {a.id: a for a in new}, gap=0.1)
    assert n == 1
    frag = next(r for r in recs if r.get("follows") is not None)
    assert frag["follows"]["reason"] == "fragment"
    assert frag["class"] == "removed" and root_record(record_index(recs), frag)["class"] == "moved"
    assert "fragment" in frag["evidence"]
    # further apart than the gap: two objects, two changes
    recs = match_assets(base, new, CompareParams())
    assert fold_fragments(recs, {a.id: a for a in base}, {a.id: a for a in new}, gap=0.0) == 1  # they touch
    far = [_asset(1, "cupboard", (0, 0, 0), (0.6, 0.5, 1.0)), _asset(2, "cupboard", (0, 2, 0), (0.6, 2.5, 1.0))]
    recs = match_assets(far, [], CompareParams())
    assert fold_fragments(recs, {a.id: a for a in far}, {}, gap=0.1) == 0


def test_a_removal_next_to_an_unchanged_asset_stays_a_removal():
    """Two chairs side by side, one taken away: the other is unchanged, so no fragment."""
    base = [_asset(1, "chair", (0, 0, 0), (0.5, 0.5, 0.9)), _asset(2, "chair", (0.5, 0, 0), (1.0, 0.5, 0.9))]
    new = [_asset(11, "chair", (0, 0, 0), (0.5, 0.5, 0.9))]
    recs = match_assets(base, new, CompareParams())
    assert fold_fragments(recs, {a.id: a for a in base}, {a.id: a for a in new}, gap=0.1) == 0
    assert sorted(r["class"] for r in recs) == ["removed", "unchanged"]


def _claims():
    return [{"class": "removed", "base_id": 1, "new_id": None, "label": "door", "base_label": "door"},
            {"class": "added", "base_id": None, "new_id": 5, "label": "exit sign", "base_label": None},
            {"class": "removed", "base_id": 2, "new_id": None, "label": "lamp", "base_label": "lamp"},
            {"class": "moved", "base_id": 3, "new_id": 3, "label": "chair", "base_label": "chair"}]


def test_claims_against_the_other_captures_views():
    looks = {1: Look(6, 0, 6, []), 2: Look(1, 0, 9, []), 5: Look(5, 4, 5, [])}
    recs = _claims()
    n = check_views(recs, lambda r: looks[r["base_id"]], lambda r: looks[r["new_id"]], views_min=2, shown_min=0.5)
    assert n == 3  # the move is not a one-sided claim
    by = {(r["base_id"], r["new_id"]): r for r in recs}
    assert by[(1, None)]["class"] == "removed" and by[(1, None)]["views"]["views_seeing"] == 6
    assert by[(2, None)]["class"] == "unverified" and by[(2, None)]["claim"] == "removed"
    assert by[(None, 5)]["class"] == "unchanged" and by[(None, 5)]["claim"] == "added"
    assert "4 of 5" in by[(None, 5)]["evidence"]
    assert by[(3, 3)]["class"] == "moved" and "views" not in by[(3, 3)]


class _Cam:
    """A pinhole camera at ``c`` looking along +x (world), 100 x 100 pixels."""

    def __init__(self, name, c):
        self.name, self.width, self.height = name, 100, 100
        self.c = np.asarray(c, float)
        self.center = self.c

    def project(self, pts):
        rel = np.asarray(pts, float) - self.c  # camera z = world x, camera x = world y, camera y = -world z
        z = rel[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(z > 0, 50 * rel[:, 1] / z + 50, np.nan)
            v = np.where(z > 0, -50 * rel[:, 2] / z + 50, np.nan)
        return np.stack([u, v], axis=1), z


class _Scan:
    def __init__(self, cams, root):
        self.cameras = {c.name: c for c in cams}
        self.root = root

    def mask_path(self, view):
        return self.root / f"{view}.json"


def test_a_view_behind_a_wall_does_not_see_the_place(tmp_path):
    import json

    from splatscan.scene.masks import encode_rle

    # a wall (x = 2, |y| < 3, |z| < 3) between camera a and the place; camera b is past the wall
    g = np.mgrid[-3:3:0.02, -3:3:0.02].reshape(2, -1).T
    wall = np.c_[np.full(len(g), 2.0), g]
    from scipy.spatial import cKDTree

    tree = cKDTree(wall)

    def occupied(p):
        d, _ = tree.query(p, distance_upper_bound=0.03)
        return np.isfinite(d)

    place = np.c_[np.full(50, 4.0), np.random.default_rng(0).uniform(-0.1, 0.1, (50, 2))]
    m = np.zeros((100, 100), bool)
    m[40:60, 40:60] = True
    (tmp_path / "b.json").write_text(json.dumps({"view": "b", "width": 100, "height": 100,
                                                 "masks": [{"id": 1, "label": "door", "score": 0.9,
                                                            "rle": encode_rle(m)}]}))
    scan = _Scan([_Cam("a", (0, 0, 0)), _Cam("b", (3, 0, 0))], tmp_path)
    look = ViewEvidence(scan, occupied, radius=0.03).look(place, "door")
    assert (look.views, look.checked, look.names) == (1, 2, ["b"])
    assert look.shown == 1  # b's door mask covers the place
    assert ViewEvidence(scan, occupied, radius=0.03).look(place, "window").shown == 0


def test_matching_uses_what_the_splats_say():
    """A lamp gone from its place is not paired with a lamp that was there all along (which the
    baseline's codebook missed): it is free to pair with the trash can that replaced it. A door
    gone from one room and one new in another, 5 m away, is a move."""
    base = [_asset(1, "lamp", (10.0, 3.4, 0), (10.4, 3.8, 1.75)), _asset(2, "door", (1.3, 5.1, 0), (2.2, 5.2, 2.1))]
    new = [_asset(11, "lamp", (11.0, 3.4, 0), (11.4, 3.8, 1.75)),
           _asset(12, "trash can", (10.0, 3.4, 0), (10.3, 3.7, 0.4)),
           _asset(13, "door", (6.3, 5.1, 0), (7.2, 5.2, 2.1))]
    blind = {(r["base_id"], r["new_id"]): r["class"] for r in match_assets(base, new, CompareParams())}
    assert blind[(1, 11)] == "moved" and blind[(2, None)] == "removed" and blind[(None, 13)] == "added"
    here, before = {1: False, 2: False}, {11: True, 12: False, 13: False}
    got = {(r["base_id"], r["new_id"]): r["class"] for r in match_assets(base, new, CompareParams(), here, before)}
    assert got[(1, 12)] == "relabelled" and got[(None, 11)] == "added"  # the verification makes it unchanged
    assert got[(2, 13)] == "moved"
    # the long-range gate is a parameter
    got = {(r["base_id"], r["new_id"]): r["class"]
           for r in match_assets(base, new, CompareParams(max_move_distance=3.0), here, before)}
    assert got[(2, None)] == "removed" and got[(None, 13)] == "added"


def test_what_a_moved_asset_carries_moves_with_it():
    """A window in a door (or a piece of the door labelled window) moves with the door; it does
    not pair with the fire alarm that replaced an exit sign next to where the door was."""
    door = ((6.4, 1.7, 0.0), (7.3, 1.8, 2.1))
    base = [_asset(22, "door", *door), _asset(20, "window", (6.7, 1.7, 1.4), (7.0, 1.8, 1.9)),
            _asset(16, "exit sign", (6.7, 1.75, 2.2), (7.0, 1.8, 2.36))]
    new = [_asset(10, "door", (5.7, 1.7, 0.0), (6.6, 1.8, 2.1)),
           _asset(16, "fire alarm", (6.8, 1.75, 1.2), (6.9, 1.8, 1.33))]
    here = {22: False, 20: False, 16: False}
    before = {10: False, 16: False}
    recs = {(r["base_id"], r["new_id"]): r for r in match_assets(base, new, CompareParams(), here, before)}
    assert recs[(22, 10)]["class"] == "moved"
    assert recs[(20, None)]["class"] == "moved"
    assert recs[(20, None)]["follows"] == {"side": "base", "id": 22, "reason": "carried"}
    assert recs[(16, 16)]["class"] == "relabelled"
    # a carrier the splats say stayed carries nothing
    recs = match_assets(base, new, CompareParams(), {**here, 22: True}, {**before, 10: True})
    assert not [r for r in recs if r.get("follows") is not None]


def test_a_swap_at_a_place_is_not_given_up_for_a_move_beside_it():
    """A chair (1) swapped for a trash can (12) at its place, and another chair (2) taken 13 m to
    another room, to 1.9 m from the first one's place: one assignment pairs the chair with the
    trash can beside the move, rather than the two chairs as a 1.9 m move and the rest left over."""
    base = [_asset(1, "chair", (2.0, 1.1, 0.0), (2.5, 1.6, 0.97)),
            _asset(2, "chair", (13.8, 1.2, 0.0), (14.3, 1.8, 1.0))]
    new = [_asset(12, "trash can", (2.05, 1.25, 0.0), (2.35, 1.55, 0.42)),
           _asset(13, "chair", (0.46, 2.37, 0.0), (1.1, 2.9, 0.98))]
    here, before = {1: False, 2: False}, {12: False, 13: False}
    got = {(r["base_id"], r["new_id"]): r["class"] for r in match_assets(base, new, CompareParams(), here, before)}
    assert got == {(1, 12): "relabelled", (2, 13): "moved"}
    # the long-range gate is a parameter: with 10 m the true move is out of reach; the swap at the
    # place still stands and the far chair is a removal and an addition (a 1.9 m move of the
    # chairs costs the near pairs' distance term too, more than the swap beside it)
    got = {(r["base_id"], r["new_id"]): r["class"]
           for r in match_assets(base, new, CompareParams(max_move_distance=10.0), here, before)}
    assert got == {(1, 12): "relabelled", (2, None): "removed", (None, 13): "added"}


def test_a_swap_for_an_object_of_another_height_is_not_given_up_for_a_move_of_an_added_copy():
    """A chair (its legs not in its box) replaced by a lower, deeper file cabinet, and a flat
    ceiling lamp by an exit sign hung just below it: neither box is mostly inside the other,
    yet each new object stands where the old one stood. A copy of the chair added 4.3 m away and
    one of the lamp 2.5 m away are additions, not the old ones moved."""
    base = [_asset(1, "chair", (12.65, 1.19, 0.44), (13.13, 1.68, 1.0)),
            _asset(2, "lamp", (3.76, 0.97, 2.86), (4.42, 1.63, 2.90))]
    new = [_asset(11, "file cabinet", (12.68, 1.19, 0.16), (13.10, 1.77, 0.74)),
           _asset(12, "chair", (8.68, 2.82, 0.44), (9.16, 3.32, 1.0)),
           _asset(13, "exit sign", (4.065, 1.145, 2.62), (4.115, 1.455, 2.76)),
           _asset(14, "lamp", (5.18, 3.0, 2.86), (5.84, 3.65, 2.90))]
    here, before = {1: False, 2: False}, {11: False, 12: False, 13: False, 14: False}
    got = {(r["base_id"], r["new_id"]): r["class"] for r in match_assets(base, new, CompareParams(), here, before)}
    assert got == {(1, 11): "relabelled", (2, 13): "relabelled", (None, 12): "added", (None, 14): "added"}
    # neighbours side by side are no swap at one place
    assert not same_place(base[0], _asset(15, "file cabinet", (13.2, 1.19, 0.16), (13.62, 1.77, 0.74)))


def test_an_object_split_above_and_below_a_part_is_one_asset():
    """A door moved 1.23 m, split by each codebook into a part below its window and one above
    (0.13 m apart in the base, 0.28 m in the re-scan: not touching), and a floor lamp swapped
    in for a bench, made of its base and its shade 1.2 m above: one move and one relabelling,
    the other parts follow them."""
    base = [_asset(70, "door", (3.43, 0.01, 0.0), (4.33, 0.06, 1.0)),
            _asset(71, "door", (3.71, 0.01, 1.13), (4.33, 0.35, 2.1)),
            _asset(8, "bench", (15.05, 0.79, 0.03), (15.45, 2.27, 0.47))]
    new = [_asset(6, "door", (2.17, 0.0, 0.0), (3.11, 0.07, 1.41)),
           _asset(55, "door", (2.21, 0.0, 1.69), (2.85, 0.1, 2.12)),
           _asset(90, "lamp", (15.11, 1.38, 0.01), (15.39, 1.67, 0.17)),
           _asset(78, "lamp", (15.05, 1.32, 1.38), (15.28, 1.72, 1.75))]
    here, before = {70: False, 71: False, 8: False}, {6: False, 55: False, 90: False, 78: False}
    recs = match_assets(base, new, CompareParams(), here, before)
    own = sorted(r["class"] for r in recs if r["follows"] is None)
    assert own == ["moved", "relabelled"]
    index = record_index(recs)
    follow = {(r["base_id"], r["new_id"]): (r["class"], r["follows"]["reason"], root_record(index, r)["label"])
              for r in recs if r["follows"]}
    assert sorted(follow.values()) == [("moved", "piece_of", "door")] * 2 + [("relabelled", "piece_of", "lamp")]
    assert stacked(base[0], base[1]) and not stacked(base[0], _asset(72, "door", (4.4, 0.0, 0.0), (5.3, 0.05, 2.0)))


def test_pieces_of_a_changed_object_are_matched_as_one():
    """The re-scan's codebook made a moved chair of two touching assets (10 and its piece 37): the
    piece does not pair with a chair removed 9 m away; it follows its host's move."""
    base = [_asset(32, "chair", (1.75, 1.1, 0.43), (2.23, 1.58, 1.0)),
            _asset(80, "chair", (12.7, 1.3, 0.0), (13.2, 1.8, 0.97))]
    new = [_asset(10, "chair", (11.27, 0.37, 0.02), (11.79, 0.91, 1.0)),
           _asset(37, "chair", (10.8, 0.0, 0.69), (11.74, 0.42, 1.09))]
    here, before = {32: False, 80: False}, {10: False, 37: False}
    recs = match_assets(base, new, CompareParams(), here, before)
    got = {(r["base_id"], r["new_id"]): r for r in recs}
    assert got[(80, 10)]["class"] == "moved" and got[(32, None)]["class"] == "removed"
    assert got[(None, 37)]["follows"] == {"side": "new", "id": 10, "reason": "piece_of"}
    assert got[(None, 37)]["class"] == "moved"
    # off (fragment_gap 0): the piece is an asset of its own, and the far removal pairs with it
    got = {(r["base_id"], r["new_id"]): r["class"]
           for r in match_assets(base, new, CompareParams(fragment_gap=0.0), here, before)}
    assert got[(32, 37)] == "moved"


def test_an_unchanged_asset_is_no_host_of_a_changed_one_inside_it():
    """The baseline's codebook merged two extinguishers on a wall into one asset (26), still there;
    one of them (25), inside its box, moved 0.8 m: 25 is its own asset and its move is found."""
    base = [_asset(26, "fire extinguisher", (7.2, 2.2, 0.3), (8.0, 2.4, 0.95)),
            _asset(25, "fire extinguisher", (7.7, 2.25, 0.3), (7.95, 2.4, 0.95))]
    new = [_asset(22, "fire extinguisher", (7.2, 2.2, 0.3), (7.5, 2.4, 0.95)),
           _asset(1, "fire extinguisher", (6.9, 2.25, 0.3), (7.15, 2.4, 0.95))]
    here, before = {26: True, 25: False}, {22: True, 1: False}
    got = {(r["base_id"], r["new_id"]): r["class"] for r in match_assets(base, new, CompareParams(), here, before)}
    assert got[(25, 1)] == "moved" and got[(26, 22)] == "unchanged"


def test_a_piece_of_an_asset_a_move_carries_follows_the_move():
    """The re-scan's codebook split a window in a moved door in two (11 and its piece 12): the
    window is carried by the door, the piece follows the window, so it moved with the door too
    (this crashed: the piece's host had no record of its own, only one that follows the door)."""
    base = [_asset(1, "door", (0, 0, 0), (1, 0.2, 2))]
    new = [_asset(10, "door", (3, 0, 0), (4, 0.2, 2)), _asset(11, "window", (3.2, 0, 0.5), (3.8, 0.2, 1.5)),
           _asset(12, "window", (3.3, 0, 1.5), (3.7, 0.2, 1.7))]
    recs = match_assets(base, new, CompareParams(), {1: False}, {10: False, 11: False, 12: False})
    got = {(r["base_id"], r["new_id"]): r for r in recs}
    assert len(recs) == 3 and got[(1, 10)]["class"] == "moved"
    assert got[(None, 11)]["follows"] == {"side": "new", "id": 10, "reason": "carried"}
    assert got[(None, 12)]["follows"] == {"side": "new", "id": 11, "reason": "piece_of"}
    assert got[(None, 12)]["class"] == "moved" and got[(None, 12)]["displacement_m"] == got[(1, 10)]["displacement_m"]
    assert root_record(record_index(recs), got[(None, 12)]) is got[(1, 10)]


def test_follows_names_the_stable_id_of_the_followed_record():
    """In changes.json a follower names its host by stable id and reason; part_of repeats the id.
    A carried asset whose carrier the splats put back at its place is a change of its own."""
    from splatscan.compare.run import _give_ids, _settle_followers

    base = [_asset(1, "door", (0, 0, 0), (1, 0.2, 2))]
    new = [_asset(10, "door", (3, 0, 0), (4, 0.2, 2)), _asset(11, "window", (3.2, 0, 0.5), (3.8, 0.2, 1.5)),
           _asset(12, "window", (3.3, 0, 1.5), (3.7, 0.2, 1.7))]
    recs = match_assets(base, new, CompareParams(), {1: False}, {10: False, 11: False, 12: False})
    _settle_followers(recs)
    ids: dict[str, int] = {}
    _give_ids(recs, {"objects": [{"id": 1}]}, ids)
    got = {r["new_id"]: r for r in recs}
    assert ids == {"10": 1, "11": got[11]["asset_id"], "12": got[12]["asset_id"]}
    assert got[10]["follows"] is None and got[10]["part_of"] is None
    assert got[11]["follows"] == {"asset_id": 1, "reason": "carried"} and got[11]["part_of"] == 1
    assert got[12]["follows"] == {"asset_id": got[11]["asset_id"], "reason": "piece_of"}
    assert {r["class"] for r in recs} == {"moved"}
    # the splats undo the door's move (verify made its record unchanged): the window is added,
    # and its piece follows it there
    recs = match_assets(base, new, CompareParams(), {1: False}, {10: False, 11: False, 12: False})
    next(r for r in recs if r["new_id"] == 10)["class"] = "unchanged"
    _settle_followers(recs)
    got = {r["new_id"]: r for r in recs}
    assert got[11]["class"] == "added" and got[11]["follows"] is None
    assert got[12]["class"] == "added" and got[12]["follows"]["reason"] == "piece_of"
