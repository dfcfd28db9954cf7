"""The front of a wall-mounted unit from the evidence, and its clear space: only what stands in
front of it obstructs; flush wall-mounted neighbours beside it never do."""

from __future__ import annotations

import numpy as np
import pytest

from splatscan.checks.engine import FAIL, PASS, UNDECIDED, Site, Subject
from splatscan.checks.front import CAMERAS, ROOM_OUTLINE, WALL_PLANE, WallSamples, front_of
from splatscan.register.model import OrientedBox, Storey

from .test_engine import extinguisher, one, site_of


def wall_plane(y: float, x0: float, x1: float, z1: float = 2.7, spacing: float = 0.05) -> WallSamples:
    """The vertical surface Gaussians of a wall face at y (both faces of a thin panel alike)."""
    xs, zs = np.meshgrid(np.arange(x0, x1, spacing), np.arange(0.0, z1, spacing), indexing="ij")
    xyz = np.column_stack([xs.ravel(), np.full(xs.size, y), zs.ravel()])
    return WallSamples(xyz, np.tile([0.0, 1.0], (len(xyz), 1)), np.full(len(xyz), 0.6 * spacing ** 2))


def on_wall(i, label, x, size, bottom, wall_y=0.0):
    length, width, height = size
    y = wall_y + width / 2
    return Subject(i, label, "L0", "L0-R01", OrientedBox((x, y, bottom + height / 2), size, 0.0), confidence=0.9)


def unit_item(res, unit_id=1):
    return next(i for i in res.items if i.assets[0] == unit_id)


@pytest.mark.parametrize("wall_y", [0.0, 1.0])  # the corridor's wall; a partition standing in open floor
@pytest.mark.parametrize("gap", [0.05, 0.15, 0.3])
def test_flush_doors_windows_signs_and_alarms_beside_a_unit_never_obstruct(gap, wall_y):
    ext = extinguisher(1, 5.0)  # 0.16 m wide on the wall, facing +y
    ext = Subject(1, ext.label, "L0", "L0-R01", OrientedBox((5.0, wall_y + 0.08, 0.62), (0.16, 0.16, 0.55), 0.0),
                  confidence=0.9)
    edge = 5.0 + 0.08 + gap
    beside = [on_wall(2, "door", edge + 0.45, (0.9, 0.05, 2.1), 0.0, wall_y),
              on_wall(3, "door", 5.0 - 0.08 - gap - 0.45, (0.9, 0.05, 2.1), 0.0, wall_y),
              on_wall(4, "window", edge + 1.0 + 0.6, (1.2, 0.1, 1.1), 0.9, wall_y),
              on_wall(5, "exit sign", edge + 0.16, (0.32, 0.05, 0.16), 2.2, wall_y),
              on_wall(6, "fire alarm", 5.0 - 0.08 - gap - 0.05, (0.1, 0.1, 0.12), 1.2, wall_y)]
    site = site_of([ext] + beside, width=4.0 if wall_y else 2.0)
    site.walls = wall_plane(wall_y, 0.0, 30.0) if not wall_y else wall_plane(wall_y, 2.0, 9.0, z1=2.2)
    item = unit_item(one("extinguisher-obstruction", site))
    assert item.status == PASS, item.reason
    assert item.measured["front_from"] == WALL_PLANE and item.measured["facing"] == [0.0, 1.0]
    assert set(item.measured["flush_beside"]) >= {2, 3, 4, 5, 6}


@pytest.mark.parametrize("label, size, depth, status", [
    ("drinking fountain", (0.45, 0.35, 0.9), 0.25, FAIL), ("trash can", (0.32, 0.32, 0.42), 0.6, FAIL),
    ("chair", (0.5, 0.5, 1.0), 0.45, FAIL), ("cart", (0.6, 0.4, 0.9), 0.8, FAIL),
    ("trash can", (0.32, 0.32, 0.42), 1.3, PASS)])
def test_what_stands_in_front_obstructs_at_any_depth_of_the_clear_space(label, size, depth, status):
    ext = extinguisher(1, 5.0)
    front_face = 0.16
    o = Subject(2, label, "L0", "L0-R01", OrientedBox((5.0, front_face + depth + size[1] / 2, size[2] / 2), size, 0.0),
                confidence=0.9)
    site = site_of([ext, o])
    site.walls = wall_plane(0.0, 0.0, 30.0)
    (item,) = one("extinguisher-obstruction", site).items
    assert item.status == status, item.reason


def test_a_neighbour_close_beside_but_not_in_front_does_not_obstruct():
    ext = extinguisher(1, 5.0)
    fountain = Subject(2, "drinking fountain", "L0", "L0-R01", OrientedBox((5.0 + 0.08 + 0.12 + 0.25, 0.2, 0.45),
                                                                          (0.5, 0.4, 0.9), 0.0), confidence=0.9)
    site = site_of([ext, fountain])
    site.walls = wall_plane(0.0, 0.0, 30.0)
    (item,) = one("extinguisher-obstruction", site).items
    assert item.status in (PASS, UNDECIDED) and item.status != FAIL, item.reason


def test_a_unit_on_a_free_standing_partition_faces_away_from_it():
    """The room outline has no wall there (the partition stands in open floor); the splat's
    vertical surfaces do."""
    ext = Subject(1, "fire extinguisher", "L0", "L0-R01", OrientedBox((5.0, 1.08, 0.62), (0.16, 0.16, 0.55), 0.0),
                  confidence=0.9)
    site = site_of([ext], width=4.0)
    site.walls = wall_plane(1.0, 3.0, 7.0, z1=1.5)
    front, how = front_of(ext, site.walls, site.grids["L0"])
    assert list(front) == [0.0, 1.0] and how["front_from"] == WALL_PLANE
    # without the splat's walls, the floor plan alone cannot tell (free floor both ways)
    front, how = front_of(ext, None, site.grids["L0"])
    assert how["front_from"] in (ROOM_OUTLINE, None)


def test_the_cameras_side_decides_where_no_wall_is_seen():
    ext = Subject(1, "fire extinguisher", "L0", "L0-R01", OrientedBox((5.0, 2.0, 0.62), (0.16, 0.16, 0.55), 0.0),
                  confidence=0.9, seen_from=np.array([[4.0, 3.5, 1.5], [5.5, 3.8, 1.5], [6.0, 3.0, 1.4]]))
    site = Site([Storey("L0", 0, 0.0, 2.7)], [], [ext], {}, 0.0, 0.0)
    front, how = front_of(ext, None, None)
    assert list(front) == [0.0, 1.0] and how["front_from"] == CAMERAS
    (item,) = one("extinguisher-obstruction", site).items
    assert item.status == PASS and item.measured["front_from"] == CAMERAS


def test_a_stray_piece_is_named_once_and_judged_under_no_rule():
    from splatscan.checks.engine import evaluate_rules
    from splatscan.checks.rules import load_rules
    from splatscan.checks.run import strays_json

    ext = extinguisher(1, 5.0)
    piece = Subject(2, "fire extinguisher", "L0", "L0-R01", OrientedBox((9.0, 0.05, 0.2), (0.06, 0.05, 0.1), 0.0),
                    confidence=0.9)  # a scrap split off, near the floor
    site = site_of([ext, piece])
    site.walls = wall_plane(0.0, 0.0, 30.0)
    results = evaluate_rules(load_rules().rules, site)
    for res in results:
        assert all(2 not in it.assets[:1] for it in res.items), res.rule.id
    assert {res.rule.id for res in results if 2 in res.strays} >= {"extinguisher-mounting-height",
                                                                   "extinguisher-obstruction"}
    (named,) = strays_json(site)
    assert named["asset"] == 2 and "stray piece" in named["reason"]


def test_the_obstruction_layouts_plant_obstacles_and_compliant_neighbours():
    from splatscan.checks.engine import evaluate_rules
    from splatscan.checks.rules import load_rules
    from splatscan.synthetic.check_layouts import obstacle_kinds
    from splatscan.synthetic.violations import parse_violations, plant, truth_site

    counts = parse_violations("obstacles=4,beside=2,partition=2")
    scene, planted = plant("office", "tiny", 0, counts)
    site = truth_site(scene)
    rule = next(r for r in load_rules().rules if r.id == "extinguisher-obstruction")
    (res,) = evaluate_rules([rule], site)
    status = {it.assets[0]: it for it in res.items}
    obstacles = [p for p in planted if p["kind"] == "obstacles" and "rule" in p]
    kinds = obstacle_kinds(scene.classes)
    assert [p["obstacle_label"] for p in obstacles] == [kinds[k % len(kinds)] for k in range(len(obstacles))]
    assert len(obstacles) >= 2 and set(kinds) == {"trash can", "chair", "lamp"}
    for p in planted:
        if "rule" in p and "object" in p:  # a planted violation: the truth fails it, blaming its obstacle
            assert status[p["object"]].status == FAIL and p["obstacle"] in status[p["object"]].assets
        elif p["kind"] == "beside" and "unit" in p:  # beside a door or a neighbour: compliant
            assert status[p["unit"]].status == PASS, status[p["unit"]].reason
    assert any(p["kind"] == "partition" for p in planted)
    for p in (p for p in planted if p["kind"] == "partition" and "unit" in p):
        assert status[p["unit"]].measured["front_from"] == WALL_PLANE  # the panel is a wall plane
    assert scene.classes == build_scene_classes("office")  # the scan's classes are the preset's


def build_scene_classes(preset):
    from splatscan.synthetic.layouts import CORRIDOR_CLASSES, OFFICE_CLASSES

    return {"corridor": CORRIDOR_CLASSES, "office": OFFICE_CLASSES}[preset]


def test_a_second_detection_of_a_unit_is_a_stray_piece_of_the_larger():
    from splatscan.checks.engine import stray_problem

    a = Subject(1, "fire alarm", "L0", None, OrientedBox((2.37, -6.17, 1.265), (0.073, 0.036, 0.13), 75.0))
    b = Subject(2, "fire alarm", "L0", None, OrientedBox((2.37, -6.20, 1.28), (0.077, 0.036, 0.10), 94.0))
    assert stray_problem(a, [a, b]) is None
    assert "second detection of it" in stray_problem(b, [a, b])
    far = Subject(3, "fire alarm", "L0", None, OrientedBox((4.0, -6.2, 1.28), (0.077, 0.036, 0.10), 94.0))
    assert stray_problem(far, [a, far]) is None
