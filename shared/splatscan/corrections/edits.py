"""Inspectors' corrections as audited records: the ``splatscan-edits/1`` format.

An :class:`Edit` is one correction of a job's inventory (relabel, delete, restore, box, attributes,
merge, split, add, revert), with the states of the assets it touched before and after it, who made
it, when and on which job. :class:`EditRequest` is what a request body asks for, validated; the
``parse_*`` functions read the REST API's bodies and raise :class:`~splatscan.errors.InputError`
naming the field. docs/corrections.md describes the kinds, docs/formats.md the file."""

from __future__ import annotations

import json
import math
import secrets
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from splatscan.errors import FormatError, InputError, read_format_json

EDITS_FORMAT = "splatscan-edits/1"
EDIT_KINDS = ("relabel", "delete", "restore", "box", "attributes", "merge", "split", "add", "revert")
PATCH_KEYS = ("label", "box", "attributes", "deleted")

Vec3 = tuple[float, float, float]
AttrValue = str | int | float | bool
Payload = dict[str, Any]


def vec3(value: object, where: str) -> Vec3:
    """``[x, y, z]`` of finite numbers, or an InputError naming ``where``."""
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(float(v)) for v in value)
    ):
        raise InputError(f"{where}: expected [x, y, z] (three finite numbers), got {value!r}")
    return (float(value[0]), float(value[1]), float(value[2]))


def pixel_box(value: object, where: str) -> tuple[float, float, float, float]:
    """A COCO box ``[x, y, w, h]`` in pixels with w, h > 0, or an InputError naming ``where``."""
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 4
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(float(v)) for v in value)
    ):
        raise InputError(f"{where}: expected [x, y, w, h] (four numbers, pixels), got {value!r}")
    x, y, w, h = (float(v) for v in value)
    if w <= 0 or h <= 0:
        raise InputError(f"{where}: width and height must be > 0, got [{x}, {y}, {w}, {h}]")
    return (x, y, w, h)


def asset_id(value: object, where: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise InputError(f"{where}: expected an asset id (an integer >= 1), got {value!r}")
    return value


def label_of(value: object, where: str, classes: Sequence[str] | None) -> str:
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"{where}: expected a non-empty class name, got {value!r}")
    if classes is not None and value not in classes:
        raise InputError(f"{where}: '{value}' is not one of the scan's classes {list(classes)}")
    return value


def view_of(value: object, where: str) -> str:
    from splatscan.scene.scandir import validate_view_name

    if not isinstance(value, str):
        raise InputError(f"{where}: expected a view name (a string), got {value!r}")
    return validate_view_name(value, where=where)


def attributes_of(value: object, where: str) -> dict[str, AttrValue | None]:
    """A string → string/number/bool map; ``None`` values remove a key."""
    if not isinstance(value, Mapping) or not value:
        raise InputError(f'{where}: expected a non-empty object {{"tag": "A-12", "note": null, ...}}, got {value!r}')
    out: dict[str, AttrValue | None] = {}
    for k, v in value.items():
        if not isinstance(k, str) or not k.strip() or len(k) > 64:
            raise InputError(f"{where}: attribute names are non-empty strings of at most 64 characters, got {k!r}")
        if v is not None and not isinstance(v, (str, int, float, bool)):
            raise InputError(f"{where}.{k}: expected a string, a number, true/false or null, got {v!r}")
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(f"{where}.{k}: expected a finite number, got {v!r}")
        if isinstance(v, str) and len(v) > 4096:
            raise InputError(f"{where}.{k}: at most 4096 characters")
        out[k] = v
    return out


def box_of(value: object, where: str) -> Payload:
    """``{"bbox_min", "bbox_max"}`` and/or ``"center"``; min <= max on every axis."""
    if not isinstance(value, Mapping):
        raise InputError(f'{where}: expected {{"bbox_min": [x, y, z], "bbox_max": [x, y, z], "center": [x, y, z]}}')
    unknown = sorted(set(value) - {"bbox_min", "bbox_max", "center"})
    if unknown:
        raise InputError(f"{where}.{unknown[0]}: unknown field (a box has bbox_min, bbox_max, center)")
    if ("bbox_min" in value) != ("bbox_max" in value):
        raise InputError(f"{where}: give both bbox_min and bbox_max (or only center, to move the box)")
    out: Payload = {}
    if "bbox_min" in value:
        lo, hi = vec3(value["bbox_min"], f"{where}.bbox_min"), vec3(value["bbox_max"], f"{where}.bbox_max")
        if any(a > b for a, b in zip(lo, hi, strict=True)):
            raise InputError(f"{where}: bbox_min {list(lo)} exceeds bbox_max {list(hi)} on an axis")
        out["bbox_min"], out["bbox_max"] = list(lo), list(hi)
    if "center" in value:
        out["center"] = list(vec3(value["center"], f"{where}.center"))
    if not out:
        raise InputError(f"{where}: empty box (give bbox_min and bbox_max, or center)")
    return out


@dataclass(frozen=True)
class EditRequest:
    """What one request asks for, validated: the kind, the asset ids it names, its payload."""

    kind: str
    asset_ids: tuple[int, ...]
    payload: Payload


def expect_object(body: object, keys: Sequence[str], where: str = "body") -> Mapping[str, Any]:
    if not isinstance(body, Mapping):
        raise InputError(f"{where}: expected a JSON object with {', '.join(keys)}")
    unknown = sorted(set(body) - set(keys))
    if unknown:
        raise InputError(f"{unknown[0]}: unknown field (expected {', '.join(keys)})")
    missing = [k for k in keys if k not in body]
    if missing and where != "patch":
        raise InputError(f"{missing[0]}: missing")
    return body


def parse_patch(asset: int, body: object, *, classes: Sequence[str] | None = None) -> list[EditRequest]:
    """A PATCH body (``label``, ``deleted``, ``box``, ``attributes``, any of them) as requests,
    in the order label, box, attributes, deleted."""
    aid = asset_id(asset, "asset_id")
    doc = expect_object(body, PATCH_KEYS, "patch")
    if not doc:
        raise InputError(f"body: empty; give one of {', '.join(PATCH_KEYS)}")
    out: list[EditRequest] = []
    if "label" in doc:
        out.append(EditRequest("relabel", (aid,), {"label": label_of(doc["label"], "label", classes)}))
    if "box" in doc:
        out.append(EditRequest("box", (aid,), {"box": box_of(doc["box"], "box")}))
    if "attributes" in doc:
        out.append(EditRequest("attributes", (aid,), {"attributes": attributes_of(doc["attributes"], "attributes")}))
    if "deleted" in doc:
        if not isinstance(doc["deleted"], bool):
            raise InputError(f"deleted: expected true or false, got {doc['deleted']!r}")
        out.append(EditRequest("delete" if doc["deleted"] else "restore", (aid,), {"deleted": doc["deleted"]}))
    return out


def parse_add(body: object, *, classes: Sequence[str] | None = None) -> EditRequest:
    """``{"label", "view", "box": [x, y, w, h]}``: an asset the codebook missed; the object may
    be outlined by ``"mask"`` (a COCO RLE of the view's size) instead of, or besides, the box
    (the box is then the mask's)."""
    if isinstance(body, Mapping) and "mask" in body:
        doc = expect_object(body, ("label", "view", "mask", "box"), "patch")
        for key in ("label", "view"):
            if key not in doc:
                raise InputError(f"{key}: missing")
        from splatscan.scene.masks import rle_bbox

        mask = mask_of(doc["mask"], "mask")
        box = list(pixel_box(doc["box"], "box")) if "box" in doc else [float(v) for v in rle_bbox(mask)]
        region: Payload = {"box": box, "mask": mask}
    else:
        doc = expect_object(body, ("label", "view", "box"))
        region = {"box": list(pixel_box(doc["box"], "box"))}
    return EditRequest(
        "add",
        (),
        {"label": label_of(doc["label"], "label", classes), "view": view_of(doc["view"], "view"), **region},
    )


def parse_merge(body: object) -> EditRequest:
    """``{"asset_ids": [...]}``: two or more distinct assets joined into the smallest id."""
    doc = expect_object(body, ("asset_ids",))
    ids = doc["asset_ids"]
    if not isinstance(ids, list):
        raise InputError(f"asset_ids: expected a list of asset ids, got {ids!r}")
    parsed = [asset_id(v, f"asset_ids[{i}]") for i, v in enumerate(ids)]
    if len(set(parsed)) != len(parsed) or len(parsed) < 2:
        raise InputError(f"asset_ids: expected two or more distinct asset ids, got {ids!r}")
    ordered = tuple(sorted(parsed))
    return EditRequest("merge", ordered, {"asset_ids": list(ordered)})


def mask_of(value: object, where: str) -> dict[str, Any]:
    """A COCO compressed RLE ``{"size": [H, W], "counts": str}`` that decodes, or an InputError."""
    from splatscan.scene.masks import decode_rle

    if (
        not isinstance(value, Mapping)
        or not isinstance(value.get("counts"), str)
        or not isinstance(value.get("size"), list)
        or len(value["size"]) != 2
    ):
        raise InputError(f'{where}: expected a COCO compressed RLE {{"size": [H, W], "counts": "..."}}')
    rle = {"size": [int(v) for v in value["size"]], "counts": value["counts"]}
    try:
        pixels = decode_rle(rle)
    except Exception as exc:  # pycocotools raises plain errors on a malformed RLE
        raise InputError(f"{where}: the RLE does not decode ({exc})") from exc
    if not pixels.any():
        raise InputError(f"{where}: the mask is empty")
    return rle


def parse_split(asset: int, body: object) -> EditRequest:
    """``{"view", "box": [x, y, w, h]}`` (or ``"mask"``: a COCO RLE of the view's size instead of
    the box): the part of the asset under it in that view becomes an asset of its own."""
    aid = asset_id(asset, "asset_id")
    if not isinstance(body, Mapping) or "view" not in body or ("box" in body) == ("mask" in body):
        raise InputError('body: expected {"view", "box": [x, y, w, h]} or {"view", "mask": {"size", "counts"}}')
    unknown = sorted(set(body) - {"view", "box", "mask"})
    if unknown:
        raise InputError(f"{unknown[0]}: unknown field (expected view, and box or mask)")
    region: Payload = (
        {"box": list(pixel_box(body["box"], "box"))} if "box" in body else {"mask": mask_of(body["mask"], "mask")}
    )
    return EditRequest("split", (aid,), {"view": view_of(body["view"], "view"), **region})


def parse_revert(body: object) -> EditRequest:
    """``{"edit": "<edit id>"}``: a new edit undoing that one."""
    doc = expect_object(body, ("edit",))
    if not isinstance(doc["edit"], str) or not doc["edit"]:
        raise InputError(f"edit: expected an edit id (a string), got {doc['edit']!r}")
    return EditRequest("revert", (), {"edit": doc["edit"]})


@dataclass(frozen=True)
class AssetState:
    """One asset as an edit saw it (``before``) or left it (``after``). ``gaussians``: its rows in
    gaussians.ply, ascending; ``mask_views``: the views whose relabelled mask is its own."""

    id: int
    label: str
    bbox_min: Vec3
    bbox_max: Vec3
    center: Vec3
    deleted: bool = False
    attributes: dict[str, AttrValue] = field(default_factory=dict)
    gaussians: tuple[int, ...] = ()
    mask_views: tuple[str, ...] = ()

    @property
    def size(self) -> Vec3:
        lo, hi = self.bbox_min, self.bbox_max
        return (hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2])

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "label": self.label,
            "deleted": self.deleted,
            "bbox_min": list(self.bbox_min),
            "bbox_max": list(self.bbox_max),
            "center": list(self.center),
            "attributes": dict(self.attributes),
            "gaussians": list(self.gaussians),
            "mask_views": list(self.mask_views),
        }

    @classmethod
    def from_json(cls, doc: object, where: str) -> AssetState:
        if not isinstance(doc, Mapping):
            raise InputError(f"{where}: expected an asset state object")
        rows = doc.get("gaussians", [])
        if not isinstance(rows, list) or not all(
            isinstance(r, int) and not isinstance(r, bool) and r >= 0 for r in rows
        ):
            raise InputError(f"{where}.gaussians: expected a list of Gaussian rows (integers >= 0)")
        views = doc.get("mask_views", [])
        if not isinstance(views, list) or not all(isinstance(v, str) for v in views):
            raise InputError(f"{where}.mask_views: expected a list of view names")
        attrs = attributes_of(doc["attributes"], f"{where}.attributes") if doc.get("attributes") else {}
        if not isinstance(doc.get("deleted", False), bool):
            raise InputError(f"{where}.deleted: expected true or false")
        return cls(
            asset_id(doc.get("id"), f"{where}.id"),
            label_of(doc.get("label"), f"{where}.label", None),
            vec3(doc.get("bbox_min"), f"{where}.bbox_min"),
            vec3(doc.get("bbox_max"), f"{where}.bbox_max"),
            vec3(doc.get("center"), f"{where}.center"),
            bool(doc.get("deleted", False)),
            {k: v for k, v in attrs.items() if v is not None},
            tuple(sorted(set(rows))),
            tuple(views),
        )


@dataclass(frozen=True)
class Edit:
    """One audited correction: ``kind`` of :data:`EDIT_KINDS` on ``asset_ids`` (for ``merge``
    every merged id, the smallest kept; for ``add`` and ``split`` the new id comes last in
    ``after``), the request's ``payload``, the asset states ``before`` and ``after`` it, who made
    it, when (ISO 8601 UTC), why, and the ``job`` (result) it was made on."""

    id: str
    kind: str
    asset_ids: tuple[int, ...]
    payload: Payload
    before: tuple[AssetState, ...]
    after: tuple[AssetState, ...]
    author: str
    created_at: str
    comment: str | None = None
    job: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "kind": self.kind,
            "asset_ids": list(self.asset_ids),
            "payload": self.payload,
            "before": [s.to_json() for s in self.before],
            "after": [s.to_json() for s in self.after],
            "author": self.author,
            "created_at": self.created_at,
            "comment": self.comment,
            "job": self.job,
        }

    @classmethod
    def from_json(cls, doc: object, where: str = "edit") -> Edit:
        """An edit record, validated; InputError naming the field (``edits[3].kind: ...``)."""
        if not isinstance(doc, Mapping):
            raise InputError(f"{where}: expected an edit object")
        for key in ("id", "kind", "author", "created_at"):
            if not isinstance(doc.get(key), str) or not doc[key]:
                raise InputError(f"{where}.{key}: expected a non-empty string, got {doc.get(key)!r}")
        if doc["kind"] not in EDIT_KINDS:
            raise InputError(f"{where}.kind: '{doc['kind']}' is not one of {', '.join(EDIT_KINDS)}")
        for key in ("comment", "job"):
            if doc.get(key) is not None and not isinstance(doc[key], str):
                raise InputError(f"{where}.{key}: expected a string or null")
        ids, payload = doc.get("asset_ids", []), doc.get("payload", {})
        if not isinstance(ids, list):
            raise InputError(f"{where}.asset_ids: expected a list of asset ids")
        if not isinstance(payload, dict):
            raise InputError(f"{where}.payload: expected an object")
        states = {}
        for key in ("before", "after"):
            raw = doc.get(key, [])
            if not isinstance(raw, list):
                raise InputError(f"{where}.{key}: expected a list of asset states")
            states[key] = tuple(AssetState.from_json(s, f"{where}.{key}[{i}]") for i, s in enumerate(raw))
        return cls(
            doc["id"],
            doc["kind"],
            tuple(asset_id(v, f"{where}.asset_ids[{i}]") for i, v in enumerate(ids)),
            payload,
            states["before"],
            states["after"],
            doc["author"],
            doc["created_at"],
            doc.get("comment"),
            doc.get("job"),
        )


def new_edit_id() -> str:
    return "e-" + secrets.token_hex(6)


def utc_now(now: datetime | None = None) -> str:
    """ISO 8601 UTC with a ``Z``, to the second."""
    return (now or datetime.now(UTC)).astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def edits_to_json(edits: Sequence[Edit]) -> dict[str, Any]:
    return {"format": EDITS_FORMAT, "edits": [e.to_json() for e in edits]}


def edits_from_json(doc: object, path: str | Path = "edits.json") -> list[Edit]:
    """The edits of a ``splatscan-edits/1`` document; FormatError naming the file and the field."""
    if not isinstance(doc, Mapping) or doc.get("format") != EDITS_FORMAT:
        raise FormatError(path, "not a splatscan-edits/1 document", field="format", expected=f"'{EDITS_FORMAT}'")
    raw = doc.get("edits")
    if not isinstance(raw, list):
        raise FormatError(path, "missing or not a list", field="edits", expected="a list of edit records")
    out: list[Edit] = []
    seen: set[str] = set()
    for i, e in enumerate(raw):
        try:
            edit = Edit.from_json(e, f"edits[{i}]")
        except InputError as exc:
            field_name, _, problem = str(exc).partition(": ")
            raise FormatError(
                path,
                problem or str(exc),
                field=field_name,
                hint="the edit file is written by `splatscan edit`; fix or remove that record",
            ) from exc
        if edit.id in seen:
            raise FormatError(
                path, f"edit id '{edit.id}' appears twice", field=f"edits[{i}].id", expected="unique edit ids"
            )
        seen.add(edit.id)
        out.append(edit)
    return out


def read_edits(path: str | Path) -> list[Edit]:
    """RESULT/edits.json; no file is no edits."""
    path = Path(path)
    if not path.is_file():
        return []
    return edits_from_json(read_format_json(path, EDITS_FORMAT), path)


def write_edits(path: str | Path, edits: Sequence[Edit]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(edits_to_json(edits), separators=(",", ":")) + "\n")  # rows make it long: compact
    tmp.replace(path)


def append_edit(path: str | Path, edit: Edit) -> list[Edit]:
    """Adds ``edit`` at the end of the file (the file is append-only: earlier records are never
    changed) and returns every edit."""
    edits = read_edits(path)
    if any(e.id == edit.id for e in edits):
        raise InputError(f"edit id '{edit.id}' is already in {path}")
    edits.append(edit)
    write_edits(path, edits)
    return edits
