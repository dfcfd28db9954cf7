"""The rules on hand-made sites: a straight corridor, boxes where we put them."""

from __future__ import annotations

import numpy as np
import pytest

from splatscan.checks.engine import (
    FAIL,
    PASS,
    UNDECIDED,
    Site,
    Subject,
    evaluate_rules,
    facing,
)
from splatscan.checks.rules import load_rules
from splatscan.checks.walkable import finish_grid
from splatscan.register.model import OrientedBox, Storey

RULES = {r.id: r for r in load_rules().rules}
CELL = 0.1


def corridor(length=30.0, width=2.0):
    """Free floor x in [0, length], y in [0, width]; walls (solid) all round."""
    lo = np.array([-0.5, -0.5])
    shape = (int((length + 1) / CELL), int((width + 1) / CELL))
    ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    x, y = lo[0] + (ii + 0.5) * CELL, lo[1] + (jj + 0.5) * CELL
    return lo, shape, (x > 0) & (x < length) & (y > 0) & (y < width)


def site_of(subjects, length=30.0, width=2.0):
    lo, shape, free = corridor(length, width)
    st = Storey("L0", 0, 0.0, 2.7)
    grid = finish_grid("L0", 0.0, 2.7, lo, CELL, free, np.zeros(shape, bool), subjects, min_piece_m2=0.0)
    return Site([st], [("L0-R01", "L0", [[0, 0], [length, 0], [length, width], [0, width]])], subjects,
                {"L0": grid}, 0.004, 0.25)


def extinguisher(i, x, bottom=0.35, top=0.9, wall_y=0.0, sigma=0.01, conf=0.9):
    """On the wall y = 0 (facing +y), or y = 2 (facing -y)."""
    y = 0.08 if wall_y == 0.0 else wall_y - 0.08
    return Subject(i, "fire extinguisher", "L0", "L0-R01",
                   OrientedBox((x, y, (bottom + top) / 2), (0.16, 0.16, top - bottom), 0.0), sigma, sigma,
                   confidence=conf)


def one(rule_id, site):
    (res,) = evaluate_rules([RULES[rule_id]], site)
    return res


def test_travel_distance_finds_the_far_end_beyond_the_limit_by_walking():
    site = site_of([extinguisher(1, 0.5)], length=30.0)
    res = one("extinguisher-travel-distance", site)
    (item,) = [i for i in res.items if i.status == FAIL]
    # beyond 22.86 m of walking: x from ~23.3 to 30 across the 2 m corridor
    assert item.measured["area_m2"] == pytest.approx(2.0 * (30 - 0.5 - 22.86 - 0.3), abs=1.2)
    st = res.storeys[0]
    assert 0.1 < st["uncovered_share"] < 0.3 and st["max_distance_m"] == pytest.approx(29.5, abs=0.6)
    assert item.where[0] > 23
    # a second extinguisher at the far end covers it
    assert not one("extinguisher-travel-distance", site_of([extinguisher(1, 0.5), extinguisher(2, 29.5)])).items


def test_travel_distance_walks_round_walls_not_through_them():
    lo, shape, free = corridor(12.0, 14.0)
    ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    x, y = lo[0] + (ii + 0.5) * CELL, lo[1] + (jj + 0.5) * CELL
    wall = (np.abs(x - 6.0) < 0.1) & (y < 13.0)  # a wall with a gap at the top: a U-shaped walk
    ext = Subject(1, "fire extinguisher", "L0", None, OrientedBox((5.5, 0.08, 0.6), (0.16, 0.16, 0.5), 0.0),
                  confidence=1.0)
    grid = finish_grid("L0", 0.0, 2.7, lo, CELL, free, wall, [ext], min_piece_m2=0.0)
    site = Site([Storey("L0", 0, 0.0, 2.7)], [], [ext], {"L0": grid}, 0.0, 0.0)
    res = one("extinguisher-travel-distance", site)
    # the far side's bottom corner is 6.4 m away in a straight line, ~26 m walking round the wall
    assert any(i.status == FAIL for i in res.items)
    near = res.grids["L0"][grid.index(np.array([6.6, 0.5]))[0], grid.index(np.array([6.6, 0.5]))[1]]
    assert near > 20


def test_no_extinguisher_means_the_whole_storey_is_uncovered():
    res = one("extinguisher-travel-distance", site_of([]))
    assert res.status == FAIL and res.storeys[0]["uncovered_share"] == pytest.approx(1.0)


@pytest.mark.parametrize("bottom, top, sigma, status", [
    (0.35, 0.9, 0.01, PASS),
    (1.30, 1.85, 0.01, FAIL),  # too high
    (0.02, 0.57, 0.01, FAIL),  # too low
    (0.97, 1.52, 0.05, UNDECIDED),  # 1.52 ± 0.05 straddles 1.53
    (0.35, 1.25, 0.01, PASS),  # a tall (heavy) unit: limit 1.07 m -> fails
])
def test_mounting_height(bottom, top, sigma, status):
    res = one("extinguisher-mounting-height", site_of([extinguisher(1, 5.0, bottom, top, sigma=sigma)]))
    (item,) = res.items
    if top - bottom > 0.75:  # taller than 0.75 m: over 18 kg, the top must be at most 1.07 m
        assert item.status == FAIL and item.limit["max_top_m"] == pytest.approx(1.07)
    else:
        assert item.status == status, item.reason
    assert item.measured["top_uncertainty_m"] >= sigma


def test_an_unconfirmed_or_misshapen_extinguisher_is_no_finding():
    res = one("extinguisher-mounting-height", site_of([extinguisher(1, 5.0, 1.3, 1.85, conf=0.1)]))
    assert res.items == [] and res.unconfirmed == [1]
    big = Subject(2, "fire extinguisher", "L0", None, OrientedBox((5, 0.3, 1.0), (3.0, 0.5, 2.0), 0.0), confidence=1)
    (item,) = one("extinguisher-mounting-height", site_of([big])).items
    assert item.status == UNDECIDED and "not the shape" in item.reason


def test_obstruction_in_front_and_not_beside():
    ext = extinguisher(1, 5.0)
    assert list(facing(site_of([ext]).grids["L0"], ext)) == pytest.approx([0, 1])
    can = Subject(2, "trash can", "L0", None, OrientedBox((5.0, 0.6, 0.21), (0.32, 0.32, 0.42), 0.0))
    beside = Subject(3, "trash can", "L0", None, OrientedBox((5.8, 0.6, 0.21), (0.32, 0.32, 0.42), 0.0))
    far = Subject(4, "trash can", "L0", None, OrientedBox((5.0, 1.6, 0.21), (0.32, 0.32, 0.42), 0.0))
    (item,) = one("extinguisher-obstruction", site_of([ext, can, beside, far])).items
    assert item.status == FAIL and item.assets == [1, 2]
    (item,) = one("extinguisher-obstruction", site_of([ext, beside, far])).items
    assert item.status == PASS
    # with Gaussians: an object obstructs by what it occupies, not by its (merged) box
    pts = np.column_stack([np.full(50, 5.0), np.linspace(0.5, 0.7, 50), np.full(50, 0.3)])
    merged = Subject(5, "door", "L0", None, OrientedBox((9.0, 1.0, 1.0), (9.0, 2.0, 2.0), 0.0), points=pts)
    wide_empty = Subject(6, "door", "L0", None, OrientedBox((5.0, 1.0, 1.0), (3.0, 2.0, 2.0), 0.0),
                         points=np.array([[3.6, 0.01, 1.0]] * 10))
    (item,) = one("extinguisher-obstruction", site_of([ext, merged, wide_empty])).items
    assert item.status == FAIL and item.assets == [1, 5]


def door(i, x, conf=0.9):
    return Subject(i, "door", "L0", None, OrientedBox((x, 0.02, 1.05), (0.9, 0.04, 2.1), 0.0), confidence=conf)


def sign(i, x, z=2.28, conf=0.9):
    return Subject(i, "exit sign", "L0", None, OrientedBox((x, 0.03, z), (0.32, 0.05, 0.16), 0.0), confidence=conf)


def test_exit_sign_above_or_beside_each_door():
    subjects = [door(1, 3.0), sign(2, 3.0), door(3, 8.0), door(4, 13.0), sign(5, 13.8, z=1.9),
                door(6, 18.0), sign(7, 18.0, conf=0.05), door(8, 24.0), sign(9, 24.0, z=2.28 + 1.0)]
    res = one("exit-sign-at-door", site_of(subjects))
    status = {i.assets[0]: i.status for i in res.items}
    assert status == {1: PASS, 3: FAIL, 4: PASS, 6: UNDECIDED, 8: FAIL}


def test_an_exempt_door_is_not_checked(tmp_path):
    import yaml

    from splatscan.checks.rules import builtin_path

    doc = yaml.safe_load(builtin_path("osha-exit-signs").read_text())
    doc["rules"][0]["params"]["exempt_doors"] = [3]
    p = tmp_path / "r.yaml"
    p.write_text(yaml.safe_dump(doc))
    rule = load_rules([p]).rules[0]
    (res,) = evaluate_rules([rule], site_of([door(1, 3.0), door(3, 8.0)]))
    assert [i.assets[0] for i in res.items] == [1]


def test_an_exit_sign_hidden_behind_a_cupboard_fails():
    hanging = Subject(1, "exit sign", "L0", None, OrientedBox((15.0, 1.0, 2.3), (0.32, 0.05, 0.16), 90.0))
    shelf = Subject(2, "cupboard", "L0", None, OrientedBox((15.0, 1.0, 1.2), (0.4, 2.0, 2.0), 90.0))
    (ok,) = one("exit-sign-visible", site_of([hanging])).items
    assert ok.status == PASS and ok.measured["hidden_share"] == 0
    # a full-width panel right under the sign hides it from one side only: 50 %, not more
    wall = Subject(3, "whiteboard", "L0", None, OrientedBox((14.5, 1.0, 1.3), (2.0, 0.05, 2.3), 90.0))
    (item,) = one("exit-sign-visible", site_of([hanging, wall])).items
    assert 0.4 < item.measured["hidden_share"] < 0.6
    screens = [wall, Subject(4, "whiteboard", "L0", None, OrientedBox((15.5, 1.0, 1.3), (2.0, 0.05, 2.3), 90.0))]
    (item,) = one("exit-sign-visible", site_of([hanging, *screens])).items
    assert item.status == FAIL and set(item.assets[1:]) == {3, 4}
    del shelf
