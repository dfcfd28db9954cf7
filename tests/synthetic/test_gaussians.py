"""Surface Gaussians sit on their object's primitives; floaters are denser near windows."""

import numpy as np

from splatscan.scene import ScanDir
from splatscan.synthetic import build_scene


def test_object_gaussians_lie_on_their_primitives(corridor_scan):
    root, _ = corridor_scan
    scan = ScanDir(root)
    scene = build_scene("corridor", "tiny", 3)
    g = scan.gaussians()
    obj = scan.gt.gaussian_objects()
    prims = scene.caster.prims
    surface = g.opacities > 0.5
    for o in scene.objects:
        pts = g.means[(obj == o.id) & surface]
        assert len(pts) > 0, o.label  # every object has Gaussians
        box = prims[o.prims]
        lo, hi = box[:, 1:4].min(axis=0) - 1e-4, box[:, 4:7].max(axis=0) + 1e-4
        assert ((pts >= lo) & (pts <= hi)).all(), o.label
    # structure Gaussians (walls, floor, ceiling) are inside the building and belong to no object
    walls = g.means[(obj == -1) & surface]
    assert len(walls) > len(g) * 0.3
    assert (walls[:, 2] > -1e-3).all() and (walls[:, 2] < scene.plan.height + 1e-3).all()


def test_floaters_denser_near_windows(corridor_scan):
    root, _ = corridor_scan
    scan = ScanDir(root)
    scene = build_scene("corridor", "tiny", 3)
    g = scan.gaussians()
    floaters = g.means[g.opacities < 0.5]
    prims = scene.caster.prims
    centres = np.array([prims[o.prims][:, 1:4].mean(axis=0) for o in scene.objects if o.label == "window"])
    assert len(centres)
    d = np.linalg.norm(floaters[:, None] - centres[None], axis=2).min(axis=1)
    near = (d < 1.0).mean()
    r = np.asarray(scene.plan.rects)
    free_area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in r)
    ball_share = len(centres) * np.pi * 1.0 ** 2 / free_area  # generous upper bound for uniform floaters
    assert near > ball_share
