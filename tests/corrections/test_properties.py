"""Properties of applying edits, on random inventories and random edit sequences (no scan: the
kinds that need none): a revert undoes its edit, reverting everything gives the codebook back,
and edits re-anchored onto the same job (as if made on another) land where they were made."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from splatscan.corrections import Base, apply_edits, new_edit, parse_merge, parse_patch, parse_revert
from splatscan.errors import InputError
from splatscan.inventory import AssetRecord

LABELS = ("chair", "door", "window")


@st.composite
def bases(draw) -> Base:
    """3..8 assets of disjoint Gaussian rows over random centres."""
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    sizes = [draw(st.integers(3, 30)) for _ in range(draw(st.integers(3, 8)))]
    means = rng.uniform(0, 10, size=(sum(sizes) + 20, 3))
    order = rng.permutation(len(means))
    assets, groups, k = [], {}, 0
    for i, n in enumerate(sizes, start=1):
        rows = np.sort(order[k : k + n]).astype(np.int64)
        k += n
        pts = means[rows]
        lo, hi, c = (tuple(float(v) for v in x) for x in (pts.min(0), pts.max(0), pts.mean(0)))
        assets.append(AssetRecord(i, draw(st.sampled_from(LABELS)), 0.8, {"door": 1.0}, 3, n, c, lo, hi))
        groups[i] = rows
    return Base("job-a", tuple(assets), groups, means)


ops = st.lists(
    st.tuples(
        st.sampled_from(("relabel", "delete", "restore", "box", "attributes", "merge")),
        st.integers(0, 100),
        st.integers(0, 100),
        st.sampled_from(LABELS),
    ),
    max_size=8,
)


def _request(kind, i, j, label, ids):
    a, b = ids[i % len(ids)], ids[j % len(ids)]
    if kind == "relabel":
        return parse_patch(a, {"label": label})[0]
    if kind in ("delete", "restore"):
        return parse_patch(a, {"deleted": kind == "delete"})[0]
    if kind == "box":
        return parse_patch(a, {"box": {"center": [i / 10, j / 10, 1.0]}})[0]
    if kind == "attributes":
        return parse_patch(a, {"attributes": {"tag": label, "note": None if i % 2 else "x"}})[0]
    return parse_merge({"asset_ids": [a, b]})


def _made(base, seq):
    edits = []
    for kind, i, j, label in seq:
        ids = [a.object_id for a in apply_edits(base, edits).assets]
        try:
            edits.append(new_edit(_request(kind, i, j, label, ids), base, edits, author="p", edit_id=f"e{len(edits)}"))
        except InputError:  # already true, merging an asset with itself or a deleted one, ...
            continue
    return edits


def _same(a, b):
    assert a.assets == b.assets and a.redirects == b.redirects and not a.conflicts and not b.conflicts
    assert set(a.groups) == set(b.groups) and all(np.array_equal(a.groups[k], b.groups[k]) for k in a.groups)


@settings(max_examples=40, derandomize=True, database=None, deadline=None)
@given(bases(), ops)
def test_a_revert_undoes_its_edit(base, seq):
    edits = _made(base, seq)
    if not edits:
        return
    undo = new_edit(parse_revert({"edit": edits[-1].id}), base, edits, author="p", edit_id="undo")
    _same(apply_edits(base, [*edits, undo]), apply_edits(base, edits[:-1]))


@settings(max_examples=40, derandomize=True, database=None, deadline=None)
@given(bases(), ops)
def test_reverting_everything_gives_the_codebook_back(base, seq):
    edits = _made(base, seq)
    for k, e in enumerate(reversed(list(edits))):
        edits.append(new_edit(parse_revert({"edit": e.id}), base, edits, author="p", edit_id=f"r{k}"))
    out = apply_edits(base, edits)
    _same(out, apply_edits(base, []))
    assert out.assets_corrected == 0


@settings(max_examples=40, derandomize=True, database=None, deadline=None)
@given(bases(), ops)
def test_reanchoring_onto_the_same_job_changes_nothing(base, seq):
    edits = _made(base, seq)
    elsewhere = [replace(e, job="job-b") for e in edits]
    _same(apply_edits(base, elsewhere), apply_edits(base, edits))
