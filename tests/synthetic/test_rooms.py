"""Room ground truth (gt/rooms.json, objects' storey/room/obox) and the multi-room presets."""

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

from splatscan.synthetic import PRESETS, build_scene, generate_scan
from splatscan.synthetic.rooms import ROOMS_FORMAT, object_ground_truth, polygon_area, union_polygon

NEW_OBJECT_KEYS = {"storey", "room", "obox"}

# Recorded from the generator before rooms and the new presets existed (same venv): the
# existing presets' scenes and scan files must stay bit-identical.
GOLDEN_SCENES = {
    ("corridor", "tiny", 0): "ecf8a3771a091b91f6a37ec83ec7bac97f7ce824c64d360d24008bfae284b77c",
    ("corridor", "small", 1): "04241a7109972d1ef81129c192eee700fde559e733a74a638bfb4772ef902e21",
    ("corridor", "medium", 2): "2c3c645726c42b25576fa769c3f3dc6b39b8aa3892fb38cae82356990fddb7d6",
    ("office", "tiny", 0): "6106935f387258d95cd95e4dd36ee8d838329d8815a7aa45d449d0044e6fe009",
    ("office", "small", 2): "8dd91c6ac71b6db122a3ab16408ace7d34e8b64291689b9c2ffde4f744c7b4ad",
    ("office", "medium", 1): "2c889b5abacafe6507caffe6c81c29a2cb03d514b5517ff929853d34e2cfe45f",
}
GOLDEN_SCANS = {  # conftest's corridor_scan (tiny, seed 3) and office_scan (tiny, seed 1)
    # the same on machines with and without AVX-512 (the sparse model is hashed rounded)
    "corridor": "9e4d7a484fc7d7858c8beeb1c891b5d3c197033524f24b13147890053d781090",
    "office": "512b58fe3f3898e22b17f9a71ba7983220afcceedcc9c54a6052956669d269f0",
}


def _q(a) -> bytes:
    """Bytes of ``a`` with floats rounded to 1e-6: the last bits of a float can move with the
    numeric libraries' builds (this file's digests changed once with a fresh environment while
    the scenes did not), a change to what the generator decides cannot hide below 1e-6."""
    a = np.asarray(a)
    if a.dtype.kind == "f":
        return (np.round(a.astype(np.float64), 6) + 0.0).tobytes()
    return np.ascontiguousarray(a).tobytes()


def scene_digest(scene) -> str:
    """sha256 of everything build_scene decides (geometry, objects, trajectory, cameras)."""
    h = hashlib.sha256()
    c = scene.caster
    for a in (c.prims, c.prim_obj, c.prim_mat, c.materials):
        h.update(_q(a))
    h.update(json.dumps([[o.id, o.label, o.parent, o.prims] for o in scene.objects]).encode())
    for f in scene.frames:
        h.update(f.name.encode())
        h.update(_q(f.position))
        h.update(_q(f.pano_from_world))
    for cam in scene.cameras:
        h.update(cam.name.encode())
        h.update(_q(np.asarray(cam.R, np.float64)))
        h.update(_q(np.asarray(cam.t, np.float64)))
    h.update(json.dumps([list(r) for r in scene.plan.rects]).encode())
    h.update(np.asarray(scene.plan.free).tobytes())
    h.update(repr(float(scene.plan.height)).encode())
    return h.hexdigest()


def scan_digest(root) -> str:
    """sha256 of a scan's files as they were before rooms existed: decoded images, masks,
    gaussians.ply, sparse/, gt/ (objects.json without the new keys, rooms.json left out)."""
    from PIL import Image

    root = Path(root)
    h = hashlib.sha256()
    for p in sorted(p for p in root.rglob("*") if p.is_file()):
        rel = p.relative_to(root).as_posix()
        if rel in ("synth_summary.json", "gt/rooms.json"):
            continue
        h.update(rel.encode())
        if rel.startswith("sparse/0/"):
            continue  # hashed once below, decoded and rounded
        if p.suffix == ".png":
            h.update(np.asarray(Image.open(p)).tobytes())
        elif rel == "gt/objects.json":
            doc = [{k: v for k, v in o.items() if k not in NEW_OBJECT_KEYS} for o in json.loads(p.read_text())]
            h.update(json.dumps(doc, sort_keys=True).encode())
        else:
            h.update(p.read_bytes())
    h.update(_sparse_text(root / "sparse" / "0").encode())
    return h.hexdigest()


def _sparse_text(model: Path) -> str:
    """The COLMAP model as text with every number rounded to 9 significant digits: the poses
    come from numpy, whose SIMD paths (AVX-512 or not) differ in the last bit between machines."""
    import tempfile

    import pycolmap

    with tempfile.TemporaryDirectory() as tmp:
        pycolmap.Reconstruction(str(model)).write_text(tmp)
        text = "".join(f"{f.name}\n{f.read_text()}" for f in sorted(Path(tmp).iterdir()))
    return re.sub(r"-?\d+\.\d+(?:[eE][-+]?\d+)?", lambda m: f"{float(m.group()):.9g}", text)


@pytest.fixture(scope="module")
def new_scans(tmp_path_factory):
    out = {}
    for preset in ("offices", "storeys"):
        root = tmp_path_factory.mktemp("rooms") / preset
        out[preset] = (root, generate_scan(root, preset, "tiny", seed=0, contact_sheet=False))
    return out


def _check_rooms_doc(root):
    from shapely.geometry import Point, Polygon

    doc = json.loads((root / "gt" / "rooms.json").read_text())
    assert doc["format"] == ROOMS_FORMAT
    storeys = doc["storeys"]
    assert [s["id"] for s in storeys] == [f"L{k}" for k in range(len(storeys))]
    assert [s["index"] for s in storeys] == list(range(len(storeys)))
    assert all(s["height"] > 2.0 for s in storeys)
    assert [s["elevation"] for s in storeys] == sorted(s["elevation"] for s in storeys)
    rooms = doc["rooms"]
    ids = [r["id"] for r in rooms]
    assert len(set(ids)) == len(ids) and all(isinstance(i, int) and i >= 1 for i in ids)
    polys = {}
    for r in rooms:
        assert r["storey"] in {s["id"] for s in storeys} and r["name"]
        poly = Polygon(r["polygon"])
        assert poly.is_valid and poly.area > 1.0
        assert r["polygon"][0] != r["polygon"][-1]  # not closed
        assert polygon_area(r["polygon"]) > 0  # counter-clockwise
        polys[r["id"]] = (r["storey"], poly)
    for a in polys:
        for b in polys:
            if a < b and polys[a][0] == polys[b][0]:
                assert polys[a][1].intersection(polys[b][1]).area < 1e-9, (a, b)
    objects = json.loads((root / "gt" / "objects.json").read_text())
    for o in objects:
        assert set(o) >= {"id", "label", "storey", "room", "obox"}
        assert o["room"] is None or o["room"] in polys
        box = o["obox"]
        length, width, height = box["size"]
        assert length >= width > 0 and height > 0 and 0 <= box["yaw_deg"] < 180
        if o["room"] is not None:
            st, poly = polys[o["room"]]
            assert st == o["storey"]
            assert poly.buffer(0.76).contains(Point(box["center"][:2]))
    return doc, objects


def test_existing_presets_are_bit_identical(corridor_scan, office_scan):
    for (preset, size, seed), digest in GOLDEN_SCENES.items():
        assert scene_digest(build_scene(preset, size, seed)) == digest, (preset, size, seed)
    for preset, (root, _) in (("corridor", corridor_scan), ("office", office_scan)):
        assert scan_digest(root) == GOLDEN_SCANS[preset], preset


def test_rooms_of_the_existing_presets(corridor_scan, office_scan):
    doc, objects = _check_rooms_doc(corridor_scan[0])
    assert [r["name"] for r in doc["rooms"]] == ["corridor"] and len(doc["storeys"]) == 1
    assert len(doc["rooms"][0]["polygon"]) in (6, 8)  # a U (8 corners, 6 when arms are flush) or a Z
    assert all(o["room"] == 1 and o["storey"] == "L0" for o in objects)
    scene = build_scene("corridor", "tiny", 3)
    from shapely.geometry import Polygon, box
    from shapely.ops import unary_union

    union = unary_union([box(*r) for r in scene.plan.rects])
    assert abs(union.area - Polygon(doc["rooms"][0]["polygon"]).area) < 1e-6

    doc, objects = _check_rooms_doc(office_scan[0])
    assert [r["name"] for r in doc["rooms"]] == ["open-plan A", "breakroom", "open-plan C"]
    scene = build_scene("office", "tiny", 1)
    by_id = {o["id"]: o for o in objects}
    rb = scene.plan.rects[1]
    fridge = [o for o in scene.objects if o.label in ("refrigerator", "sink", "oven", "microwave")]
    assert fridge and all(by_id[o.id]["room"] == 2 for o in fridge)  # the kitchen is in the breakroom
    desks = [o for o in scene.objects if o.label == "desk"]
    for o in desks:  # desks are in the open-plan rooms, on the side of the breakroom they stand
        cx = by_id[o.id]["obox"]["center"][0]
        assert by_id[o.id]["room"] == (1 if cx < rb[0] else 3)
    # nested objects get their own (smaller) box
    for o in objects:
        if "parent" in o:
            assert o["obox"]["size"][0] < by_id[o["parent"]]["obox"]["size"][0]


def test_obox_and_polygon_helpers():
    poly = union_polygon([(0, 0, 4, 2), (0, -3, 2, 0), (2.5, 2, 4, 5)])
    assert polygon_area(poly) == pytest.approx(8 + 6 + 4.5)
    assert poly == [[0.0, -3.0], [2.0, -3.0], [2.0, 0.0], [4.0, 0.0], [4.0, 5.0], [2.5, 5.0], [2.5, 2.0], [0.0, 2.0]]
    scene = build_scene("office", "tiny", 0)
    placed = object_ground_truth(scene.objects, scene.caster.prims, scene.storeys, scene.rooms)
    for o in scene.objects:
        p = scene.caster.prims[o.prims]
        ext = p[:, 4:7].max(axis=0) - p[:, 1:4].min(axis=0)
        b = placed[o.id]["obox"]
        assert b["yaw_deg"] == (0.0 if ext[0] >= ext[1] else 90.0)
        np.testing.assert_allclose(sorted(b["size"][:2]), sorted(ext[:2]), atol=1e-6)


@pytest.mark.parametrize("preset", ["offices", "storeys"])
def test_new_presets_visit_every_room(preset, new_scans):
    from splatscan.scene import ScanDir

    assert preset in PRESETS
    root, summary = new_scans[preset]
    doc, objects = _check_rooms_doc(root)
    scan = ScanDir(root)
    assert len(scan.view_names) == summary["views"] == 24 * 8
    assert set(scan.gt.objects) == {o["id"] for o in objects}
    scene = build_scene(preset, "tiny", 0)
    n_st = len(scene.storeys)
    if preset == "offices":
        assert n_st == 1 and 4 <= len(doc["rooms"]) <= 7
        assert doc["rooms"][0]["name"] == "corridor"
    else:
        assert n_st == 2
        per = [sum(r["storey"] == s for r in doc["rooms"]) for s in ("L0", "L1")]
        assert all(3 <= k <= 4 for k in per)
        l0, l1 = doc["storeys"]
        assert l1["elevation"] == pytest.approx(l0["elevation"] + l0["height"] + 0.3)
    centres = np.array([c.center for c in scan.cameras.values()])
    elev = {s["id"]: s for s in doc["storeys"]}
    for room in scene.rooms:
        s = elev[room.storey]
        inside = [room.contains(c[:2]) and s["elevation"] < c[2] < s["elevation"] + s["height"] for c in centres]
        assert any(inside), (preset, room.name)
    # the drone never leaves the free space, on any storey
    pos = np.array([f.position for f in scene.frames])
    assert scene.plan.is_free(pos, 0.2).all()
    for s in doc["storeys"]:
        on = (centres[:, 2] > s["elevation"]) & (centres[:, 2] < s["elevation"] + s["height"])
        assert on.any(), s["id"]
    # every room has objects; a few known ones are where the layout put them
    rooms_with = {o["room"] for o in objects}
    assert {r.id for r in scene.rooms if r.name != "stairwell"} <= rooms_with
    placed = object_ground_truth(scene.objects, scene.caster.prims, scene.storeys, scene.rooms)
    assert all(placed[o["id"]]["room"] == o["room"] for o in objects)
    if preset == "storeys":
        for o in objects:  # objects of L1 sit above L1's floor
            if o["storey"] == "L1":
                assert o["obox"]["center"][2] > elev["L1"]["elevation"]
        assert {o["storey"] for o in objects} == {"L0", "L1"}


def test_trajectory_follows_the_storey():
    from splatscan.synthetic.trajectory import make_trajectory

    wp2 = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 4.0]])
    a = make_trajectory(wp2, 30, np.random.default_rng(4))
    b = make_trajectory(np.c_[wp2, np.zeros(3)], 30, np.random.default_rng(4))
    for fa, fb in zip(a, b, strict=False):
        np.testing.assert_allclose(fa.position, fb.position, atol=1e-12)
    c = make_trajectory(np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 3.0]]), 20, np.random.default_rng(4))
    z = np.array([f.position[2] for f in c])
    assert z[0] < 1.8 and z.max() > 4.2
    assert np.linalg.norm(c[1].position - c[0].position) < 0.45  # the step is measured in 3D
