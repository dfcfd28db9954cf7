"""The robust 2D fit of the design's frame and when it is not to be trusted."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from splatscan.design.align import align, storey_shift
from splatscan.design.params import DesignParams


def _scene(rng, n=12):
    labels = ["door", "lamp", "exit sign", "fire alarm"]
    xyz = np.column_stack([rng.uniform(0, 20, n), rng.uniform(0, 8, n), rng.uniform(0.5, 2.5, n)])
    return xyz, [labels[i % 4] for i in range(n)]


def _inputs(xyz_b, labels, angle, shift, dz, drop=(), outliers=0, rng=None):
    c, s = np.cos(angle), np.sin(angle)
    d_xy = (xyz_b[:, :2] - shift) @ np.array([[c, -s], [s, c]])  # design = R^-1 (b - t)
    els = [SimpleNamespace(center=(x, y, z - dz), scan_class=lab)
           for (x, y), z, lab in zip(d_xy, xyz_b[:, 2], labels, strict=False)]
    assets = [SimpleNamespace(center=tuple(p), label=lab) for i, (p, lab) in enumerate(zip(xyz_b, labels, strict=False))
              if i not in drop]
    for _ in range(outliers):
        assets.append(SimpleNamespace(center=(rng.uniform(0, 20), rng.uniform(0, 8), 1.0), label="door"))
    design = SimpleNamespace(elements=els, storeys=[SimpleNamespace(elevation=-dz)])
    register = SimpleNamespace(assets=assets, storeys=[SimpleNamespace(elevation=0.0)],
                               frame=SimpleNamespace(scale_source="synthetic-metres"))
    return design, register


def test_recovers_a_rotation_shift_and_storey_offset_despite_outliers():
    rng = np.random.default_rng(3)
    xyz, labels = _scene(rng)
    design, register = _inputs(xyz, labels, np.radians(37.0), np.array([5.0, -3.0]), 12.5, drop=(1, 4),
                               outliers=4, rng=rng)
    a = align(design, register, DesignParams())
    assert a.status == "trusted" and a.pairs == 10 and a.rms_m < 1e-6
    assert a.rotation_deg == pytest.approx(37.0, abs=1e-4)
    back = a.to_building(np.array([e.center for e in design.elements]))
    assert np.abs(back - xyz).max() < 1e-6


def test_a_register_in_sfm_units_or_too_few_pairs_is_untrusted():
    rng = np.random.default_rng(4)
    xyz, labels = _scene(rng)
    design, register = _inputs(xyz, labels, 0.3, np.zeros(2), 0.0)
    register.frame.scale_source = "sfm"
    a = align(design, register, DesignParams())
    assert a.status == "untrusted" and "arbitrary units" in a.reasons[0]
    design, register = _inputs(xyz[:3], labels[:3], 0.3, np.zeros(2), 0.0)
    assert align(design, register, DesignParams()).status == "untrusted"


def test_a_symmetric_layout_is_ambiguous():
    # four doors at the corners of a rectangle: turned half a turn it fits as well
    xyz = np.array([[0, 0, 1.0], [10, 0, 1.0], [10, 4, 1.0], [0, 4, 1.0]])
    design, register = _inputs(xyz, ["door"] * 4, 0.0, np.zeros(2), 0.0)
    a = align(design, register, DesignParams(align_min_pairs=2))
    assert a.status == "untrusted" and any("symmetric" in r for r in a.reasons)


def test_storey_shift_matches_elevations():
    assert storey_shift([100.0, 103.5], [0.0, 3.5]) == pytest.approx((-100.0, 0.0))
    assert storey_shift([], [0.0]) == (0.0, None)
