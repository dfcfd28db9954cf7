"""The splat test at a seen place with no asset: bare walls, corners and floors are flat parts;
an object standing there, or a cabinet's sides, are not."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from splatscan.design.visibility import Occupancy

ROOM = SimpleNamespace(polygon=((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)))
STOREY = SimpleNamespace(elevation=0.0, height=2.6)


def _grid(a: np.ndarray, b: np.ndarray, c: np.ndarray, step: float = 0.02) -> np.ndarray:
    """Points on the parallelogram a + s (b - a) + t (c - a), s, t in [0, 1]."""
    s, t = np.meshgrid(np.arange(0, 1 + 1e-9, step / np.linalg.norm(b - a)),
                       np.arange(0, 1 + 1e-9, step / np.linalg.norm(c - a)))
    return a + s.reshape(-1, 1) * (b - a) + t.reshape(-1, 1) * (c - a)


def _walls() -> np.ndarray:
    """The room's walls y = 0 and x = 0 and its floor, near the corner at the origin."""
    p = np.array
    return np.vstack([_grid(p([0.0, 0.0, 0.0]), p([2.0, 0.0, 0.0]), p([0.0, 0.0, 2.6])),
                      _grid(p([0.0, 0.0, 0.0]), p([0.0, 2.0, 0.0]), p([0.0, 0.0, 2.6])),
                      _grid(p([0.0, 0.0, 0.0]), p([2.0, 0.0, 0.0]), p([0.0, 2.0, 0.0]))])


def _occupancy(points: np.ndarray, rooms=(ROOM,)) -> Occupancy:
    gaussians = SimpleNamespace(means=points, opacities=np.ones(len(points)))
    scan = SimpleNamespace(gaussians=lambda: gaussians)
    frame = SimpleNamespace(to_building=lambda x: np.asarray(x, float))
    return Occupancy(scan, frame, rooms, (STOREY,))


def test_a_bare_corner_is_flat_and_a_box_in_it_is_not() -> None:
    # an extinguisher's place (0.3 x 0.2 x 0.6) on the wall y = 0, 0.12 m from the corner
    center, size, yaw = (0.12, 0.1, 0.6), (0.3, 0.2, 0.6), 0.0
    bare = _occupancy(_walls()).spread(center, size, yaw)
    assert bare is not None and bare < 0.002
    # without the rooms the two walls are one thick cloud: the reason for the split
    one_cloud = _occupancy(_walls(), rooms=()).spread(center, size, yaw)
    assert one_cloud is not None and one_cloud > 0.01
    p = np.array
    body = np.vstack([_grid(p([0.05, 0.2, 0.35]), p([0.25, 0.2, 0.35]), p([0.05, 0.2, 0.85])),
                      _grid(p([0.05, 0.0, 0.35]), p([0.05, 0.2, 0.35]), p([0.05, 0.0, 0.85])),
                      _grid(p([0.25, 0.0, 0.35]), p([0.25, 0.2, 0.35]), p([0.25, 0.0, 0.85]))])
    there = _occupancy(np.vstack([_walls(), body])).spread(center, size, yaw)
    assert there is not None and there > 0.01


def test_an_open_cabinet_against_the_wall_is_not_a_bare_wall() -> None:
    # its back panel lies on the wall; only its sides, 0.45 m deep, tell it is there
    p = np.array
    sides = np.vstack([_grid(p([x, 0.0, 0.0]), p([x, 0.45, 0.0]), p([x, 0.0, 1.8])) for x in (1.0, 2.0)])
    center, size, yaw = (1.5, 0.225, 0.9), (1.0, 0.45, 1.8), 0.0
    spread = _occupancy(np.vstack([_walls(), sides])).spread(center, size, yaw)
    assert spread is not None and spread > 0.01
    bare = _occupancy(_walls()).spread(center, size, yaw)
    assert bare is not None and bare < 0.002


def test_mask_evidence_counts_the_mask_s_pixels_not_its_box() -> None:
    # an L-shaped mask whose box spans the place while its pixels do not reach it
    from splatscan.design.visibility import MaskEvidence
    from splatscan.scene.masks import MaskRecord

    ell = np.zeros((40, 40), bool)
    ell[0:40, 0:5] = True
    ell[35:40, 0:40] = True
    solid = np.zeros((40, 40), bool)
    solid[15:25, 15:25] = True

    class Cam:
        width = height = 40
        name = "v0"

        def project(self, pts):
            return np.array([[20.0, 20.0]]), np.array([3.0])

    for mask, expected in ((ell, 0), (solid, 1)):
        masks = SimpleNamespace(masks=[MaskRecord.from_mask(1, "lamp", mask, 0.9)])
        scan = SimpleNamespace(cameras={"v0": Cam()}, has_masks=lambda v: True, read_masks=lambda v, m=masks: m)
        assert MaskEvidence(scan, 10.0).views("lamp", np.zeros(3), ["v0"]) == expected
        # a mask an asset holds (a sighting: the relabelled mask keeps the detector mask's box)
        # is that asset's, no evidence of another thing at the place
        held = [SimpleNamespace(view="v0", mask=7, bbox=tuple(b + 0.004 for b in masks.masks[0].bbox), score=0.9)]
        assert MaskEvidence(scan, 10.0, held).views("lamp", np.zeros(3), ["v0"]) == 0


def test_a_sliver_edge_of_the_room_outline_does_not_make_a_bare_corner_thick() -> None:
    # the outline's corner at the origin cut by a 4 cm jog: the points of both walls beside it
    # would be one part, two perpendicular planes; the jog is no wall, the corner stays bare
    jog = SimpleNamespace(polygon=((0.04, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0), (0.0, 0.04)))
    center, size, yaw = (0.12, 0.1, 0.6), (0.3, 0.2, 0.6), 0.0
    bare = _occupancy(_walls(), rooms=(jog,)).spread(center, size, yaw)
    assert bare is not None and bare < 0.002
