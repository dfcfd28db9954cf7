"""The codebook's 2B-2F (``codebook.build.associate``: semantic merging, low-weight filtering,
spatial merging, the fold, label voting) on random mask / Gaussian incidences: nothing raises,
every mask is in at most one object, an object's Gaussians are rows of the splat, its label is
one its masks voted for. 2B works in view order (GAGA's rule), so the objects depend on it in
general; where the method promises otherwise — objects whose masks share no Gaussian with any
other object's, each mask covering most of its object — any view order gives the same objects,
and 2D's single linkage (connected components) and 2F's vote do not depend on the order of
their inputs."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from splatscan.codebook.build import CodebookParams, associate
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.spatial_merge import spatial_merge
from splatscan.codebook.voting import vote_label
from tests.properties.budget import examples

LABELS = ("door", "window", "chair")
N_GAUSSIANS = 80
PARAMS = {"default": CodebookParams(), "paper": CodebookParams.from_preset("paper")}


def _entry(view: str, mask_id: int, label: str, rows, score: float, depth: float) -> MaskEntry:
    return MaskEntry(view, mask_id, label, score, depth, np.unique(np.asarray(rows, np.int32)))


@st.composite
def incidences(draw) -> list[MaskEntry]:
    """Views of random masks: random Gaussian subsets (empty ones too), labels, scores, depths."""
    entries = []
    for v in range(draw(st.integers(1, 6))):
        for m in range(draw(st.integers(0, 6))):
            rows = draw(st.lists(st.integers(0, N_GAUSSIANS - 1), max_size=30))
            entries.append(_entry(f"f{v:04d}_c0", m + 1, draw(st.sampled_from(LABELS)), rows,
                                  draw(st.floats(0.05, 1.0)),
                                  draw(st.sampled_from((float("nan"), 0.0, 0.5, 2.0, 7.5)))))
    return entries


def _means() -> np.ndarray:
    return np.random.default_rng(0).uniform(0, 4, size=(N_GAUSSIANS, 3))


def _check(objs: list[CodebookObject], entries: list[MaskEntry]) -> None:
    seen: list[int] = [i for o in objs for i in o.masks]
    assert len(seen) == len(set(seen)), "a mask in two objects"
    for o in objs:
        assert o.masks and all(0 <= i < len(entries) for i in o.masks)
        g = np.asarray(o.gaussians)
        assert np.all(np.diff(g) > 0) and (g.size == 0 or (g.min() >= 0 and g.max() < N_GAUSSIANS))
        assert o.label in {entries[i].label for i in o.masks}


@settings(max_examples=examples(120))
@given(incidences(), st.sampled_from(sorted(PARAMS)))
def test_associate_places_every_mask_at_most_once(entries, preset):
    objs = associate(entries, N_GAUSSIANS, PARAMS[preset], {}, _means())
    _check(objs, entries)
    placed = {i for o in objs for i in o.masks}
    assert all(entries[i].gaussians.size for i in placed), "a mask without inliers cannot be placed in 3D"


@st.composite
def separated_objects(draw):
    """Disjoint objects (blocks of Gaussian rows); each view sees some, each mask most of one."""
    n_obj = draw(st.integers(1, 5))
    size = N_GAUSSIANS // n_obj
    labels = [draw(st.sampled_from(LABELS)) for _ in range(n_obj)]
    views = []
    for _v in range(draw(st.integers(2, 6))):
        masks = []
        for k in draw(st.lists(st.integers(0, n_obj - 1), min_size=1, max_size=n_obj, unique=True)):
            block = np.arange(k * size, (k + 1) * size)
            keep = draw(st.lists(st.booleans(), min_size=size, max_size=size))
            rows = block[np.asarray(keep, bool)]
            if rows.size < 0.8 * size:  # most of the object: two masks of it overlap well above 2B's tau
                rows = block[: int(np.ceil(0.8 * size))]
            masks.append((k, rows))
        views.append(masks)
    return labels, views


def _entries_in(order, labels, views) -> tuple[list[MaskEntry], list[int]]:
    entries, truth = [], []
    for v in order:
        for m, (k, rows) in enumerate(views[v]):
            entries.append(_entry(f"f{v:04d}_c0", m + 1, labels[k], rows, 0.8, 2.0))
            truth.append(k)
    return entries, truth


def _partition(objs, entries) -> set[frozenset]:
    return {frozenset((entries[i].view, entries[i].mask_id) for i in o.masks) for o in objs}


@settings(max_examples=examples(60))
@given(separated_objects(), st.randoms(use_true_random=False), st.sampled_from(sorted(PARAMS)))
def test_separated_objects_do_not_depend_on_the_view_order(case, rnd, preset):
    labels, views = case
    order = list(range(len(views)))
    entries, truth = _entries_in(order, labels, views)
    first = associate(entries, N_GAUSSIANS, PARAMS[preset], {}, _means())
    _check(first, entries)
    want = {frozenset((entries[i].view, entries[i].mask_id) for i in range(len(entries)) if truth[i] == k)
            for k in set(truth)}
    assert _partition(first, entries) == want, "one object per block"
    rnd.shuffle(order)
    shuffled, _ = _entries_in(order, labels, views)
    assert _partition(associate(shuffled, N_GAUSSIANS, PARAMS[preset], {}, _means()), shuffled) == want


@settings(max_examples=examples(80))
@given(st.lists(st.lists(st.integers(0, 30), min_size=1, max_size=12), min_size=1, max_size=8),
       st.randoms(use_true_random=False))
def test_single_linkage_does_not_depend_on_the_object_order(sets, rnd):
    objs = [CodebookObject("door", [k], np.unique(np.asarray(s, np.int64))) for k, s in enumerate(sets)]
    order = list(range(len(objs)))
    rnd.shuffle(order)
    a = spatial_merge(objs, 31, tau_spatial=0.3, linkage="single")
    b = spatial_merge([objs[k] for k in order], 31, tau_spatial=0.3, linkage="single")
    assert {frozenset(o.masks) for o in a} == {frozenset(o.masks) for o in b}
    assert sorted(m for o in a for m in o.masks) == list(range(len(objs)))


@settings(max_examples=examples(80))
@given(st.lists(st.tuples(st.sampled_from(LABELS), st.integers(1, 1000)), min_size=1, max_size=10),
       st.randoms(use_true_random=False))
def test_the_vote_does_not_depend_on_the_mask_order_without_ties(votes, rnd):
    entries = [_entry("v", k, lab, [0], score / 997.0, 1.0) for k, (lab, score) in enumerate(votes)]
    ids = list(range(len(entries)))
    label, sums = vote_label(ids, entries)
    if sorted(sums.values())[-2:].count(max(sums.values())) > 1:
        return  # a tie: the first label seen wins, by the method's own rule
    rnd.shuffle(ids)
    assert vote_label(ids, entries)[0] == label
