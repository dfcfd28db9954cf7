import csv
import io
import json

import fabricate
import pytest

from splatscan import inventory
from splatscan.errors import FormatError


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    root = tmp_path_factory.mktemp("inv")
    scan = fabricate.make_scan(root / "scan")
    doc = fabricate.make_result(scan, root / "out")
    return scan, root / "out", doc


def test_inventory_equals_codebook_with_sightings(result):
    scan, out, doc = result
    recs = inventory.read_inventory(out)
    assert [(r.object_id, r.label, r.confidence) for r in recs] == \
        [(o["id"], o["label"], o["confidence"]) for o in doc["objects"]]
    for r, o in zip(recs, doc["objects"], strict=False):
        assert r.center == tuple(o["center"]) and r.bbox_max == tuple(o["bbox_max"])
        assert {s.source for s in r.sightings} == {"mask", "render"}
        assert len({s.view for s in r.sightings}) == len(scan.view_names)


def test_thumbnails_crop_the_best_view(result, tmp_path):
    from PIL import Image

    scan, out, _ = result
    recs = inventory.read_inventory(out)
    thumbs = inventory.write_thumbnails(scan, tmp_path, recs, size=64)
    assert set(thumbs) == {1, 2, 3}
    door = Image.open(thumbs[1])
    best = recs[0].best_sighting()
    assert max(door.size) <= 64 and door.size[1] > door.size[0]  # the door box is tall
    assert best.bbox[3] > best.bbox[2]


def test_exports(result):
    scan, out, doc = result
    recs = inventory.read_inventory(out)
    rows = list(csv.DictReader(io.StringIO(inventory.to_csv(recs))))
    assert [int(r["asset_id"]) for r in rows] == [1, 2, 3]
    assert float(rows[0]["size_y"]) == pytest.approx(2.0)
    coco = inventory.to_coco(recs, scan.classes, {v: (96, 72) for v in scan.view_names})
    assert [c["name"] for c in coco["categories"]] == scan.classes
    dets = json.loads((out / "detections.json").read_text())
    assert len(coco["annotations"]) == sum(len(v) for v in dets.values())
    assert json.loads(json.dumps(inventory.to_json(recs)))[2]["label"] == "fire extinguisher"


def test_malformed_codebook_names_the_field(tmp_path):
    (tmp_path / "codebook.json").write_text(json.dumps({"format": "splatscan-codebook/1", "objects": [
        {"id": 1, "label": "door", "center": [0, 0], "bbox_min": [0, 0, 0], "bbox_max": [1, 1, 1]}]}))
    with pytest.raises(FormatError, match=r"objects\[0\]\.center"):
        inventory.read_inventory(tmp_path)
    (tmp_path / "codebook.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(FormatError, match="format"):
        inventory.read_inventory(tmp_path)
