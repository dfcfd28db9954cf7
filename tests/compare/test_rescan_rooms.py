"""Synthetic re-scans: moves to another room (``--changes moved_room=N``, docs/rescans.md)."""

import json

import numpy as np
import pytest

from splatscan.synthetic.rescan import parse_changes, plan_rescan


@pytest.fixture(scope="module")
def office(tmp_path_factory):
    from splatscan.synthetic.generate import generate_scan

    root = tmp_path_factory.mktemp("office") / "base"
    generate_scan(root, preset="office", size="tiny", seed=0, contact_sheet=False)
    return root


def _room_of(rooms_doc, xy):
    for r in rooms_doc["rooms"]:
        p = np.asarray(r["polygon"])
        if p[:, 0].min() <= xy[0] <= p[:, 0].max() and p[:, 1].min() <= xy[1] <= p[:, 1].max():
            return r["name"]
    return None


def test_moves_to_another_room_land_in_that_room_against_the_same_support(office):
    plan = plan_rescan(office, parse_changes("moved=1,moved_room=2"), seed=5)
    moves = [r for r in plan.records if r["class"] == "moved"]
    assert sorted(r["move"] for r in moves) == ["along", "room", "room"]
    objs = {o["id"]: o for o in json.loads((office / "gt" / "objects.json").read_text())}
    rooms = json.loads((office / "gt" / "rooms.json").read_text())
    new_objs = {o.id: o for o in plan.scene.objects}
    for r in (r for r in moves if r["move"] == "room"):
        centre = np.asarray(objs[r["base_id"]]["obox"]["center"])
        assert r["from_room"] != r["to_room"]
        assert _room_of(rooms, centre) == r["from_room"]
        assert _room_of(rooms, centre + np.asarray(r["displacement_m"])) == r["to_room"]
        assert r["base_id"] in new_objs  # the object keeps its id
        assert abs(r["displacement_m"][2]) < 1e-9  # a wall object keeps its mounting height, a floor one the floor
    assert "changes_not_placed" not in plan.trajectory


def test_a_one_room_building_cannot_move_to_another_room(tmp_path):
    from splatscan.synthetic.generate import generate_scan

    base = tmp_path / "corridor"
    generate_scan(base, preset="corridor", size="tiny", seed=0, contact_sheet=False)
    plan = plan_rescan(base, parse_changes("moved_room=1"), seed=3)
    assert plan.trajectory["changes_not_placed"] == {"moved_room": 1}
    assert not [r for r in plan.records if r["class"] == "moved"]
