"""The checks engine (``checks.engine.evaluate_rules``) on random inventories and rule sets: a
floor with walls, assets of every class the rules name (and others) anywhere on it, of any size
and orientation, confirmed or not; the built-in rules with their limits scaled at random.
Nothing raises; every item has a known status and names known assets; an unconfirmed
detection gets no finding of its own and no failure rests on it; a rule's status is the worst
of its items."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from splatscan.checks.engine import FAIL, PASS, STATUSES, UNDECIDED, Site, Subject, evaluate_rules
from splatscan.checks.rules import Quantity, load_rules
from splatscan.checks.walkable import finish_grid
from splatscan.register.model import OrientedBox, Storey
from tests.properties.budget import examples

CELL = 0.1
RULES = load_rules().rules
LABELS = ("fire extinguisher", "fire alarm", "exit sign", "door", "chair", "table")
MIN_CONFIDENCE = 0.25


@st.composite
def sites(draw):
    length, width = draw(st.integers(3, 14)), draw(st.integers(2, 6))
    lo = np.array([-0.5, -0.5])
    shape = (int((length + 1) / CELL), int((width + 1) / CELL))
    ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    x, y = lo[0] + (ii + 0.5) * CELL, lo[1] + (jj + 0.5) * CELL
    floor = (x > 0) & (x < length) & (y > 0) & (y < width)
    wall = np.zeros(shape, bool)
    if draw(st.booleans()):  # a wall across, with a gap somewhere
        at, gap = draw(st.floats(0.5, length - 0.5)), draw(st.floats(0.0, width))
        wall = (np.abs(x - at) < 0.1) & (np.abs(y - gap) > 0.5)
    subjects = []
    for i in range(draw(st.integers(0, 10))):
        label = draw(st.sampled_from(LABELS))
        size = (draw(st.floats(0.03, 3.0)), draw(st.floats(0.03, 1.0)), draw(st.floats(0.03, 3.0)))
        size = (max(size[0], size[1]), min(size[0], size[1]), size[2])
        centre = (draw(st.floats(-0.3, length + 0.3)), draw(st.floats(-0.3, width + 0.3)), draw(st.floats(0.0, 3.0)))
        yaw = draw(st.sampled_from((0.0, 37.0, 90.0, 179.0)))
        subjects.append(Subject(i + 1, label, "L0", "L0-R01" if draw(st.booleans()) else None,
                                OrientedBox(centre, size, yaw), draw(st.floats(0.0, 0.2)), draw(st.floats(0.0, 0.2)),
                                confidence=draw(st.floats(0.0, 1.0))))
    grid = finish_grid("L0", 0.0, 2.7, lo, CELL, floor, wall, subjects, min_piece_m2=0.0)
    rooms = [("L0-R01", "L0", [[0, 0], [length, 0], [length, width], [0, width]])]
    return Site([Storey("L0", 0, 0.0, 2.7)], rooms, subjects, {"L0": grid}, 0.004, MIN_CONFIDENCE)


@st.composite
def rule_sets(draw):
    """Some of the built-in rules, each length / area / mass / ratio limit scaled by 0.2-3x."""
    chosen = draw(st.lists(st.sampled_from(RULES), min_size=1, max_size=len(RULES), unique_by=lambda r: r.id))
    out = []
    for r in chosen:
        params = {}
        for k, v in r.params.items():
            if isinstance(v, Quantity):
                f = draw(st.sampled_from((0.2, 0.5, 1.0, 1.5, 3.0)))
                v = Quantity(min(v.value * f, 1.0) if v.unit == "1" else v.value * f, v.unit)
            params[k] = v
        out.append(dataclasses.replace(r, params=params))
    return out


@settings(max_examples=examples(100))
@given(sites(), rule_sets())
def test_every_rule_on_a_random_inventory(site, rules):
    results = evaluate_rules(rules, site)
    assert [r.rule.id for r in results] == [r.id for r in rules]
    ids = {s.id for s in site.subjects}
    unconfirmed = {s.id for s in site.subjects if s.confidence < MIN_CONFIDENCE}
    for res in results:
        assert set(res.unconfirmed) <= unconfirmed
        statuses = {i.status for i in res.items}
        assert statuses <= set(STATUSES)
        worst = FAIL if FAIL in statuses else UNDECIDED if UNDECIDED in statuses else PASS
        assert res.status == worst
        for item in res.items:
            assert set(item.assets) <= ids
            if item.assets:
                assert item.assets[0] not in unconfirmed, f"{res.rule.id}: a finding of an unconfirmed detection"
            if item.status == FAIL:
                assert not set(item.assets) & unconfirmed, \
                    f"{res.rule.id}: a failure resting on an unconfirmed detection"
            item.to_json()
