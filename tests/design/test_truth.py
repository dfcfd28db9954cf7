"""``splatscan synth --design``: the as-designed model with planted deviations, and its score."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from splatscan.cli import _load_commands
from splatscan.cli.app import app
from splatscan.design.evaluate import score
from splatscan.design.mapping import default_rules
from splatscan.design.reader import read_design
from splatscan.design.truth import parse_design_spec
from splatscan.errors import InputError


def test_parse_design_spec():
    assert parse_design_spec("missing=2, extra=1") == {"missing": 2, "displaced": 0, "other": 0, "extra": 1,
                                                       "unseen": 0}
    for bad in ("missing", "gone=1", "missing=two", "missing=-1"):
        with pytest.raises(InputError, match="--design"):
            parse_design_spec(bad)


@pytest.fixture(scope="module")
def designed_scan(tmp_path_factory):
    _load_commands()
    out = tmp_path_factory.mktemp("truth") / "scan"
    res = CliRunner().invoke(app, ["synth", "--preset", "corridor", "--size", "tiny", "--seed", "3", "--out", str(out),
                                   "--no-contact-sheet", "--design", "missing=1,displaced=1,other=1,extra=1"])
    assert res.exit_code == 0, res.output
    assert "design model gt/design.ifc" in res.output
    return out


def test_the_design_model_is_the_true_objects_with_the_planted_deviations(designed_scan):
    gt = designed_scan / "gt"
    truth = json.loads((gt / "design_deviations.json").read_text())
    objects = {o["id"]: o for o in json.loads((gt / "objects.json").read_text())}
    classes = json.loads((designed_scan / "scan.json").read_text())["classes"]
    model = read_design(gt / "design.ifc", default_rules(), classes, max_bytes=10**8)
    from splatscan import schemas

    assert schemas.validate_file(gt / "design_deviations.json")["format"] == "splatscan-design-deviations/1"
    assert truth["planted"]["displaced"] == 1 and truth["planted"]["other"] == 1 and truth["planted"]["extra"] == 1
    read = {e.global_id: e for e in model.elements}
    assert set(read) == {e["global_id"] for e in truth["elements"]}  # every element maps back to a class
    m = np.asarray(truth["design_from_world"])
    left_out = {o["object_id"] for o in truth["extra_objects"]}
    assert len(truth["elements"]) == len(objects) - len(left_out) + truth["planted"]["missing"]
    for e in truth["elements"]:
        el = read[e["global_id"]]
        assert el.scan_class == e["class"] and el.box_source == "geometry"
        if e["object_id"] is not None and e["status"] in ("installed", "not_seen", "other_type"):
            true_center = np.asarray(objects[e["object_id"]]["obox"]["center"])
            assert np.allclose(el.center, m[:3, :3] @ true_center + m[:3, 3], atol=1e-3)
        if e["status"] == "other_type":
            assert e["class"] != e["true_class"] == objects[e["object_id"]]["label"]
        if e["status"] == "displaced":
            assert 1.2 <= e["offset_m"] <= 2.5


def test_score_per_status():
    truth = {"elements": [{"global_id": "a", "status": "installed"}, {"global_id": "b", "status": "missing"},
                          {"global_id": "c", "status": "not_seen", "planted": True},
                          {"global_id": "d", "status": "displaced"}],
             "extra_objects": [{"object_id": 7}, {"object_id": 8}]}
    check = {"alignment": {"status": "trusted", "rms_m": 0.01},
             "elements": [{"global_id": "a", "status": "installed"}, {"global_id": "b", "status": "missing"},
                          {"global_id": "c", "status": "missing"}, {"global_id": "d", "status": "displaced"}],
             "assets": [{"asset_id": 3, "status": "not_in_design"}, {"asset_id": 4, "status": "not_in_design"}]}
    s = score(check, truth, [[7, 3, 0.8], [1, 4, 0.9]])  # (gt object, asset, IoU)
    assert s["per_status"]["missing"]["precision"] == 0.5 and s["per_status"]["missing"]["recall"] == 1.0
    assert s["per_status"]["not_in_design"]["precision"] == 0.5 and s["per_status"]["not_in_design"]["recall"] == 0.5
    assert s["not_seen_reported_missing"] == 1 and s["planted_not_seen_reported_missing"] == 1
    assert s["precision"] == pytest.approx(3 / 5) and s["recall"] == pytest.approx(3 / 4)


def test_planted_places_are_ones_a_designer_could_draw():
    from splatscan.design.truth import _Planter, _similar_size

    def obj(i, label, center, size, yaw=0.0):
        return {"id": i, "label": label, "room": 1,
                "obox": {"center": list(center), "size": list(size), "yaw_deg": yaw}}

    desk = obj(1, "desk", (0, 0, 0.37), (1.4, 0.7, 0.74))
    table = obj(2, "table", (3, 0, 0.37), (1.2, 0.8, 0.74))
    mug = obj(3, "mug", (0.3, 0.1, 0.79), (0.1, 0.1, 0.1))
    rooms = {"rooms": [{"id": 1, "polygon": [[-5, -5], [5, -5], [5, 5], [-5, 5]]}]}
    planter = _Planter(None, [desk, table, mug], rooms, np.random.default_rng(0))
    # a desk's designed box may not overlap the table, and may touch nothing within 0.1 m
    assert not planter.box_clear(desk["obox"], np.array([2.2, 0, 0.37]), but=desk)
    assert planter.box_clear(desk["obox"], np.array([-2.0, 0, 0.37]), but=desk)
    # the mug stands on the desk (top 0.74 = its bottom): a displaced mug goes onto furniture too
    assert planter.resting_on(mug) is desk and planter.resting_on(desk) is None
    assert planter.support_at(np.array([3.1, 0.2, 0.79]), mug) is table
    assert planter.support_at(np.array([1.5, 0.2, 0.79]), mug) is None  # between the two: mid-air
    for _ in range(5):
        p = planter.displaced_place(mug)
        assert p is None or planter.support_at(p, mug) is not None
    # an other_type's class is about as long as the object: a desk is no keyboard
    assert _similar_size(desk, 1.2) and not _similar_size(mug, 1.4) and not _similar_size(desk, 0.0)
