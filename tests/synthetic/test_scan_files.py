"""The generated scan is a complete docs/formats.md scan directory that loads back without loss."""

import json

import numpy as np
import pytest
from PIL import Image

from splatscan.scene import ScanDir
from splatscan.scene.gaussians import inria_property_names
from splatscan.synthetic import build_scene
from splatscan.synthetic.gaussians import GaussianConfig, sample_gaussians
from splatscan.synthetic.generate import instances_of, min_instance_pixels, render_view
from splatscan.synthetic.layouts import CORRIDOR_CLASSES, OFFICE_CLASSES


def test_scan_json_and_views(corridor_scan, office_scan):
    for (root, summary), classes in ((corridor_scan, CORRIDOR_CLASSES), (office_scan, OFFICE_CLASSES)):
        scan = ScanDir(root)
        assert scan.classes == classes
        assert len(classes) == (8 if classes is CORRIDOR_CLASSES else 29)
        assert len(scan.view_names) == summary["views"] == summary["frames"] * 8
        assert scan.view_names[:8] == [f"f0000_c{k}" for k in range(8)]
        for v in scan.view_names:
            assert scan.image_path(v) is not None and scan.has_masks(v)
            assert (root / "gt" / "instances" / f"{v}.json").is_file()
            assert (root / "gt" / "depth" / f"{v}.npy").is_file()
        assert (root / "contact_sheet.png").is_file()


def test_loads_back_without_loss(corridor_scan):
    root, _ = corridor_scan
    scan = ScanDir(root)
    scene = build_scene("corridor", "tiny", 3)
    cams = scan.cameras
    for cam in scene.cameras:
        c = cams[cam.name]
        assert (c.width, c.height) == (cam.width, cam.height)
        np.testing.assert_allclose([c.fx, c.fy, c.cx, c.cy], [cam.fx, cam.fy, cam.cx, cam.cy])
        np.testing.assert_allclose(c.R, cam.R, atol=1e-9)
        np.testing.assert_allclose(c.t, cam.t, atol=1e-9)
    spec = scene.size
    g, obj = sample_gaussians(scene, GaussianConfig(spacing=spec.gaussian_spacing,
                                                    floater_fraction=spec.floater_fraction),
                              np.random.default_rng([3, 5]))
    back = scan.gaussians()
    for a in ("means", "quats", "log_scales", "opacity_logits", "sh"):
        np.testing.assert_array_equal(getattr(back, a), getattr(g, a))
    np.testing.assert_array_equal(scan.gt.gaussian_objects(), obj)
    # ground-truth instances decode to exactly the ray-cast masks
    view = scan.gt.test_views[0]
    k = [c.name for c in scene.cameras].index(view)
    cam = scene.cameras[k]
    img, depth, obj_map = render_view(scene, cam, np.random.default_rng([3, 9, k]))
    insts = instances_of(scene, obj_map, min_instance_pixels(cam.width, cam.height))
    gt = scan.gt.instances(view)
    assert [m.id for m in gt.masks] == [i.id for i in insts]
    for m, i in zip(gt.masks, insts, strict=False):
        np.testing.assert_array_equal(m.decode(), i.mask)
    np.testing.assert_array_equal(scan.gt.depth(view), depth)
    np.testing.assert_array_equal(np.asarray(Image.open(scan.image_path(view))), img)  # PNG is lossless


def test_gt_files_are_consistent(office_scan):
    root, summary = office_scan
    scan = ScanDir(root)
    gt = scan.gt
    objects = gt.objects
    assert len(objects) == summary["objects"]
    tv = gt.test_views
    assert len(tv) % 8 == 0 and len(tv) >= 8
    assert set(gt.boxes) == set(tv)
    for v in tv:
        inst = {m.id: m for m in gt.instances(v).masks}
        assert [b["object"] for b in gt.boxes[v]] == list(inst)
        for b in gt.boxes[v]:
            assert b["label"] == objects[b["object"]] == inst[b["object"]].label
            np.testing.assert_allclose(b["bbox"], inst[b["object"]].bbox)
        noisy = {m.rle["counts"] for m in scan.read_masks(v).masks}
        for m in gt.association(v).masks:  # the detector's own masks, relabelled with true ids
            assert m.id in objects and m.rle["counts"] in noisy
    g_obj = gt.gaussian_objects()
    assert g_obj.dtype == np.int32 and len(g_obj) == summary["gaussians"]
    assert set(np.unique(g_obj).tolist()) <= set(objects) | {-1}
    g = scan.gaussians()
    floaters = g.opacities < 0.5
    assert (g_obj[floaters] == -1).all() and floaters.sum() == summary["floaters"] > 0
    assert np.median(g.opacities[~floaters]) > 0.85
    # surface Gaussians are flat discs
    s = np.sort(g.scales[~floaters], axis=1)
    assert np.median(s[:, 0] / s[:, 2]) < 0.2


def test_ply_has_exactly_the_inria_properties(corridor_scan):
    from plyfile import PlyData

    root, summary = corridor_scan
    ply = PlyData.read(str(root / "gaussians.ply"))
    assert [e.name for e in ply.elements] == ["vertex"]
    v = ply["vertex"]
    assert [p.name for p in v.properties] == inria_property_names(3)
    assert all(v.data.dtype[p.name] == np.dtype("<f4") for p in v.properties)
    assert v.count == summary["gaussians"]


def test_colmap_model_opens_in_pycolmap(office_scan):
    import pycolmap

    root, summary = office_scan
    rec = pycolmap.Reconstruction(str(root / "sparse" / "0"))
    assert rec.num_images() == summary["views"]
    assert len(rec.cameras) == 1
    cam = next(iter(rec.cameras.values()))
    assert cam.model.name == "PINHOLE" and cam.width == cam.height == summary["image_size"]
    assert rec.num_points3D() > 1000
    names = sorted(im.name for im in rec.images.values())
    assert names[0] == "f0000_c0.png"


def test_objects_have_nesting_and_touching(office_scan, corridor_scan):
    for root, _ in (office_scan, corridor_scan):
        doc = json.loads((root / "gt" / "objects.json").read_text())
        labels = {o["id"]: o["label"] for o in doc}
        for o in doc:
            if "parent" in o:
                assert (o["label"], labels[o["parent"]]) == ("window", "door")
    for preset in ("corridor", "office"):
        for seed in (1, 2):
            nested = [o for o in build_scene(preset, "medium", seed).objects if o.parent is not None]
            assert nested, (preset, seed)
    scene = build_scene("office", "medium", 1)
    prims = scene.caster.prims
    lab = scene.object_labels
    desks = [o for o in scene.objects if o.label == "desk"]
    kbs = [o for o in scene.objects if o.label == "computer keyboard"]
    assert desks and kbs
    # every keyboard rests on (touches) a desk top
    for kb in kbs:
        k = prims[kb.prims[0]]
        touching = False
        for d in desks:
            top = prims[d.prims[0]]
            if abs(k[3] - top[6]) < 1e-9 and k[1] >= top[1] - 1e-9 and k[4] <= top[4] + 1e-9:
                touching = True
        assert touching, lab[kb.id]


@pytest.mark.parametrize("preset", ["corridor", "office"])
def test_seeds_change_the_layout(preset):
    a, b = build_scene(preset, "small", 0), build_scene(preset, "small", 1)
    assert a.plan.rects != b.plan.rects or len(a.objects) != len(b.objects)
    assert not np.array_equal(a.caster.prims[:20], b.caster.prims[:20])
    pa = np.array([f.position for f in a.frames])
    pb = np.array([f.position for f in b.frames])
    assert np.abs(pa - pb).max() > 0.5
    again = build_scene(preset, "small", 0)
    np.testing.assert_array_equal(again.caster.prims, a.caster.prims)


def test_trajectory(corridor_scan):
    scene = build_scene("corridor", "medium", 2)
    pos = np.array([f.position for f in scene.frames])
    steps = np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1)
    assert 0.25 < steps.mean() < 0.35
    assert 1.3 < pos[:, 2].mean() < 1.7 and pos[:, 2].std() > 0.005
    assert scene.plan.is_free(pos).all()
    # a second pass: late frames come back close to early ones
    first, last = pos[: len(pos) // 3], pos[-len(pos) // 4:]
    d = np.linalg.norm(last[:, None, :2] - first[None, :, :2], axis=2).min(axis=1)
    assert np.median(d) < 0.6
    for f in scene.frames[:5]:
        np.testing.assert_allclose(f.pano_from_world @ f.pano_from_world.T, np.eye(3), atol=1e-9)
