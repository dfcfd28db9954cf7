"""The thing an undetected designed object leaves in the splat, told from what a displacement
leaves behind: its colours against the same-class asset that would be taken for it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from splatscan.design.compare import Placed, compare
from splatscan.design.likeness import SH_C0, Likeness
from splatscan.design.params import DesignParams
from splatscan.scene.gaussians import GaussianScene


def _body(center, size, rgb, n=400, seed=0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = np.asarray(center) + (rng.random((n, 3)) - 0.5) * np.asarray(size)
    return pts, np.tile(rgb, (n, 1)) + rng.normal(0, 0.02, (n, 3))


def _likeness(tmp_path, bodies, asset_rows):
    pts = np.vstack([b[0] for b in bodies])
    rgb = np.vstack([b[1] for b in bodies])
    sh = ((rgb - 0.5) / SH_C0)[:, None, :]
    n = len(pts)
    g = GaussianScene(means=pts, quats=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), log_scales=np.full((n, 3), -4.0),
                      opacity_logits=np.full(n, 4.0), sh=sh)
    scan = SimpleNamespace(gaussians=lambda: g)
    frame = SimpleNamespace(to_building=lambda x: np.asarray(x, float))
    np.savez(tmp_path / "object_gaussians.npz", **{str(k): np.asarray(v, np.int64) for k, v in asset_rows.items()})
    return scan, frame


def _el(xyz, size=(0.2, 0.2, 0.55)):
    e = SimpleNamespace(global_id="fe", ifc_class="IfcX", name=None, type_name=None, scan_class="fire extinguisher",
                        size=size, box_source="geometry", storey=None, space=None, matched_by=None, rule="default")
    return Placed(e, np.asarray(xyz, float), 0.0)


def _asset(i, xyz, size=(0.2, 0.2, 0.55)):
    return SimpleNamespace(id=i, label="fire extinguisher", center=tuple(xyz), confidence=1.0, storey="L0", room=None,
                           obox=SimpleNamespace(center=tuple(xyz), size=size, yaw_deg=0.0))


def test_an_undetected_twin_at_the_designed_place_keeps_the_asset_beside_it_out_of_the_design(tmp_path):
    red, grey = (0.8, 0.1, 0.1), (0.5, 0.5, 0.5)
    designed, found = (0.0, 0.0, 0.6), (2.0, 0.0, 0.6)
    asset = _asset(1, found)
    rows = {1: np.arange(400, 800)}
    views = lambda p, need=None: ["v0", "v1", "v2"]  # noqa: E731
    results = {}
    for name, at_place in (("twin", red), ("other thing", grey), ("bare", None)):
        bodies = ([_body(designed, (0.16, 0.16, 0.5), at_place, seed=1)] if at_place else
                  [_body(designed, (0.16, 0.0, 0.5), grey, seed=1)])  # a flat wall patch
        bodies.append(_body(found, (0.16, 0.16, 0.5), red, seed=2))
        scan, frame = _likeness(tmp_path, bodies, rows)
        lk = Likeness(scan, frame, tmp_path, [asset])
        results[name] = lk.share(_el(designed), asset)
        els, extra = compare([_el(designed)], [asset], DesignParams(), views, lambda p, v: 0, lambda p: 0.05,
                             lk.alike)
        results[name + " status"] = (els[0]["status"], [a["status"] for a in extra])
    assert results["twin"] > 0.7 and results["other thing"] < 0.2 and results["bare"] is None
    assert results["twin status"] == ("unverified", ["not_in_design"])
    assert results["other thing status"] == ("displaced", [])
    assert results["bare status"] == ("displaced", [])
