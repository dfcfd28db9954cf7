"""The asset inventory of a result directory: codebook objects as asset records with the
views that see them, thumbnails, and CSV / JSON / COCO exports.

Reads the result directory of docs/formats.md (codebook.json, masks/, detections.json)."""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.errors import FormatError, read_format_json
from splatscan.scene.masks import ViewMasks

CODEBOOK_FORMAT = "splatscan-codebook/1"


@dataclass(frozen=True)
class Sighting:
    """One view that sees an asset: a COCO box [x, y, w, h] in pixels."""
    view: str
    bbox: tuple[float, float, float, float]
    score: float | None
    source: str  # "mask" (an input mask relabelled to the object) or "render" (detections.json)


def score_aggregate(n_masks: int, confidence: float) -> float:
    """The paper's object score c_O = ln(n_masks) x the mean mask score (0 for one mask or none)."""
    return round(math.log(n_masks) * confidence, 6) if n_masks > 1 else 0.0


@dataclass(frozen=True)
class AssetRecord:
    """One asset. ``confidence``: the mean detector score of the masks that make it, in [0, 1]
    (how sure the detector was, on average, each time it saw the asset); ``n_masks``: how many
    masks that is; ``score_aggregate``: the paper's object score c_O = ln(n_masks) x confidence."""

    object_id: int
    label: str
    confidence: float
    label_scores: dict[str, float]
    n_masks: int
    n_gaussians: int
    center: tuple[float, float, float]
    bbox_min: tuple[float, float, float]
    bbox_max: tuple[float, float, float]
    sightings: tuple[Sighting, ...] = field(default=())

    @property
    def score_aggregate(self) -> float:
        """The paper's c_O = ln(n_masks) x the mean mask score (>= 0; 0 for an asset of one mask;
        not a probability): what the codebook's object filter compares with tau_object."""
        return score_aggregate(self.n_masks, self.confidence)

    def best_sighting(self) -> Sighting | None:
        """The largest box among the masks' sightings (else the rendered ones)."""
        pool = [s for s in self.sightings if s.source == "mask"] or list(self.sightings)
        return max(pool, key=lambda s: s.bbox[2] * s.bbox[3], default=None)


def _vec3(obj: dict, key: str, path: Path, i: int) -> tuple[float, float, float]:
    v = obj.get(key)
    if not isinstance(v, list) or len(v) != 3 or not all(isinstance(x, (int, float)) for x in v):
        raise FormatError(path, f"{v!r}", field=f"objects[{i}].{key}", expected="[x, y, z]")
    return (float(v[0]), float(v[1]), float(v[2]))


def _number(obj: dict, key: str, path: Path, where: str, default: float, integer: bool = False):
    """``obj[key]`` as a float (an int with ``integer``), ``default`` when absent; a value of
    another type is refused naming the field."""
    v = obj.get(key, default)
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok:
        raise FormatError(path, f"{v!r}", field=f"{where}.{key}", expected="an integer" if integer else "a number")
    return int(v) if integer else float(v)


def _label_scores(o: dict, path: Path, i: int) -> dict[str, float]:
    raw = o.get("label_scores") or {}
    if not isinstance(raw, dict):
        raise FormatError(path, f"{raw!r}", field=f"objects[{i}].label_scores", expected='{"<label>": score}')
    return {str(k): _number(raw, k, path, f"objects[{i}].label_scores", 0.0) for k in raw}


def read_codebook(result_dir: str | Path) -> dict:
    """codebook.json, validated for the fields the inventory uses."""
    path = Path(result_dir) / "codebook.json"
    doc = read_format_json(path, CODEBOOK_FORMAT, missing_hint="run the codebook stage first")
    if not isinstance(doc.get("objects"), list):
        raise FormatError(path, "missing or not a list", field="objects")
    return doc


def corrections_of(result_dir: str | Path) -> dict[str, int] | None:
    """A corrected result's counts (codebook.json ``corrections``: ``n_edits``, ``assets_corrected``,
    ``conflicts``), or None for a result no inspector corrected (docs/corrections.md)."""
    doc = read_codebook(result_dir)
    block = doc.get("corrections")
    if not isinstance(block, dict):
        return None
    conflicts = block.get("conflicts")
    return {"n_edits": int(block.get("n_edits") or 0), "assets_corrected": int(block.get("assets_corrected") or 0),
            "conflicts": len(conflicts) if isinstance(conflicts, list) else 0}


def _sightings(result_dir: Path) -> dict[int, list[Sighting]]:
    out: dict[int, list[Sighting]] = {}
    masks_dir = result_dir / "masks"
    for p in sorted(masks_dir.rglob("*.json")) if masks_dir.is_dir() else []:
        vm = ViewMasks.read(p, unique_ids=False)
        for m in vm.masks:
            x, y, w, h = m.bbox  # a mask's COCO box: always four numbers
            out.setdefault(m.id, []).append(Sighting(vm.view, (x, y, w, h), m.score, "mask"))
    det_path = result_dir / "detections.json"
    if det_path.is_file():
        try:
            dets = json.loads(det_path.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise FormatError(det_path, f"not valid JSON ({exc})") from exc
        if not isinstance(dets, dict):
            raise FormatError(det_path, "not an object", expected='{"<view>": [{"label", "bbox", "score", "object"}]}')
        for view, items in dets.items():
            if not isinstance(items, list):
                raise FormatError(det_path, f"{items!r}", field=view, expected="a list of detections")
            for i, d in enumerate(items):
                bbox, obj = (d.get("bbox"), d.get("object")) if isinstance(d, dict) else (None, None)
                if not isinstance(bbox, list) or len(bbox) != 4 or not isinstance(obj, int) \
                        or not all(isinstance(v, (int, float)) for v in bbox) \
                        or not isinstance(d.get("score"), (int, float, type(None))):
                    raise FormatError(det_path, f"entry {d!r}", field=f"{view}[{i}]",
                                      expected='{"bbox": [x, y, w, h], "object": int, "score": number, ...}')
                x, y, w, h = (float(v) for v in bbox)
                out.setdefault(obj, []).append(Sighting(view, (x, y, w, h), d.get("score"), "render"))
    return out


def read_inventory(result_dir: str | Path) -> list[AssetRecord]:
    """Every codebook object as an asset record, in codebook order."""
    result_dir = Path(result_dir)
    doc = read_codebook(result_dir)
    path = result_dir / "codebook.json"
    sightings = _sightings(result_dir)
    records = []
    for i, o in enumerate(doc["objects"]):
        if not isinstance(o, dict) or not isinstance(o.get("id"), int) or not isinstance(o.get("label"), str):
            raise FormatError(path, f"entry {i} lacks an integer id or a string label", field=f"objects[{i}]")
        where = f"objects[{i}]"
        n_masks = int(_number(o, "n_masks", path, where, 0, integer=True))
        seen = tuple(sightings.get(o["id"], ()))
        records.append(AssetRecord(
            object_id=o["id"], label=o["label"], confidence=_confidence(o, path, where, n_masks, seen),
            label_scores=_label_scores(o, path, i),
            n_masks=n_masks,
            n_gaussians=_number(o, "n_gaussians", path, where, 0, integer=True),
            center=_vec3(o, "center", path, i), bbox_min=_vec3(o, "bbox_min", path, i),
            bbox_max=_vec3(o, "bbox_max", path, i), sightings=seen))
    return records


def _confidence(o: dict, path: Path, where: str, n_masks: int, sightings: tuple[Sighting, ...]) -> float:
    """The object's confidence in [0, 1]. A codebook.json with ``score_aggregate`` holds it as
    ``confidence``; an older one holds only ``confidence``, which there is the paper's
    c_O = ln(n_masks) x the mean mask score: the mean is c_O / ln(n_masks), and for an object of
    one mask (c_O = 0) the score of its mask as masks/ records it (0 when there is none)."""
    value = float(_number(o, "confidence", path, where, 0.0))
    if "score_aggregate" in o:
        _number(o, "score_aggregate", path, where, 0.0)  # type-checked; derived from confidence and n_masks
        if not 0.0 <= value <= 1.0:
            raise FormatError(path, f"{value!r}", field=f"{where}.confidence", expected="a number in [0, 1]")
        return value
    if n_masks > 1:
        return min(max(value / math.log(n_masks), 0.0), 1.0)
    scores = [s.score for s in sightings if s.source == "mask" and s.score is not None]
    return min(max(float(max(scores)), 0.0), 1.0) if scores else 0.0


# -- thumbnails --------------------------------------------------------------------------------

def crop_thumbnail(image: np.ndarray, bbox, size: int = 160, margin: float = 0.15) -> np.ndarray:
    """A square-ish crop of ``image`` (uint8 [H, W, 3]) around ``bbox`` [x, y, w, h], resized so
    its longer side is ``size``."""
    from PIL import Image

    h_img, w_img = image.shape[:2]
    x, y, w, h = bbox
    pad = margin * max(w, h)
    x0, y0 = int(max(0, np.floor(x - pad))), int(max(0, np.floor(y - pad)))
    x1, y1 = int(min(w_img, np.ceil(x + w + pad))), int(min(h_img, np.ceil(y + h + pad)))
    crop = Image.fromarray(image[y0:max(y1, y0 + 1), x0:max(x1, x0 + 1)])
    scale = size / max(crop.size)  # small objects are enlarged too, so every thumbnail is legible
    crop = crop.resize((max(1, round(crop.width * scale)), max(1, round(crop.height * scale))),
                       Image.Resampling.LANCZOS)
    return np.asarray(crop)


def write_thumbnails(scan, result_dir: str | Path, assets: list[AssetRecord], size: int = 160) -> dict[int, Path]:
    """thumbnails/<object id>.jpg in ``result_dir`` from each asset's best sighting; assets whose
    view has no image get none. ``scan`` is a ``splatscan.scene.ScanDir``."""
    from PIL import Image

    out_dir = Path(result_dir) / "thumbnails"
    out: dict[int, Path] = {}
    cache: dict[str, np.ndarray | None] = {}
    for a in assets:
        s = a.best_sighting()
        if s is None:
            continue
        if s.view not in cache:
            p = scan.image_path(s.view)
            cache[s.view] = np.asarray(Image.open(p).convert("RGB")) if p else None
        img = cache[s.view]
        if img is None:
            continue
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"{a.object_id}.jpg"
        Image.fromarray(crop_thumbnail(img, s.bbox, size)).save(path, quality=88)
        out[a.object_id] = path
    return out


# -- exports -------------------------------------------------------------------------------------

CSV_COLUMNS = ["asset_id", "label", "confidence", "score_aggregate", "x", "y", "z", "size_x", "size_y", "size_z",
               "min_x", "min_y", "min_z", "max_x", "max_y", "max_z", "n_views", "n_gaussians"]


def mm(value: float) -> float:
    """A length in metres as a person reads it: to the millimetre (0.403, not 0.40296999999999994)."""
    return round(float(value), 3)


def asset_row(a: AssetRecord) -> dict:
    """The CSV row: centre X, Y, Z and box size in metres, to the millimetre (the layout FM tools import)."""
    size = [hi - lo for lo, hi in zip(a.bbox_min, a.bbox_max, strict=True)]
    return {"asset_id": a.object_id, "label": a.label, "confidence": round(a.confidence, 6),
            "score_aggregate": a.score_aggregate,
            "x": mm(a.center[0]), "y": mm(a.center[1]), "z": mm(a.center[2]),
            "size_x": mm(size[0]), "size_y": mm(size[1]), "size_z": mm(size[2]),
            "min_x": mm(a.bbox_min[0]), "min_y": mm(a.bbox_min[1]), "min_z": mm(a.bbox_min[2]),
            "max_x": mm(a.bbox_max[0]), "max_y": mm(a.bbox_max[1]), "max_z": mm(a.bbox_max[2]),
            "n_views": len({s.view for s in a.sightings}), "n_gaussians": a.n_gaussians}


def to_csv(assets: list[AssetRecord]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for a in assets:
        w.writerow(asset_row(a))
    return buf.getvalue()


def to_json(assets: list[AssetRecord]) -> list[dict]:
    return [{**asdict(a), "score_aggregate": a.score_aggregate} for a in assets]


def to_coco(assets: list[AssetRecord], classes: list[str], image_sizes: dict[str, tuple[int, int]]) -> dict:
    """COCO detections: images (views), categories (scan classes), one annotation per asset
    sighting with ``score`` and ``asset_id``. Rendered boxes are used when the result has
    them, else the relabelled masks' boxes. ``image_sizes``: view → (width, height)."""
    cat = {c: i + 1 for i, c in enumerate(classes)}
    img = {v: i + 1 for i, v in enumerate(sorted(image_sizes))}
    anns: list[dict[str, Any]] = []
    for a in assets:
        rendered = [s for s in a.sightings if s.source == "render"]
        for s in rendered or [s for s in a.sightings if s.source == "mask"]:
            if s.view not in img or a.label not in cat:
                continue
            anns.append({"id": len(anns) + 1, "image_id": img[s.view], "category_id": cat[a.label],
                         "bbox": [float(v) for v in s.bbox], "area": float(s.bbox[2] * s.bbox[3]),
                         "score": float(a.confidence if s.score is None else s.score),
                         "iscrowd": 0, "asset_id": a.object_id})
    return {"images": [{"id": i, "file_name": v, "width": image_sizes[v][0], "height": image_sizes[v][1]}
                       for v, i in img.items()],
            "categories": [{"id": i, "name": c} for c, i in cat.items()],
            "annotations": anns}
