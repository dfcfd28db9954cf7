"""Ground truth by ray casting, checked against an independent brute-force numpy caster."""

import numpy as np

from splatscan.scene import ScanDir
from splatscan.synthetic import build_scene


def brute_force(prims: np.ndarray, origin: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest t and primitive of each ray over all primitives (slab test / quadratic)."""
    best = np.full(len(dirs), np.inf)
    arg = np.full(len(dirs), -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        for p, row in enumerate(prims):
            lo, hi = row[1:4], row[4:7]
            if row[0] == 0:
                t1 = (lo - origin) / dirs
                t2 = (hi - origin) / dirs
                tn = np.nanmax(np.minimum(t1, t2), axis=1)
                tf = np.nanmin(np.maximum(t1, t2), axis=1)
                t = np.where((tn <= tf) & (tn > 1e-6), tn, np.inf)
            else:
                c = 0.5 * (lo[:2] + hi[:2])
                r = 0.5 * (hi[0] - lo[0])
                f = origin[:2] - c
                a = (dirs[:, :2] ** 2).sum(1)
                b = 2 * (dirs[:, :2] @ f)
                cc = f @ f - r * r
                disc = b * b - 4 * a * cc
                ts = []
                for sgn in (-1, 1):
                    tt = (-b + sgn * np.sqrt(np.maximum(disc, 0))) / (2 * a)
                    z = origin[2] + tt * dirs[:, 2]
                    ts.append(np.where((disc >= 0) & (tt > 1e-6) & (z >= lo[2]) & (z <= hi[2]), tt, np.inf))
                for zc in (lo[2], hi[2]):
                    tt = (zc - origin[2]) / dirs[:, 2]
                    xy = origin[:2] + tt[:, None] * dirs[:, :2] - c
                    ts.append(np.where((tt > 1e-6) & ((xy ** 2).sum(1) <= r * r), tt, np.inf))
                t = np.min(ts, axis=0)
            closer = t < best
            best[closer] = t[closer]
            arg[closer] = p
    return best, arg


def test_gt_depth_matches_brute_force(corridor_scan):
    root, _ = corridor_scan
    scan = ScanDir(root)
    scene = build_scene("corridor", "tiny", 3)
    rng = np.random.default_rng(0)
    for view in scan.gt.test_views[::3]:
        cam = scan.cameras[view]
        depth = scan.gt.depth(view)
        origin, dirs = cam.pixel_rays()
        pix = rng.integers(0, cam.width * cam.height, 400)
        d = dirs.reshape(-1, 3)[pix]
        t, prim = brute_force(scene.caster.prims, origin, d)
        z = t * (d @ np.asarray(cam.R)[2])
        np.testing.assert_allclose(depth.reshape(-1)[pix], z, rtol=1e-5, atol=1e-5)
        obj = np.where(prim >= 0, scene.caster.prim_obj[np.maximum(prim, 0)], -1)
        hit = scene.cast_rays(origin, d)
        agree = (hit["object_id"] == obj).mean()
        assert agree > 0.995  # ties on shared faces may go either way


def test_cast_rays_api_and_misses():
    scene = build_scene("office", "tiny", 0)
    m = 64
    rng = np.random.default_rng(1)
    d = rng.normal(size=(m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    out = scene.cast_rays(np.tile(scene.frames[0].position, (m, 1)), d)
    assert out["rgb"].dtype == np.float32 and out["rgb"].shape == (m, 3)
    assert out["rgb"].min() >= 0 and out["rgb"].max() <= 1
    assert out["t"].shape == (m,) and np.isfinite(out["t"]).all()  # a closed room: every ray hits
    assert out["object_id"].dtype.kind == "i"
    far = scene.cast_rays(np.array([1e4, 1e4, 1.0]), d)  # outside the building
    assert np.isinf(far["t"]).all() and (far["object_id"] == -1).all()


def test_depth_is_view_space_z(corridor_scan):
    root, _ = corridor_scan
    scan = ScanDir(root)
    view = scan.view_names[5]
    cam = scan.cameras[view]
    depth = scan.gt.depth(view)
    assert depth.dtype == np.float32 and depth.shape == (cam.height, cam.width)
    assert np.isfinite(depth).all() and depth.min() > 0
    # back-project the centre pixel and re-project: it lands on itself at the same depth
    j, i = cam.height // 2, cam.width // 2
    o, d = cam.pixel_rays()
    ray = d[j, i]
    p = o + ray * depth[j, i] / (ray @ np.asarray(cam.R)[2])
    uv, z = cam.project(p[None])
    np.testing.assert_allclose(uv[0], [i + 0.5, j + 0.5], atol=1e-6)
    np.testing.assert_allclose(z[0], depth[j, i], rtol=1e-6)
