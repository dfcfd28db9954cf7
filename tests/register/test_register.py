"""The register stage on a real (tiny) synthetic office: frame, storeys, rooms, boxes, evidence."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from splatscan.errors import InputError
from splatscan.register.geometry import gaussian_labels, oriented_box
from splatscan.register.ids import is_global_id
from splatscan.register.model import Room, Storey, read_register
from splatscan.register.params import RegisterParams
from splatscan.register.rooms import locate
from splatscan.register.run import run_register
from splatscan.scene import ScanDir
from splatscan.scene.transform import transform_camera, transform_gaussians


@pytest.fixture(scope="module")
def office(tmp_path_factory):
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.synthetic.generate import generate_scan

    root = tmp_path_factory.mktemp("register")
    scan, out = root / "scan", root / "out"
    generate_scan(scan, "office", "tiny", seed=0, contact_sheet=False)
    run_codebook(scan, out, CodebookParams())
    summary = run_register(scan, out)
    return scan, out, summary


def _copy_result(src, dst):
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("register", "labels.npy"))
    return dst


def test_the_office_has_its_three_rooms_in_an_upright_metric_frame(office):
    scan, out, summary = office
    reg = read_register(out)
    assert summary["rooms"] == 3 and len(reg.rooms) == 3 and len(reg.storeys) == 1
    assert reg.frame.scale_source == "synthetic-metres" and reg.frame.scale == 1.0
    assert np.dot(reg.frame.up_world, [0, 0, 1]) > 0.999
    assert abs(reg.storeys[0].elevation) < 0.03  # the synthetic floor is z = 0
    assert 2.5 < reg.storeys[0].height < 3.2
    assert [r.id for r in reg.rooms] == ["L0-R01", "L0-R02", "L0-R03"]
    assert all(15 < r.area_m2 < 60 for r in reg.rooms)
    assert len(reg.assets) == len(json.loads((out / "codebook.json").read_text())["objects"])
    placed = [a for a in reg.assets if a.room is not None]
    assert len(placed) >= 0.9 * len(reg.assets)
    for a in reg.assets:
        assert is_global_id(a.global_id)
        assert all(v >= 0 for v in a.obox.size) and 0 <= a.obox.yaw_deg < 180
        assert a.best_view is not None and (out / "register" / a.best_view.crop).is_file()
        assert a.sightings and a.best_view.view in {s.view for s in a.sightings}
        assert a.source_frame is None  # a synthetic scan has no 360° source
    assert len({a.global_id for a in reg.assets}) == len(reg.assets)
    assert (out / "register" / "floorplan.png").stat().st_size > 10_000


def test_labels_give_every_object_gaussian_its_object(office):
    scan, out, _ = office
    labels = np.load(out / "labels.npy")
    assert labels.shape == (len(ScanDir(scan).gaussians()),) and labels.dtype == np.int32
    with np.load(out / "object_gaussians.npz") as z:
        for k in z.files:
            assert (labels[z[k]] > 0).all()


def test_the_same_result_registers_to_the_same_ids(office, tmp_path):
    scan, out, _ = office
    again = _copy_result(out, tmp_path / "again")
    run_register(scan, again)
    a, b = read_register(out), read_register(again)
    assert [x.global_id for x in a.assets] == [x.global_id for x in b.assets]
    assert [r.polygon for r in a.rooms] == [r.polygon for r in b.rooms]


def _moved_scan(scan, dst, scale, R, t):
    shutil.copytree(scan, dst, ignore=shutil.ignore_patterns("gt", "depth"))
    s = ScanDir(dst)
    s.write_gaussians(transform_gaussians(s.gaussians(), scale, R, t))
    s.write_cameras([transform_camera(c, scale, R, t) for c in s.cameras.values()])
    return dst


def test_another_frame_and_scale_gives_the_same_building(office, tmp_path):
    """A fresh SfM run: tilted, turned, shifted and in other units; a reference distance
    gives metres back, and rooms and assets come out where they were."""
    scan, out, _ = office
    R = Rotation.from_euler("xyz", [25, -40, 70], degrees=True).as_matrix()
    t, scale = np.array([3.0, -7.0, 12.0]), 0.37
    moved = _moved_scan(scan, tmp_path / "moved", scale, R, t)
    result = _copy_result(out, tmp_path / "moved_out")
    a, b = np.array([0.0, 0.0, 0.0]), np.array([4.0, 3.0, 0.0])  # 5 m apart in the original
    ref = tuple((scale * R @ a + t).tolist()) + tuple((scale * R @ b + t).tolist()) + (5.0,)
    run_register(moved, result, RegisterParams(reference=ref))
    before, after = read_register(out), read_register(result)
    assert after.frame.scale_source == "reference" and after.frame.scale == pytest.approx(1 / scale, rel=1e-6)
    assert sorted(r.area_m2 for r in after.rooms) == pytest.approx(sorted(r.area_m2 for r in before.rooms), rel=0.04)
    c0 = np.array([x.obox.center for x in before.assets])
    c1 = np.array([x.obox.center for x in after.assets])
    assert np.abs(c1[:, 2] - c0[:, 2]).max() < 0.03  # heights above the floor
    d0 = np.linalg.norm(c0[:, None] - c0[None], axis=2)
    d1 = np.linalg.norm(c1[:, None] - c1[None], axis=2)
    assert np.median(np.abs(d1 - d0)) < 0.02
    area = {r.id: r.area_m2 for r in before.rooms}
    area1 = {r.id: r.area_m2 for r in after.rooms}
    same = [abs(area.get(x.room, 0) - area1.get(y.room, 0)) < 2.0
            for x, y in zip(before.assets, after.assets, strict=False)]
    assert np.mean(same) >= 0.9


def test_capture_height_sets_the_scale(office, tmp_path):
    scan, out, _ = office
    moved = _moved_scan(scan, tmp_path / "moved", 2.0, np.eye(3), np.zeros(3))
    result = _copy_result(out, tmp_path / "out")
    run_register(moved, result, RegisterParams(capture_height=1.5))  # the generator flies at ~1.5 m
    reg = read_register(result)
    assert reg.frame.scale_source == "capture-height" and reg.frame.scale == pytest.approx(0.5, rel=0.05)


def test_source_frames_of_a_360_capture(office, tmp_path):
    """Views of an ingested 360° video name their frame; the pixel looks at the asset."""
    from splatscan.capture.rig import Rig, dirs_from_equirect

    scan, out, _ = office
    copy = tmp_path / "scan"
    shutil.copytree(scan, copy, ignore=shutil.ignore_patterns("gt", "depth"))
    s = ScanDir(copy)
    frames = sorted({v.rpartition("_c")[0] for v in s.view_names})
    s.meta.extra["capture"] = {"kind": "video", "source": "flight.mp4", "fps": 3.0, "frames": frames,
                               "frame_times_s": [i / 3.0 for i in range(len(frames))], "panorama_size": [1024, 512]}
    s.meta.extra["rig"] = Rig.default(8, s.cameras[s.view_names[0]].width).to_json()
    s.save_meta()
    result = _copy_result(out, tmp_path / "out")
    run_register(copy, result)
    reg = read_register(result)
    for a in reg.assets[:8]:
        sf = a.source_frame
        assert sf is not None and sf.frame == a.best_view.view.rpartition("_c")[0]
        assert sf.index == frames.index(sf.frame) and sf.time_s == pytest.approx(sf.index / 3.0, abs=1e-4)
        cam = ScanDir(copy).cameras[f"{sf.frame}_c0"]
        rig = Rig.default(8, cam.width)
        pano_from_world = rig.views[0].cam_from_pano.T @ np.asarray(cam.R)
        want = reg.frame.to_world(np.asarray([a.obox.center]))[0] - cam.center
        got = pano_from_world.T @ dirs_from_equirect(np.asarray(sf.equirect_px), 1024, 512)
        cos = got @ want / np.linalg.norm(got) / np.linalg.norm(want)
        assert cos > 0.9999


def test_a_splat_without_a_floor_is_refused_with_the_reason(office, tmp_path):
    scan, out, _ = office
    copy = tmp_path / "scan"
    shutil.copytree(scan, copy, ignore=shutil.ignore_patterns("gt", "depth"))
    s = ScanDir(copy)
    g = s.gaussians()
    s.write_gaussians(g.subset(g.means[:, 2] > 0.2))
    result = _copy_result(out, tmp_path / "out")
    with pytest.raises(InputError, match="floor"):
        run_register(copy, result, RegisterParams())


def test_oriented_box_of_a_turned_box():
    rng = np.random.default_rng(0)
    local = rng.uniform([-1.0, -0.25, 0.0], [1.0, 0.25, 1.0], (4000, 3))
    a = np.radians(30)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    box = oriented_box(local @ rot.T + [5, 2, 0.3])
    assert box.yaw_deg == pytest.approx(30, abs=1.5)
    assert box.size == pytest.approx((2.0, 0.5, 0.96), abs=0.05)  # height trimmed 2 %
    assert box.center == pytest.approx((5, 2, 0.8), abs=0.03)
    corners = box.corners()
    assert corners.shape == (8, 3) and np.allclose(corners[:4, :2].mean(axis=0), [5, 2], atol=0.03)


def test_the_innermost_object_owns_a_shared_gaussian():
    labels = gaussian_labels({1: np.arange(0, 10), 2: np.arange(4, 6)}, 12)
    assert labels.tolist() == [1, 1, 1, 1, 2, 2, 1, 1, 1, 1, 0, 0]


def test_assets_outside_every_room_or_storey_are_unassigned():
    storeys = [Storey("L0", 0, 0.0, 2.8)]
    rooms = [Room("L0-R01", "L0", "L0-R01", ((0, 0), (4, 0), (4, 3), (0, 3)), 12.0, 2.8)]
    assert locate(np.array([1, 1, 1.0]), storeys, rooms) == ("L0", "L0-R01")
    assert locate(np.array([4.2, 1, 1.0]), storeys, rooms) == ("L0", "L0-R01")  # on the wall
    assert locate(np.array([9, 9, 1.0]), storeys, rooms) == ("L0", None)
    assert locate(np.array([1, 1, 7.0]), storeys, rooms) == (None, None)


@pytest.mark.parametrize("kwargs, match", [({"reference": (0, 0, 0, 0, 0, 0, 3)}, "same point"),
                                           ({"reference": (0, 0, 0, 1)}, "expected"),
                                           ({"capture_height": -1.0}, "capture_height"),
                                           ({"doorway_m": 0}, "doorway_m")])
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(InputError, match=match):
        RegisterParams(**kwargs).check()


def test_the_cli_names_a_missing_codebook(tmp_path, office):
    import subprocess
    import sys

    scan, _, _ = office
    import os

    # wide enough that rich does not wrap the message (a long tmp path would split "codebook.json")
    res = subprocess.run([sys.executable, "-m", "splatscan", "register", str(scan), str(tmp_path / "none")],
                         capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "500"})
    out = res.stdout + res.stderr
    assert res.returncode == 2 and "codebook.json" in out and "run the codebook" in out and "Traceback" not in out
