"""Per-view mask records and COCO RLE (docs/formats.md "masks/<view>.json")."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError, read_json


def encode_rle(mask: npt.NDArray[np.bool_]) -> dict[str, Any]:
    """COCO RLE of a boolean [H, W] mask, ``counts`` as a UTF-8 string."""
    from pycocotools import mask as mask_utils

    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(rle["size"][0]), int(rle["size"][1])], "counts": rle["counts"].decode("utf-8")}


def coco_rle(rle: dict[str, Any]) -> dict[str, Any]:
    """The RLE as pycocotools takes it (``counts`` as bytes)."""
    counts = rle["counts"]
    return {"size": list(rle["size"]), "counts": counts.encode("utf-8") if isinstance(counts, str) else counts}


def decode_rle(rle: dict[str, Any]) -> npt.NDArray[np.bool_]:
    """Boolean [H, W] mask from a COCO RLE dict (string or bytes counts)."""
    from pycocotools import mask as mask_utils

    return np.asarray(mask_utils.decode(coco_rle(rle)), dtype=bool)


def rle_area(rle: dict[str, Any]) -> int:
    from pycocotools import mask as mask_utils

    return int(mask_utils.area(coco_rle(rle)))


def rle_bbox(rle: dict[str, Any]) -> list[float]:
    """COCO [x, y, w, h] box of an RLE mask."""
    from pycocotools import mask as mask_utils

    return [float(v) for v in mask_utils.toBbox(coco_rle(rle))]


@dataclass
class MaskRecord:
    """One mask of one view. ``score`` is None in ground-truth instance files."""

    id: int
    label: str
    rle: dict[str, Any]
    score: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # other keys found in the file, kept on round trip

    @classmethod
    def from_mask(cls, id: int, label: str, mask: npt.NDArray[np.bool_], score: float | None = None) -> MaskRecord:
        return cls(int(id), label, encode_rle(mask), None if score is None else float(score))

    def decode(self) -> npt.NDArray[np.bool_]:  # [H, W]
        return decode_rle(self.rle)

    @property
    def area(self) -> int:
        return rle_area(self.rle)

    @property
    def bbox(self) -> list[float]:
        return rle_bbox(self.rle)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "label": self.label}
        if self.score is not None:
            out["score"] = self.score
        out["rle"] = self.rle
        out.update(self.extra)
        return out


@dataclass
class ViewMasks:
    """All masks of one view, as in masks/<view>.json."""

    view: str
    width: int
    height: int
    masks: list[MaskRecord] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {"view": self.view, "width": self.width, "height": self.height,
                "masks": [m.to_json() for m in self.masks]}

    def write(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_json()))
        tmp.replace(path)

    @classmethod
    def read(cls, path: str | Path, *, classes: list[str] | None = None, need_score: bool = True,
             expect_view: str | None = None, expect_size: tuple[int, int] | None = None,
             unique_ids: bool = True) -> ViewMasks:
        """Read and validate a mask file. ``expect_size`` is (width, height). ``unique_ids=False``
        accepts an id on several masks (relabelled files: two input masks of one object)."""
        path = Path(path)
        doc = read_json(path)
        if not isinstance(doc, dict):
            raise FormatError(path, "top level is not an object", expected='{"view", "width", "height", "masks"}')
        for key, typ in (("view", str), ("width", int), ("height", int), ("masks", list)):
            if key not in doc:
                raise FormatError(path, "missing", field=key)
            if not isinstance(doc[key], typ) or isinstance(doc[key], bool):
                raise FormatError(path, f"has type {type(doc[key]).__name__}", field=key, expected=typ.__name__)
        width, height = doc["width"], doc["height"]
        if width <= 0 or height <= 0:
            raise FormatError(path, f"size {width}x{height}", field="width/height", expected="positive")
        if expect_view is not None and doc["view"] != expect_view:
            raise FormatError(path, f"names view '{doc['view']}'", field="view", expected=f"'{expect_view}'")
        if expect_size is not None and (width, height) != tuple(expect_size):
            raise FormatError(path, f"size {width}x{height}", field="width/height",
                              expected=f"the camera's {expect_size[0]}x{expect_size[1]}")
        known = set(classes) if classes is not None else None
        masks: list[MaskRecord] = []
        seen: set[int] = set()
        for i, m in enumerate(doc["masks"]):
            where = f"masks[{i}]"
            if not isinstance(m, dict):
                raise FormatError(path, "is not an object", field=where)
            mid = m.get("id")
            if not isinstance(mid, int) or isinstance(mid, bool):
                raise FormatError(path, f"id is {mid!r}", field=f"{where}.id", expected="an integer")
            if unique_ids and mid in seen:
                raise FormatError(path, f"id {mid} appears twice", field=f"{where}.id",
                                  expected="ids unique within the view")
            seen.add(mid)
            label = m.get("label")
            if not isinstance(label, str):
                raise FormatError(path, f"label is {label!r}", field=f"{where}.label", expected="a string")
            if known is not None and label not in known:
                raise FormatError(path, f"unknown label '{label}'", field=f"{where}.label",
                                  expected=f"one of scan.json's classes {sorted(known)}")
            score = m.get("score")
            if need_score or score is not None:
                if not isinstance(score, (int, float)) or isinstance(score, bool) or not (0.0 <= score <= 1.0):
                    raise FormatError(path, f"score is {score!r}", field=f"{where}.score",
                                      expected="a number in [0, 1]")
                score = float(score)
            rle = m.get("rle")
            if not isinstance(rle, dict) or "size" not in rle or "counts" not in rle:
                raise FormatError(path, "missing or malformed", field=f"{where}.rle",
                                  expected='{"size": [H, W], "counts": str}')
            if list(rle["size"]) != [height, width]:
                raise FormatError(path, f"RLE size {rle['size']}", field=f"{where}.rle.size",
                                  expected=f"[{height}, {width}] (the view's [height, width])")
            if not isinstance(rle["counts"], str):
                raise FormatError(path, "counts is not a string", field=f"{where}.rle.counts",
                                  expected="COCO compressed RLE as a UTF-8 string")
            if not _rle_is_consistent(rle):
                raise FormatError(path, "RLE counts do not decode to the stated size", field=f"{where}.rle.counts",
                                  expected=f"runs summing to {height * width} pixels")
            extra = {k: v for k, v in m.items() if k not in ("id", "label", "score", "rle")}
            masks.append(MaskRecord(mid, label, {"size": [height, width], "counts": rle["counts"]}, score, extra))
        return cls(doc["view"], width, height, masks)


def _rle_is_consistent(rle: dict[str, Any]) -> bool:
    """True when the compressed counts' runs cover exactly H*W pixels."""
    counts = rle["counts"]
    total, i, n = 0, 0, len(counts)
    # LEB128-like decoding of COCO's compressed RLE (maskApi.c rleFrString)
    runs: list[int] = []
    try:
        while i < n:
            x, k, more = 0, 0, True
            while more:
                c = ord(counts[i]) - 48
                x |= (c & 0x1F) << (5 * k)
                more = bool(c & 0x20)
                i += 1
                k += 1
                if not more and (c & 0x10):
                    x |= -1 << (5 * k)
                if more and i >= n:
                    return False
            if len(runs) > 2:
                x += runs[-2]
            if x < 0:
                return False
            runs.append(x)
    except IndexError:
        return False
    total = sum(runs)
    return total == int(rle["size"][0]) * int(rle["size"][1])
