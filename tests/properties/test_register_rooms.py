"""The register's rooms and containment (``register.rooms``) on random wall layouts: a storey's
seen floor (one or two rectangles), walls across it (axis-aligned, with or without a doorway).
Nothing raises; rooms lie on the floor, none is smaller than the smallest room; a floor without
walls is one room and a floor cut by an unbroken wall is two; each room's outline holds its own
inner point, which ``locate`` puts in that room; ``storey_at`` finds the storey of any height
inside one."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from splatscan.register.model import Storey
from splatscan.register.rooms import StoreyGrid, locate, partition, room_polygons, storey_at
from tests.properties.budget import examples

CELL = 0.1
DOORWAY_M = 0.9
MIN_ROOM_M2 = 1.5
STOREY = Storey("L0", 0, 0.0, 2.7)


def _grid(interior: np.ndarray, wall: np.ndarray) -> StoreyGrid:
    return StoreyGrid(np.zeros(2), CELL, interior, wall, np.zeros(interior.shape, np.int32))


@st.composite
def layouts(draw):
    """(interior, wall) boolean grids of up to 8 m x 6 m."""
    nx, ny = draw(st.integers(20, 80)), draw(st.integers(20, 60))
    interior = np.zeros((nx, ny), bool)
    for _ in range(draw(st.integers(1, 2))):  # one floor, or an L / T of two rectangles
        x0, y0 = draw(st.integers(0, nx - 10)), draw(st.integers(0, ny - 10))
        x1, y1 = draw(st.integers(x0 + 10, nx)), draw(st.integers(y0 + 10, ny))
        interior[x0:x1, y0:y1] = True
    wall = np.zeros((nx, ny), bool)
    for _ in range(draw(st.integers(0, 4))):
        vertical = draw(st.booleans())
        at = draw(st.integers(0, (nx if vertical else ny) - 1))
        lo, hi = sorted((draw(st.integers(0, ny if vertical else nx)), draw(st.integers(0, ny if vertical else nx))))
        line = np.zeros(ny if vertical else nx, bool)
        line[lo:hi] = True
        if draw(st.booleans()):  # a doorway in it
            d = draw(st.integers(0, len(line) - 1))
            line[d:d + int(DOORWAY_M / CELL) + 2] = False
        if vertical:
            wall[at, :] |= line
        else:
            wall[:, at] |= line
    return interior, wall


@settings(max_examples=examples(80))
@given(layouts())
def test_rooms_of_a_random_layout(layout):
    interior, wall = layout
    grid = partition(_grid(interior, wall), DOORWAY_M, MIN_ROOM_M2)
    labels = grid.labels
    assert not (labels[~interior] > 0).any(), "a room outside the seen floor"
    _, counts = np.unique(labels[labels > 0], return_counts=True)
    assert (counts * CELL * CELL >= MIN_ROOM_M2 - 1e-9).all(), "a room under the smallest room's area"
    rooms = room_polygons(grid, STOREY)
    assert len({r.id for r in rooms}) == len(rooms) <= len(counts)
    for r in rooms:
        poly = Polygon(r.polygon)
        assert r.storey == "L0" and r.area_m2 > 0 and poly.is_valid
        inner = poly.representative_point()
        storey, room = locate(np.array([inner.x, inner.y, 1.0]), [STOREY], rooms)
        assert storey == "L0" and room is not None
        assert Polygon(next(q for q in rooms if q.id == room).polygon).distance(inner) == 0.0


@settings(max_examples=examples(40))
@given(st.integers(40, 80), st.integers(20, 50), st.floats(0.35, 0.65))
def test_an_unbroken_wall_makes_two_rooms_and_none_one(nx, ny, where):
    """Each side at least 1.4 m x 2 m: wider than a doorway, larger than the smallest room (a
    side narrower than a doorway is no room of its own: it joins its neighbour)."""
    interior = np.zeros((nx + 8, ny + 8), bool)
    interior[4:4 + nx, 4:4 + ny] = True
    wall = np.zeros_like(interior)
    assert len(room_polygons(partition(_grid(interior, wall), DOORWAY_M, MIN_ROOM_M2), STOREY)) == 1
    at = 4 + int(where * nx)
    wall[at, :] = True
    assert len(room_polygons(partition(_grid(interior, wall), DOORWAY_M, MIN_ROOM_M2), STOREY)) == 2


@settings(max_examples=examples(150))
@given(st.lists(st.tuples(st.floats(2.2, 5.0), st.floats(2.0, 4.0)), min_size=1, max_size=4), st.data())
def test_storey_at_finds_the_storey_of_a_height_inside_it(gaps_heights, data):
    storeys, elevation = [], data.draw(st.floats(-5, 5))
    for i, (gap, height) in enumerate(gaps_heights):
        height = min(height, gap)  # a storey reaches up to the next one's floor at most
        storeys.append(Storey(f"L{i}", i, elevation, height))
        elevation += gap
    k = data.draw(st.integers(0, len(storeys) - 1))
    s = storeys[k]
    # up to its ceiling, and short of the next floor by more than storey_at's tolerance (0.3 m:
    # a floor's own objects stand on it)
    reach = s.height if k == len(storeys) - 1 else min(s.height, storeys[k + 1].elevation - s.elevation - 0.31)
    z = s.elevation + data.draw(st.floats(0.0, 0.99)) * reach
    shuffled = data.draw(st.permutations(storeys))
    assert storey_at(z, shuffled) == s
    assert storey_at(storeys[0].elevation - 10.0, shuffled) == storeys[0]  # below every floor: the lowest
    top = storeys[-1]
    assert storey_at(top.elevation + top.height + 0.6, shuffled) is None
