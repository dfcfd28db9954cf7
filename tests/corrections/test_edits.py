"""Edit records and request bodies: validation names the field, records round-trip."""

import json

import pytest

from splatscan.corrections import (
    AssetState,
    Edit,
    append_edit,
    edits_from_json,
    edits_to_json,
    parse_add,
    parse_merge,
    parse_patch,
    parse_revert,
    parse_split,
    read_edits,
)
from splatscan.errors import FormatError, InputError


def _edit(i: int = 1) -> Edit:
    s = AssetState(3, "door", (0.0, 0.0, 0.0), (1.0, 2.0, 3.0), (0.5, 1.0, 1.5), gaussians=(4, 9), mask_views=("v1",))
    return Edit(
        f"e-{i:012x}",
        "relabel",
        (3,),
        {"label": "window"},
        (s,),
        (AssetState(3, "window", s.bbox_min, s.bbox_max, s.center, gaussians=s.gaussians),),
        "ana",
        "2026-03-04T10:12:00Z",
        "was a window",
        "job-1",
    )


def test_patch_bodies():
    reqs = parse_patch(
        3,
        {"label": "door", "deleted": True, "attributes": {"tag": "A-1", "note": None}, "box": {"center": [1, 2, 3]}},
        classes=["door", "chair"],
    )
    assert [r.kind for r in reqs] == ["relabel", "box", "attributes", "delete"]
    assert reqs[1].payload == {"box": {"center": [1.0, 2.0, 3.0]}}
    assert reqs[2].payload["attributes"] == {"tag": "A-1", "note": None}
    assert parse_patch(3, {"deleted": False})[0].kind == "restore"


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({}, "body"),
        ({"colour": "red"}, "colour"),
        ({"label": ""}, "label"),
        ({"label": "sofa"}, "label"),
        ({"deleted": "yes"}, "deleted"),
        ({"box": {"bbox_min": [0, 0, 0]}}, "box"),
        ({"box": {"bbox_min": [1, 0, 0], "bbox_max": [0, 1, 1]}}, "box"),
        ({"box": {"center": [0, 0]}}, "box.center"),
        ({"attributes": {"a": [1]}}, "attributes.a"),
        ({"attributes": {}}, "attributes"),
    ],
)
def test_patch_errors_name_the_field(body, field):
    with pytest.raises(InputError) as exc:
        parse_patch(3, body, classes=["door"])
    assert str(exc.value).startswith(field)


def test_add_merge_split_revert_bodies():
    add = parse_add({"label": "door", "view": "f0001_c0", "box": [1, 2, 30, 40]})
    assert add.kind == "add" and add.payload["box"] == [1.0, 2.0, 30.0, 40.0]
    assert parse_merge({"asset_ids": [7, 3]}).asset_ids == (3, 7)
    assert parse_split(4, {"view": "a/b", "box": [0, 0, 5, 5]}).asset_ids == (4,)
    assert parse_revert({"edit": "e-1"}).payload == {"edit": "e-1"}
    import numpy as np

    from splatscan.scene.masks import encode_rle

    pix = np.zeros((6, 8), bool)
    pix[1:3, 2:5] = True
    assert parse_split(4, {"view": "v", "mask": encode_rle(pix)}).payload["mask"]["size"] == [6, 8]
    for body in (
        {"view": "v"},
        {"view": "v", "box": [0, 0, 1, 1], "mask": encode_rle(pix)},
        {"view": "v", "mask": encode_rle(np.zeros((6, 8), bool))},
        {"view": "v", "mask": {"size": [2]}},
    ):
        with pytest.raises(InputError):
            parse_split(4, body)
    for fn, body, field in [
        (parse_add, {"label": "door", "view": "v", "box": [0, 0, 0, 5]}, "box"),
        (parse_add, {"label": "door", "view": "../x", "box": [0, 0, 5, 5]}, "view"),
        (parse_add, {"label": "door", "box": [0, 0, 5, 5]}, "view"),
        (parse_merge, {"asset_ids": [3]}, "asset_ids"),
        (parse_merge, {"asset_ids": [3, 3]}, "asset_ids"),
        (parse_merge, {"asset_ids": [3, "4"]}, "asset_ids[1]"),
        (parse_revert, {"edit": 4}, "edit"),
    ]:
        with pytest.raises(InputError) as exc:
            fn(body)
        assert str(exc.value).startswith(field), (body, str(exc.value))


def test_records_round_trip_and_file_is_append_only(tmp_path):
    doc = json.loads(json.dumps(edits_to_json([_edit(1), _edit(2)])))
    assert edits_from_json(doc) == [_edit(1), _edit(2)]
    path = tmp_path / "edits.json"
    append_edit(path, _edit(1))
    append_edit(path, _edit(2))
    assert read_edits(path) == [_edit(1), _edit(2)]
    with pytest.raises(InputError):
        append_edit(path, _edit(2))


def test_a_broken_file_names_the_record(tmp_path):
    doc = edits_to_json([_edit(1)])
    doc["edits"][0]["kind"] = "paint"
    with pytest.raises(FormatError) as exc:
        edits_from_json(doc, tmp_path / "edits.json")
    assert exc.value.field == "edits[0].kind"
    doc = edits_to_json([_edit(1), _edit(1)])
    with pytest.raises(FormatError):
        edits_from_json(doc)


def test_schema_accepts_the_records():
    schemas = pytest.importorskip("splatscan.schemas")
    pytest.importorskip("jsonschema")
    assert not schemas.errors(edits_to_json([_edit(1)]), "edits")
