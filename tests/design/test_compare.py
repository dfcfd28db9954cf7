"""The comparison's order of steps and the assets that are not reported not_in_design."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from splatscan.design.compare import Placed, compare
from splatscan.design.params import DesignParams


def _el(gid, cls, xyz, size=(0.3, 0.1, 0.3)):
    e = SimpleNamespace(global_id=gid, ifc_class="IfcX", name=None, type_name=None, scan_class=cls, size=size,
                        box_source="geometry", storey=None, space=None, matched_by=None, rule="default")
    return Placed(e, np.asarray(xyz, float), 0.0)


def _asset(i, label, xyz, confidence=1.0, size=(0.3, 0.1, 0.3)):
    return SimpleNamespace(id=i, label=label, center=tuple(xyz), confidence=confidence, storey="L0", room=None,
                           obox=SimpleNamespace(center=tuple(xyz), size=size, yaw_deg=0.0))


def test_steps_and_asset_statuses():
    placed = [_el("inst", "lamp", (0, 0, 2.5)), _el("other", "fire alarm", (3, 0, 1.2)),
              _el("moved", "exit sign", (6, 0, 2.3)), _el("masked", "fire extinguisher", (9, 0, 0.6)),
              _el("gone", "fire extinguisher", (12, 0, 0.6)), _el("dark", "door", (20, 0, 1.0)),
              _el("stuff", "door", (25, 0, 1.0))]
    assets = [_asset(1, "lamp", (0.1, 0, 2.5)), _asset(2, "chair", (3.1, 0, 1.0)), _asset(3, "exit sign", (8, 0, 2.3)),
              _asset(4, "window", (15, 0, 1.5), size=(1.0, 0.1, 1.0)), _asset(5, "window", (15.2, 0, 1.5), 0.5),
              _asset(6, "television", (17, 0, 1.5), 0.1),
              _asset(7, "fire extinguisher", (30, 0, 0.6)), _asset(8, "fire extinguisher", (30.45, 0, 0.6), 0.9)]
    seen = {"gone": 3, "dark": 0, "stuff": 3}
    masks = {"masked": 2, "dark": 5}  # masks over a place no view saw unobstructed do not count
    spread = {"gone": 0.001, "stuff": 0.05}  # a flat wall where "gone" was designed; something at "stuff"
    seen["masked"] = 4
    views = lambda p, need=None: [f"v{k}" for k in range(seen[p.element.global_id])]  # noqa: E731
    els, extra = compare(placed, assets, DesignParams(), views, lambda p, v: masks.get(p.element.global_id, 0),
                         lambda p: spread.get(p.element.global_id))
    by = {e["global_id"]: e for e in els}
    assert {k: v["status"] for k, v in by.items()} == {"inst": "installed", "other": "other_type", "moved": "displaced",
                                                       "masked": "installed", "gone": "missing", "dark": "not_seen",
                                                       "stuff": "unverified"}
    assert by["moved"]["asset_id"] == 3 and by["moved"]["distance_m"] == 2.0
    assert "asset_id" not in by["masked"] and by["masked"]["mask_views"] == 2
    assert [(a["asset_id"], a["status"]) for a in extra] == [(4, "not_in_design"), (5, "duplicate"), (6, "unconfirmed"),
                                                             (7, "not_in_design"), (8, "not_in_design")]
    assert extra[1]["of"] == 4
