import json

import numpy as np
import pytest

from splatscan.errors import FormatError, InputError
from splatscan.scene import ScanDir, ViewMasks, encode_rle
from splatscan.scene.scandir import validate_classes, validate_view_name

from .helpers import masks_for, square_mask, tiny_scan


def test_masks_round_trip(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    vm = masks_for("f0000_c0")
    scan.write_masks(vm)
    back = scan.read_masks("f0000_c0")
    assert back.to_json() == vm.to_json()
    np.testing.assert_array_equal(back.masks[0].decode(), square_mask())
    assert back.masks[0].area == 64 and back.masks[0].bbox == [4.0, 4.0, 8.0, 8.0]
    # overlapping masks survive
    assert (back.masks[0].decode() & back.masks[1].decode()).sum() == 9


def test_view_order_and_default_order(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    assert scan.view_names == ["f0000_c0", "f0001_c0", "f0002_c0"]
    scan.meta.view_order = ["f0002_c0", "f0000_c0"]
    scan.save_meta()
    assert ScanDir(tmp_path / "s").view_names == ["f0002_c0", "f0000_c0", "f0001_c0"]


def test_view_order_naming_a_missing_image(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    scan.meta.view_order = ["f0000_c0", "f0009_c0"]
    scan.save_meta()
    with pytest.raises(FormatError, match="not in the COLMAP model.*f0009_c0"):
        _ = ScanDir(tmp_path / "s").cameras


def test_masks_for_a_view_missing_from_the_model(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    masks_for("f0007_c0").write(tmp_path / "s" / "masks" / "f0007_c0.json")
    with pytest.raises(FormatError, match="f0007_c0.*not in the COLMAP model"):
        scan.validate(gaussians=False)


def test_rle_of_wrong_size(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    doc = masks_for("f0000_c0").to_json()
    doc["masks"][0]["rle"] = encode_rle(np.zeros((10, 10), bool))
    path = scan.mask_path("f0000_c0")
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=r"f0000_c0.json: field 'masks\[0\].rle.size'.*\[24, 32\]"):
        scan.read_masks("f0000_c0")


def test_rle_counts_that_do_not_cover_the_image(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    doc = masks_for("f0000_c0").to_json()
    doc["masks"][0]["rle"]["counts"] = doc["masks"][0]["rle"]["counts"][:-2]
    path = scan.mask_path("f0000_c0")
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="do not decode to the stated size"):
        scan.read_masks("f0000_c0")


def test_unknown_label(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    masks_for("f0000_c0", label="sofa").write(scan.mask_path("f0000_c0"))
    with pytest.raises(FormatError, match="unknown label 'sofa'"):
        scan.read_masks("f0000_c0")
    with pytest.raises(InputError, match="sofa"):
        scan.write_masks(masks_for("f0000_c0", label="sofa"))


@pytest.mark.parametrize("field,value,match", [
    ("score", 1.5, "score"), ("id", "a", "id"), ("label", None, "label")])
def test_bad_mask_fields(tmp_path, field, value, match):
    scan = tiny_scan(tmp_path / "s")
    doc = masks_for("f0000_c0").to_json()
    doc["masks"][1][field] = value
    scan.mask_path("f0000_c0").parent.mkdir(parents=True)
    scan.mask_path("f0000_c0").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=match):
        scan.read_masks("f0000_c0")


def test_bad_scan_json(tmp_path):
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "scan.json").write_text('{"format": "splatscan-scan/1", "name": "x", "classes": []}')
    with pytest.raises(FormatError, match="classes"):
        ScanDir(tmp_path / "s")
    (tmp_path / "s" / "scan.json").write_text('{"format": "other/2"}')
    with pytest.raises(FormatError, match="format"):
        ScanDir(tmp_path / "s")
    (tmp_path / "s" / "scan.json").write_text('{not json')
    with pytest.raises(FormatError, match="not valid JSON"):
        ScanDir(tmp_path / "s")


def test_depth_files(tmp_path):
    scan = tiny_scan(tmp_path / "s")
    assert scan.read_depth("f0000_c0") is None
    scan.write_depth("f0000_c0", np.full((24, 32), 2.0))
    assert scan.read_depth("f0000_c0").dtype == np.float32
    np.save(scan.depth_path("f0001_c0"), np.zeros((3, 3), np.float32))
    with pytest.raises(FormatError, match=r"float32 \[24, 32\]"):
        scan.read_depth("f0001_c0")


@pytest.mark.parametrize("classes", [[], ["a", "a"], ["a", ""], ["x" * 65], "door", [" a"]])
def test_class_list_refusals(classes):
    with pytest.raises(InputError):
        validate_classes(classes)


def test_class_list_accepts_unicode_and_multiword():
    assert validate_classes(["fire extinguisher", "Feuerlöscher"]) == ["fire extinguisher", "Feuerlöscher"]


@pytest.mark.parametrize("name", ["../etc/passwd", "/abs", "a//b", "a/../b", "a b", ""])
def test_view_name_traversal_refused(name):
    with pytest.raises(InputError):
        validate_view_name(name)


def test_create_refuses_existing(tmp_path):
    tiny_scan(tmp_path / "s")
    with pytest.raises(InputError, match="already holds a scan"):
        ScanDir.create(tmp_path / "s", "again", ["door"])


def test_validate_counts(tmp_path):
    from tests.scene.test_gaussians import random_scene

    scan = tiny_scan(tmp_path / "s")
    scan.write_masks(masks_for("f0000_c0"))
    scan.write_gaussians(random_scene(20))
    report = scan.validate()
    assert report == {"views": 3, "masks": 2, "mask_files": 1, "depth_files": 0, "gaussians": 20}


def test_view_masks_write_is_atomic_json(tmp_path):
    vm = ViewMasks("v", 4, 4, [])
    vm.write(tmp_path / "v.json")
    assert json.loads((tmp_path / "v.json").read_text()) == {"view": "v", "width": 4, "height": 4, "masks": []}


def test_image_rgb_reads_the_views_image_or_gives_none(tmp_path):
    from PIL import Image

    scan = tiny_scan(tmp_path / "s")
    scan.images_dir.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((24, 32), 200, np.uint8), "L").save(scan.images_dir / "f0000_c0.png")
    rgb = scan.image_rgb("f0000_c0")
    assert rgb.shape == (24, 32, 3) and rgb.dtype == np.uint8 and int(rgb[0, 0, 1]) == 200
    assert scan.image_rgb("f0001_c0") is None
