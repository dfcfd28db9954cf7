"""Views side by side on threads (splatscan.threads): the same outputs, in the same order, as
one view after another, for the renderer and for 2A."""

from __future__ import annotations

import random
import time

import numpy as np
import pytest

from splatscan.errors import InputError
from splatscan.render import rasterize_batch
from splatscan.scene import ScanDir
from splatscan.threads import THREADS_ENV, ordered_map, worker_threads


def test_ordered_map_keeps_the_order_and_raises_where_the_item_was():
    rng = random.Random(0)
    delays = [rng.random() * 0.01 for _ in range(30)]

    def slow(i):
        time.sleep(delays[i])
        if i == 17:
            raise ValueError("item 17")
        return i * i

    got = []
    with pytest.raises(ValueError, match="item 17"):
        for x in ordered_map(slow, range(30), 3):
            got.append(x)
    assert got == [i * i for i in range(17)]
    assert list(ordered_map(lambda i: -i, range(5), 1)) == [0, -1, -2, -3, -4]


def test_the_thread_count_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv(THREADS_ENV, "3")
    assert worker_threads() == 3
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv(THREADS_ENV, bad)
        with pytest.raises(InputError, match=THREADS_ENV):
            worker_threads()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    from splatscan.synthetic.generate import generate_scan

    root = tmp_path_factory.mktemp("threads") / "scan"
    generate_scan(root, "corridor", "tiny", seed=2, contact_sheet=False)
    return ScanDir(root)


def test_rendering_on_threads_gives_the_serial_outputs(tiny, monkeypatch):
    g = tiny.gaussians()
    cams = list(tiny.cameras.values())[:12]
    rng = np.random.default_rng(3)
    tiles = [rng.random(((c.height + 15) // 16, (c.width + 15) // 16)) < 0.5 for c in cams]
    runs = {}
    for n in ("1", "2"):
        monkeypatch.setenv(THREADS_ENV, n)
        runs[n] = (list(rasterize_batch(g, cams, outputs=("median_depth", "alpha"), backend="cpu")),
                   list(rasterize_batch(g, cams, outputs=("median_depth",), backend="cpu", tiles=tiles)))
    for serial, threaded in zip(runs["1"], runs["2"], strict=False):
        assert len(serial) == len(threaded) == len(cams)
        for a, b in zip(serial, threaded, strict=False):
            for key in a:
                assert np.array_equal(a[key], b[key], equal_nan=True), key


def test_2a_on_threads_gives_the_serial_entries(tiny, monkeypatch):
    from splatscan.codebook.build import CodebookParams, collect_masks, ensure_depth

    params = CodebookParams(clean="off")
    ensure_depth(tiny, [v for v in tiny.view_names if tiny.has_masks(v)])
    means = tiny.gaussians().means
    got = {}
    for n in ("1", "2"):
        monkeypatch.setenv(THREADS_ENV, n)
        got[n] = collect_masks(tiny, means, params)
    assert len(got["1"]) == len(got["2"]) > 10
    for a, b in zip(got["1"], got["2"], strict=False):
        assert (a.view, a.mask_id, a.label) == (b.view, b.mask_id, b.label)
        assert np.array_equal(a.gaussians, b.gaussians)
        assert (a.rim is None and b.rim is None) or np.array_equal(a.rim, b.rim)
