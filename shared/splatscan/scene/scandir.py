"""The scan directory of docs/formats.md: reader/writer with validation."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError, InputError, read_json
from splatscan.scene.cameras import IMAGE_EXTENSIONS, Camera, read_colmap_model, write_colmap_model
from splatscan.scene.gaussians import GaussianScene, read_ply, write_ply
from splatscan.scene.masks import ViewMasks

SCAN_FORMAT = "splatscan-scan/1"
MAX_CLASSES = 256
MAX_CLASS_LENGTH = 64
_VIEW_NAME = re.compile(r"^[A-Za-z0-9_.\-]+(/[A-Za-z0-9_.\-]+)*$")


def validate_classes(classes: object, *, where: str = "classes") -> list[str]:
    """A class list: non-empty, unique, each a non-empty printable string of bounded length."""
    if not isinstance(classes, list) or not classes:
        raise InputError(f"{where}: must be a non-empty list of class names")
    if len(classes) > MAX_CLASSES:
        raise InputError(f"{where}: {len(classes)} classes; at most {MAX_CLASSES} are supported")
    seen: set[str] = set()
    for i, c in enumerate(classes):
        if not isinstance(c, str) or not c.strip():
            raise InputError(f"{where}[{i}]: {c!r} is not a non-empty string")
        if c != c.strip() or len(c) > MAX_CLASS_LENGTH or not c.isprintable():
            raise InputError(f"{where}[{i}]: {c!r} must be printable, without surrounding spaces, "
                             f"at most {MAX_CLASS_LENGTH} characters")
        if c in seen:
            raise InputError(f"{where}[{i}]: '{c}' appears twice; class names must be unique")
        seen.add(c)
    return list(classes)


def validate_view_name(name: str, *, where: str = "view") -> str:
    """A view name is a relative path of safe segments (no '..', no absolute paths)."""
    if (not isinstance(name, str) or not _VIEW_NAME.match(name)
            or any(seg in ("", ".", "..") for seg in name.split("/"))):
        raise InputError(f"{where}: '{name}' is not a valid view name (letters, digits, '_', '-', '.', "
                         "and '/' between segments; no '..' or leading '/')")
    return name


@dataclass
class ScanMeta:
    name: str
    classes: list[str]
    view_order: list[str] | None = None
    extra: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"format": SCAN_FORMAT, "name": self.name, "classes": self.classes}
        if self.view_order is not None:
            doc["view_order"] = self.view_order
        doc.update(self.extra or {})
        return doc


def _write_json(path: Path, doc: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)


class ScanDir:
    """A scan directory. Open an existing one with ``ScanDir(path)`` or make one with ``create``."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise FormatError(self.root, "scan directory not found")
        self.meta = self._read_meta()

    # -- creation -------------------------------------------------------------------------
    @classmethod
    def create(cls, root: str | Path, name: str, classes: list[str], *, view_order: list[str] | None = None,
               extra: dict[str, Any] | None = None, exist_ok: bool = False) -> ScanDir:
        root = Path(root)
        if (root / "scan.json").exists() and not exist_ok:
            raise InputError(f"{root}: already holds a scan (scan.json exists); choose another folder")
        root.mkdir(parents=True, exist_ok=True)
        meta = ScanMeta(name, validate_classes(classes), view_order, extra)
        _write_json(root / "scan.json", meta.to_json())
        return cls(root)

    # -- paths ----------------------------------------------------------------------------
    @property
    def path_scan_json(self) -> Path:
        return self.root / "scan.json"

    @property
    def path_sparse(self) -> Path:
        return self.root / "sparse" / "0"

    @property
    def path_gaussians(self) -> Path:
        return self.root / "gaussians.ply"

    @property
    def images_dir(self) -> Path:
        return self.root / "images"

    def mask_path(self, view: str) -> Path:
        return self.root / "masks" / f"{validate_view_name(view)}.json"

    def depth_path(self, view: str) -> Path:
        return self.root / "depth" / f"{validate_view_name(view)}.npy"

    def image_path(self, view: str) -> Path | None:
        """The view's image file, or None when images/ has none for it."""
        cam = self.cameras.get(view)
        if cam is not None and cam.image_name and (self.images_dir / cam.image_name).is_file():
            return self.images_dir / cam.image_name
        for ext in IMAGE_EXTENSIONS:
            p = self.images_dir / f"{validate_view_name(view)}{ext}"
            if p.is_file():
                return p
        return None

    def image_rgb(self, view: str) -> npt.NDArray[np.uint8] | None:
        """uint8 [H, W, 3] RGB of the view's image, or None when images/ has none for it (for
        pictures drawn over it; the detector checks sizes through detect.run.read_view_image)."""
        path = self.image_path(view)
        if path is None:
            return None
        from PIL import Image

        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"), np.uint8)

    # -- metadata ---------------------------------------------------------------------------
    def _read_meta(self) -> ScanMeta:
        path = self.root / "scan.json"
        doc = read_json(path)
        if not isinstance(doc, dict):
            raise FormatError(path, "top level is not an object", expected='{"format", "name", "classes"}')
        if doc.get("format") != SCAN_FORMAT:
            raise FormatError(path, f"format is {doc.get('format')!r}", field="format", expected=f"'{SCAN_FORMAT}'")
        if not isinstance(doc.get("name"), str):
            raise FormatError(path, "missing or not a string", field="name")
        try:
            classes = validate_classes(doc.get("classes"))
        except InputError as exc:
            raise FormatError(path, str(exc), field="classes") from exc
        order = doc.get("view_order")
        if order is not None:
            if not isinstance(order, list) or not all(isinstance(v, str) for v in order):
                raise FormatError(path, "not a list of view names", field="view_order")
            if len(set(order)) != len(order):
                raise FormatError(path, "repeats a view", field="view_order", expected="each view once")
        extra = {k: v for k, v in doc.items() if k not in ("format", "name", "classes", "view_order")}
        return ScanMeta(doc["name"], classes, order, extra)

    def save_meta(self) -> None:
        _write_json(self.path_scan_json, self.meta.to_json())

    @property
    def name(self) -> str:
        return self.meta.name

    @property
    def classes(self) -> list[str]:
        return self.meta.classes

    # -- cameras ----------------------------------------------------------------------------
    @cached_property
    def cameras(self) -> dict[str, Camera]:
        """View name -> Camera, in the scan's view order."""
        cams = {c.name: c for c in read_colmap_model(self.path_sparse)}
        for name in cams:
            try:
                validate_view_name(name)
            except InputError as exc:
                raise FormatError(self.path_sparse, str(exc), field="images.name") from exc
        order = self.meta.view_order
        if order is None:
            return dict(sorted(cams.items()))
        missing = [v for v in order if v not in cams]
        if missing:
            raise FormatError(self.path_sparse, f"{len(missing)} view(s) of scan.json's view_order are not in "
                              f"the COLMAP model, e.g. '{missing[0]}'", field="images",
                              expected="every view of view_order registered in sparse/0")
        rest = sorted(v for v in cams if v not in set(order))
        return {v: cams[v] for v in list(order) + rest}

    @property
    def view_names(self) -> list[str]:
        return list(self.cameras)

    def write_cameras(self, cameras: list[Camera], *, points: npt.ArrayLike | None = None,
                      colors: npt.ArrayLike | None = None, binary: bool = True) -> None:
        write_colmap_model(cameras, self.path_sparse, points=points, colors=colors, binary=binary)
        self.__dict__.pop("cameras", None)

    # -- gaussians --------------------------------------------------------------------------
    def gaussians(self) -> GaussianScene:
        return read_ply(self.path_gaussians)

    def write_gaussians(self, scene: GaussianScene) -> None:
        write_ply(scene, self.path_gaussians)

    # -- masks --------------------------------------------------------------------------------
    def has_masks(self, view: str) -> bool:
        return self.mask_path(view).is_file()

    def read_masks(self, view: str) -> ViewMasks:
        cam = self.cameras.get(view)
        if cam is None:
            raise InputError(f"{self.root}: view '{view}' is not in sparse/0")
        return ViewMasks.read(self.mask_path(view), classes=self.classes, expect_view=view,
                              expect_size=(cam.width, cam.height))

    def write_masks(self, masks: ViewMasks) -> None:
        unknown = {m.label for m in masks.masks} - set(self.classes)
        if unknown:
            raise InputError(f"masks of view '{masks.view}': unknown label(s) {sorted(unknown)}; "
                             f"scan classes are {self.classes}")
        masks.write(self.mask_path(masks.view))

    # -- depth --------------------------------------------------------------------------------
    def read_depth(self, view: str) -> npt.NDArray[np.float32] | None:
        """float32 [H, W] median depth, or None when depth/<view>.npy is absent."""
        path = self.depth_path(view)
        if not path.is_file():
            return None
        try:
            depth: npt.NDArray[Any] = np.load(path, allow_pickle=False)
        except Exception as exc:
            raise FormatError(path, f"not a readable .npy file ({exc})") from exc
        cam = self.cameras[view]
        if depth.shape != (cam.height, cam.width) or depth.dtype != np.float32:
            raise FormatError(path, f"array {depth.dtype}{list(depth.shape)}",
                              expected=f"float32 [{cam.height}, {cam.width}]")
        return depth

    def write_depth(self, view: str, depth: npt.ArrayLike) -> None:
        path = self.depth_path(view)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npy")
        np.save(tmp, np.asarray(depth, np.float32))
        tmp.replace(path)

    # -- whole-scan validation ------------------------------------------------------------------
    def validate(self, *, gaussians: bool = True) -> dict[str, int | None]:
        """Read every file of the scan through its reader; raises FormatError on the first
        problem. Returns counts of what was found."""
        cams = self.cameras
        masks = mask_files = depth_files = 0
        mask_dir = self.root / "masks"
        if mask_dir.is_dir():
            for path in sorted(mask_dir.rglob("*.json")):
                view = path.relative_to(mask_dir).as_posix()[: -len(".json")]
                if view not in cams:
                    raise FormatError(path, f"masks for view '{view}', which is not in the COLMAP model "
                                      f"{self.path_sparse}", field="view",
                                      expected="one mask file per registered image")
                masks += len(self.read_masks(view).masks)
                mask_files += 1
        depth_dir = self.root / "depth"
        if depth_dir.is_dir():
            for path in sorted(depth_dir.rglob("*.npy")):
                view = path.relative_to(depth_dir).as_posix()[: -len(".npy")]
                if view not in cams:
                    raise FormatError(path, f"depth for view '{view}', which is not in the COLMAP model")
                self.read_depth(view)
                depth_files += 1
        return {"views": len(cams), "masks": masks, "mask_files": mask_files, "depth_files": depth_files,
                "gaussians": len(self.gaussians()) if gaussians else None}

    def detection_views(self) -> list[str]:
        """The views a result's detections.json covers (docs/formats.md): those of
        gt/test_views.txt when it exists (views not in sparse/0 left out), else every view."""
        path = self.root / "gt" / "test_views.txt"
        if not path.is_file():
            return self.view_names
        known = set(self.view_names)
        return [v for v in _read_view_list(path) if v in known]

    # -- ground truth ---------------------------------------------------------------------------
    @property
    def has_gt(self) -> bool:
        return (self.root / "gt" / "objects.json").is_file()

    @cached_property
    def gt(self) -> GroundTruth:
        if not self.has_gt:
            raise InputError(f"{self.root}: no ground truth (gt/objects.json is missing)")
        return GroundTruth(self)


def _read_view_list(path: Path) -> list[str]:
    """One view name per line (blank lines ignored)."""
    return [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]


class GroundTruth:
    """Read access to SCAN/gt/ (evaluation only; the codebook stage never reads it)."""

    def __init__(self, scan: ScanDir):
        self.scan = scan
        self.root = scan.root / "gt"

    @cached_property
    def objects(self) -> dict[int, str]:
        path = self.root / "objects.json"
        doc = read_json(path)
        if not isinstance(doc, list):
            raise FormatError(path, "not a list", expected='[{"id": int >= 1, "label": str}, ...]')
        out: dict[int, str] = {}
        for i, o in enumerate(doc):
            if not isinstance(o, dict) or not isinstance(o.get("id"), int) or o["id"] < 1:
                raise FormatError(path, f"entry {i} has no integer id >= 1", field=f"[{i}].id")
            if o.get("label") not in self.scan.classes:
                raise FormatError(path, f"unknown label {o.get('label')!r}", field=f"[{i}].label",
                                  expected=f"one of {self.scan.classes}")
            out[o["id"]] = o["label"]
        return out

    @cached_property
    def test_views(self) -> list[str]:
        path = self.root / "test_views.txt"
        if not path.is_file():
            raise FormatError(path, "file not found")
        views = _read_view_list(path)
        unknown = [v for v in views if v not in self.scan.cameras]
        if unknown:
            raise FormatError(path, f"view '{unknown[0]}' is not in sparse/0", expected="registered views")
        return views

    def instances(self, view: str) -> ViewMasks:
        cam = self.scan.cameras[view]
        return ViewMasks.read(self.root / "instances" / f"{validate_view_name(view)}.json",
                              classes=self.scan.classes, need_score=False, expect_view=view,
                              expect_size=(cam.width, cam.height))

    def association(self, view: str) -> ViewMasks:
        """The view's input masks relabelled with their true object ids (several masks may
        share one: a detector can cut an object in two)."""
        cam = self.scan.cameras[view]
        path = self.root / "association" / f"{validate_view_name(view)}.json"
        if not path.is_file():
            raise FormatError(path, "file not found", hint="the ground truth gt/association/ needs one file "
                                                            "per test view")
        return ViewMasks.read(path, classes=self.scan.classes, need_score=False, expect_view=view,
                              expect_size=(cam.width, cam.height), unique_ids=False)

    @cached_property
    def boxes(self) -> dict[str, list[dict[str, Any]]]:
        path = self.root / "boxes.json"
        doc = read_json(path)
        if not isinstance(doc, dict):
            raise FormatError(path, "not an object", expected='{"<view>": [{"label", "bbox", "object"}]}')
        for view, items in doc.items():
            if not isinstance(items, list):
                raise FormatError(path, f"has type {type(items).__name__}", field=view, expected="a list of boxes")
            for i, b in enumerate(items):
                if not isinstance(b, dict):
                    raise FormatError(path, "is not an object", field=f"{view}[{i}]",
                                      expected='{"label", "bbox", "object"}')
                bbox = b.get("bbox")
                if (not isinstance(bbox, list) or len(bbox) != 4
                        or not all(isinstance(v, (int, float)) for v in bbox) or bbox[2] < 0 or bbox[3] < 0):
                    raise FormatError(path, f"bad bbox {bbox!r}", field=f"{view}[{i}].bbox", expected="[x, y, w, h]")
                if b.get("label") not in self.scan.classes:
                    raise FormatError(path, f"unknown label {b.get('label')!r}", field=f"{view}[{i}].label")
        return doc

    def gaussian_objects(self) -> npt.NDArray[np.integer[Any]] | None:
        """int [N] object id per Gaussian (-1: none), when the synthetic generator wrote it."""
        path = self.root / "gaussian_objects.npy"
        return _load_npy(path) if path.is_file() else None

    def depth(self, view: str) -> npt.NDArray[np.floating[Any]] | None:
        path = self.root / "depth" / f"{validate_view_name(view)}.npy"
        return _load_npy(path) if path.is_file() else None


def _load_npy(path: Path) -> npt.NDArray[Any]:
    array: npt.NDArray[Any] = np.load(path, allow_pickle=False)
    return array
