"""The comparison's order of steps and the assets that are not reported not_in_design."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from splatscan.design.compare import Placed, compare
from splatscan.design.params import DesignParams


def _el(gid, cls, xyz, size=(0.3, 0.1, 0.3)):
    e = SimpleNamespace(global_id=gid, ifc_class="IfcX", name=None, type_name=None, scan_class=cls, size=size,
                        box_source="geometry", storey=None, space=None, matched_by=None, rule="default")
    return Placed(e, np.asarray(xyz, float), 0.0)


def _asset(i, label, xyz, confidence=1.0, size=(0.3, 0.1, 0.3)):
    return SimpleNamespace(id=i, label=label, center=tuple(xyz), confidence=confidence, storey="L0", room=None,
                           obox=SimpleNamespace(center=tuple(xyz), size=size, yaw_deg=0.0))


def test_steps_and_asset_statuses():
    placed = [_el("inst", "lamp", (0, 0, 2.5)), _el("other", "fire alarm", (3, 0, 1.2)),
              _el("moved", "exit sign", (6, 0, 2.3)), _el("masked", "fire extinguisher", (9, 0, 0.6)),
              _el("gone", "fire extinguisher", (12, 0, 0.6)), _el("dark", "door", (20, 0, 1.0)),
              _el("stuff", "door", (25, 0, 1.0))]
    assets = [_asset(1, "lamp", (0.1, 0, 2.5)), _asset(2, "chair", (3.1, 0, 1.0)), _asset(3, "exit sign", (8, 0, 2.3)),
              _asset(4, "window", (15, 0, 1.5), size=(1.0, 0.1, 1.0)), _asset(5, "window", (15.2, 0, 1.5), 0.5),
              _asset(6, "television", (17, 0, 1.5), 0.1),
              _asset(7, "fire extinguisher", (30, 0, 0.6)), _asset(8, "fire extinguisher", (30.45, 0, 0.6), 0.9)]
    seen = {"moved": 3, "gone": 3, "dark": 0, "stuff": 3}
    masks = {"masked": 2, "dark": 5}  # masks over a place no view saw unobstructed do not count
    spread = {"gone": 0.001, "stuff": 0.05}  # a flat wall where "gone" was designed; something at "stuff"
    seen["masked"] = 4
    views = lambda p, need=None: [f"v{k}" for k in range(seen[p.element.global_id])]  # noqa: E731
    els, extra = compare(placed, assets, DesignParams(), views, lambda p, v: masks.get(p.element.global_id, 0),
                         lambda p: spread.get(p.element.global_id))
    by = {e["global_id"]: e for e in els}
    assert {k: v["status"] for k, v in by.items()} == {"inst": "installed", "other": "other_type", "moved": "displaced",
                                                       "masked": "installed", "gone": "missing", "dark": "not_seen",
                                                       "stuff": "unverified"}
    assert by["moved"]["asset_id"] == 3 and by["moved"]["distance_m"] == 2.0
    assert "asset_id" not in by["masked"] and by["masked"]["mask_views"] == 2
    assert [(a["asset_id"], a["status"]) for a in extra] == [(4, "not_in_design"), (5, "duplicate"), (6, "unconfirmed"),
                                                             (7, "not_in_design"), (8, "not_in_design")]
    assert extra[1]["of"] == 4


def test_a_same_class_neighbour_does_not_install_an_element_where_another_class_stands():
    # a designed chair where a desk stands (the desk's asset 0.02 m from the designed centre) and a
    # chair pulled up to that desk 0.75 m off: other_type (the desk), the chair not_in_design
    placed = [_el("seat", "chair", (0, 0, 0.37), size=(1.4, 0.7, 0.74))]
    assets = [_asset(1, "chair", (0.2, -0.72, 0.5), size=(0.5, 0.5, 0.9)),
              _asset(2, "desk", (0.02, 0, 0.4), size=(1.4, 0.7, 0.74))]
    els, extra = _statuses(placed, assets)
    assert (els["seat"]["status"], els["seat"]["asset_id"]) == ("other_type", 2)
    assert extra[1]["status"] == "not_in_design"
    # with no desk there the chair within the installed distance installs it, as before
    els, _ = _statuses(placed, assets[:1])
    assert (els["seat"]["status"], els["seat"]["asset_id"]) == ("installed", 1)


def test_a_second_detection_inside_an_installed_element_is_a_piece_not_not_in_design():
    # a chair's back detected apart from its seat, inside the designed chair's box though neither
    # detection's box holds the other's centre; another chair 1.5 m off stays not_in_design
    placed = [_el("chair", "chair", (0, 0, 0.5), size=(0.6, 0.6, 0.98))]
    assets = [_asset(1, "chair", (0.1, 0, 0.3), size=(0.4, 0.4, 0.2)),
              _asset(2, "chair", (-0.2, 0.2, 0.7), confidence=0.7, size=(0.3, 0.1, 0.3)),
              _asset(3, "chair", (1.5, 0, 0.5), size=(0.6, 0.6, 0.98))]
    els, extra = _statuses(placed, assets)
    assert els["chair"]["asset_id"] == 1
    assert (extra[2]["status"], extra[2]["of"]) == ("duplicate", 1)
    assert extra[3]["status"] == "not_in_design"


def _statuses(placed, assets, spread=None):
    views = lambda p, need=None: ["v0", "v1", "v2"]  # noqa: E731
    els, extra = compare(placed, assets, DesignParams(), views, lambda p, v: 0,
                         lambda p: (spread or {}).get(p.element.global_id, 0.05))
    return {e["global_id"]: e for e in els}, {a["asset_id"]: a for a in extra}


def test_other_type_only_for_an_asset_standing_at_the_designed_place():
    # a desk left out of the design 0.67 m beside a designed file cabinet the detector missed
    # (within the installed distance, 0.69 m, but its centre outside the cabinet's box + 0.25 m)
    placed = [_el("cabinet", "file cabinet", (0, 0, 0.36), size=(0.62, 0.42, 0.72)),
              _el("alarm", "fire alarm", (5, 0, 1.2), size=(0.1, 0.05, 0.15))]
    assets = [_asset(1, "desk", (0.6, 0.15, 0.37), size=(1.6, 0.7, 0.74)),
              _asset(2, "exit sign", (5.05, 0, 1.25), size=(0.32, 0.05, 0.16))]  # an exit sign where the alarm is
    by, extra = _statuses(placed, assets)
    assert by["cabinet"]["status"] == "unverified" and extra[1]["status"] == "not_in_design"
    assert by["alarm"]["status"] == "other_type" and by["alarm"]["asset_id"] == 2


def test_one_box_over_the_designed_place_installs_it_however_far_its_centre():
    # two doors detected as one 2.6 m box, and a floor lamp seen only at its top
    placed = [_el("door", "door", (0, 0, 1.05), size=(0.9, 0.08, 2.1)),
              _el("lamp", "lamp", (5, 0, 0.875), size=(0.4, 0.4, 1.75))]
    assets = [_asset(1, "door", (0.87, 0, 1.0), size=(2.6, 0.05, 2.0)),
              _asset(2, "lamp", (5, 0.1, 1.63), size=(0.4, 0.2, 0.25))]
    by, extra = _statuses(placed, assets)
    assert by["door"]["status"] == "installed" and by["door"]["asset_id"] == 1
    assert by["lamp"]["status"] == "installed" and by["lamp"]["asset_id"] == 2 and not extra


def test_pieces_of_a_taken_detection_are_duplicates_not_displaced_or_not_in_design():
    placed = [_el("desk", "desk", (0, 0, 0.37), size=(1.6, 0.7, 0.74)),
              _el("moved", "desk", (0, 2.6, 0.37), size=(1.6, 0.7, 0.74)),
              _el("sign", "exit sign", (6, 0, 2.3), size=(0.32, 0.05, 0.16))]
    assets = [_asset(1, "desk", (0.05, 0, 0.37), 0.6, size=(1.6, 0.7, 0.74)),
              _asset(2, "desk", (0.6, 0.1, 0.4), 0.9, size=(0.5, 0.6, 0.7)),  # a surer piece of the same desk
              _asset(3, "exit sign", (6, 0, 2.3), 0.6, size=(0.32, 0.05, 0.16)),
              _asset(4, "fire alarm", (6.02, 0, 2.3), 0.5, size=(0.1, 0.05, 0.12))]  # the sign read as an alarm too
    by, extra = _statuses(placed, assets, spread={"moved": 0.001})
    assert by["desk"]["asset_id"] == 1 and by["sign"]["asset_id"] == 3
    assert by["moved"]["status"] == "missing"  # the piece 2.5 m off is not the moved desk
    assert (extra[2]["status"], extra[2]["of"]) == ("duplicate", 1)
    assert (extra[4]["status"], extra[4]["of"]) == ("duplicate", 3)


def test_a_box_far_larger_than_its_class_is_misshapen_not_a_displacement_nor_not_in_design():
    # a planted missing exit sign (0.32 m) and an "exit sign" asset 4 m long across the ceiling
    # 2.8 m off: the sign is missing, the asset misshapen; a sign of the designed size there is
    # the element displaced, and a detection of two signs as one (twice as long) still is
    placed = [_el("sign", "exit sign", (0, 0, 2.5), size=(0.32, 0.05, 0.3)),
              _el("lamp", "lamp", (10, 0, 2.6), size=(0.6, 0.6, 0.1))]
    ceiling = _asset(1, "exit sign", (2.8, 0, 2.65), size=(3.96, 1.0, 0.06))
    lamps = [_asset(2, "lamp", (10, 0, 2.6), size=(0.6, 0.6, 0.1)),
             _asset(3, "lamp", (13, 0, 2.6), size=(2.4, 0.6, 0.1))]
    els, extra = _statuses(placed, [ceiling, *lamps], spread={"sign": 0.001})
    assert els["sign"]["status"] == "missing"
    assert {i: a["status"] for i, a in extra.items()} == {1: "misshapen", 3: "misshapen"}
    assert "3.96 m long" in extra[1]["reason"] and "0.32 m long" in extra[1]["reason"]
    for size in ((0.32, 0.05, 0.3), (0.7, 0.05, 0.3)):
        els, extra = _statuses(placed, [_asset(1, "exit sign", (2.8, 0, 2.5), size=size), lamps[0]])
        assert (els["sign"]["status"], els["sign"]["asset_id"]) == ("displaced", 1)
    # a class the design has no element of is not judged: a long bench is not_in_design
    _, extra = _statuses(placed, [_asset(4, "bench", (20, 0, 0.4), size=(6.0, 0.5, 0.5))])
    assert extra[4]["status"] == "not_in_design"


def test_a_wall_element_is_displaced_along_its_wall_before_across_the_room():
    # a designed door moved 2.4 m along its wall; a door left out of the design on the wall across
    # the corridor stands nearer (2.0 m): the moved one is the element, the other not_in_design
    placed = [_el("door", "door", (0, 0, 1.05), size=(1.0, 0.075, 2.1))]
    door = (1.0, 0.03, 2.05)
    across, along = _asset(1, "door", (0.55, 1.93, 1.05), size=door), _asset(2, "door", (2.44, 0.0, 1.05), size=door)
    els, extra = _statuses(placed, [across, along])
    assert (els["door"]["status"], els["door"]["asset_id"], els["door"]["distance_m"]) == ("displaced", 2, 2.44)
    assert extra[1]["status"] == "not_in_design"
    # a free-standing element (a desk) takes the nearer one, whichever side it is on
    placed = [_el("desk", "desk", (0, 0, 0.37), size=(1.4, 0.7, 0.74))]
    desk = (1.4, 0.7, 0.74)
    els, _ = _statuses(placed, [_asset(1, "desk", (0.55, 1.93, 0.37), size=desk),
                                _asset(2, "desk", (2.44, 0.0, 0.37), size=desk)])
    assert els["desk"]["asset_id"] == 1
    # with the plain distance (weight 1) the door takes the nearer one too
    views = lambda p, need=None: ["v0", "v1", "v2"]  # noqa: E731
    els, _ = compare([_el("door", "door", (0, 0, 1.05), size=(1.0, 0.075, 2.1))], [across, along],
                     DesignParams(displaced_across_weight=1.0), views, lambda p, v: 0, lambda p: 0.05)
    assert els[0]["asset_id"] == 1


def test_a_box_far_larger_than_the_element_does_not_install_it_by_covering_its_place():
    # a row of chairs detected as one 3.8 m "chair" covers a designed chair's place 1.2 m from its
    # centre: that box installs nothing; the chair moved 1.5 m along the row is displaced
    placed = [_el("chair", "chair", (11.2, 1.5, 0.51), size=(0.6, 0.6, 0.98))]
    row = _asset(1, "chair", (12.4, 1.45, 0.5), size=(3.8, 0.98, 1.0))
    moved = _asset(2, "chair", (12.7, 1.45, 0.53), size=(0.5, 0.48, 0.94))
    els, extra = _statuses(placed, [row, moved])
    assert (els["chair"]["status"], els["chair"]["asset_id"]) == ("displaced", 2)
    assert extra[1]["status"] == "misshapen"
    # a box of two chairs (twice the element) still installs it
    pair = _asset(3, "chair", (11.5, 1.5, 0.5), size=(1.2, 0.6, 0.98))
    els, _ = _statuses(placed, [pair])
    assert (els["chair"]["status"], els["chair"]["asset_id"]) == ("installed", 3)
