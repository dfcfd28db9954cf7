"""The detection stage entry: every view of a scan → masks/<view>.json (resumable).

Views whose mask file exists are skipped unless ``overwrite``; the settings that shape the masks
are recorded in scan.json under ``"detection"``, and resuming with different settings is
refused (mixed masks would be silently inconsistent) until ``overwrite`` is given.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.detect.base import BatchDetector, Detector
from splatscan.detect.classes import ClassSpec, class_specs
from splatscan.detect.drone import DroneMasks
from splatscan.detect.provenance import checkpoint_hashes
from splatscan.devices import check_device_name, resolve_device
from splatscan.errors import FormatError, InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene.masks import MaskRecord, ViewMasks
from splatscan.scene.scandir import ScanDir

DETECTORS = ("owlv2-sam", "simulated")
RECORD_KEY = "detection"


@dataclass(frozen=True)
class DetectParams:
    detector: str = "owlv2-sam"
    owlv2: str | None = None  # folder of google/owlv2-large-patch14-ensemble (transformers layout)
    sam: str | None = None  # SAM checkpoint, e.g. sam_vit_h_4b8939.pth
    sam_type: str = "auto"  # vit_h | vit_l | vit_b | auto (sidecar config, else from the weights)
    device: str = "auto"  # auto (CUDA when present) | cpu | cuda | cuda:N
    batch: int = 1  # views per OWLv2 forward / SAM image-encoder batch
    box_threshold: float = 0.1  # default OWLv2 score threshold; the class file may override per class
    nms_iou: float = 0.3
    min_confidence: float = 0.1  # OWLv2 score x SAM IoU
    max_boxes: int = 100
    classes_file: str | None = None
    noise: str = "paper"  # simulated detector only
    seed: int = 0  # simulated detector only
    overwrite: bool = False

    def check(self) -> None:
        """The values' checks that need neither the model weights nor torch (also run when a
        job is submitted)."""
        if self.detector not in DETECTORS:
            raise InputError(f"--detector {self.detector!r}: expected one of {', '.join(DETECTORS)}")
        if self.batch < 1:
            raise InputError(f"--batch {self.batch}: expected a positive integer")
        for name in ("box_threshold", "nms_iou", "min_confidence"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise InputError(f"--{name.replace('_', '-')} {v}: expected a number in [0, 1]")
        if self.max_boxes < 1:
            raise InputError(f"max_boxes {self.max_boxes}: expected a positive integer")
        check_device_name(self.device)

    def to_dict(self) -> dict:
        return asdict(self)


def _settings(params: DetectParams, specs: list[ClassSpec]) -> dict:
    """What determines the masks (not where the models live or how fast they run)."""
    if params.detector == "simulated":  # no prompts or thresholds: only the noise model and its seed
        return {"detector": "simulated", "classes": [s.name for s in specs], "noise": params.noise,
                "seed": int(params.seed)}
    return {"detector": params.detector,
            "classes": [{"name": s.name, "prompt": s.prompt, "threshold": s.threshold} for s in specs],
            "sam_type": params.sam_type, "nms_iou": params.nms_iou, "min_confidence": params.min_confidence,
            "max_boxes": params.max_boxes, "owlv2": Path(params.owlv2).name if params.owlv2 else None,
            "sam": Path(params.sam).name if params.sam else None}


def _previous_settings(scan: ScanDir) -> dict | None:
    """The settings of the masks already in masks/: our record, or those of `splatscan synth`
    (its masks are the simulated detector's at the scan's noise and seed)."""
    extra = scan.meta.extra or {}
    if isinstance(extra.get(RECORD_KEY), dict):
        return extra[RECORD_KEY].get("settings")
    synth = extra.get("synthetic")
    if isinstance(synth, dict) and "noise" in synth and "seed" in synth:
        return {"detector": "simulated", "classes": list(scan.classes), "noise": synth["noise"],
                "seed": int(synth["seed"])}
    return None


def _model_files(p: DetectParams) -> tuple[str, str]:
    """(OWLv2 folder, SAM checkpoint) of the owlv2-sam detector; refused when one is not given."""
    if not p.owlv2 or not p.sam:
        raise InputError("the owlv2-sam detector needs --owlv2 DIR (OWLv2 model folder) and --sam CHECKPOINT "
                         "(SAM weights); see docs/detection.md for where to get them")
    return p.owlv2, p.sam


def _check_params(p: DetectParams) -> None:
    p.check()
    if p.detector == "owlv2-sam":
        _model_files(p)
        resolve_device(p.device)


def make_detector(scan: ScanDir, params: DetectParams, specs: list[ClassSpec]) -> Detector:
    if params.detector == "simulated":
        try:
            from splatscan.detect.simulated import SimulatedDetector
        except ImportError as exc:
            raise InputError(f"the simulated detector is not available in this install ({exc})") from exc
        return SimulatedDetector(scan.root, noise=params.noise, seed=params.seed)
    from splatscan.detect.owlv2_sam import Owlv2SamConfig, Owlv2SamDetector

    cfg = Owlv2SamConfig(nms_iou=params.nms_iou, min_confidence=params.min_confidence, max_boxes=params.max_boxes)
    owlv2, sam = _model_files(params)
    return Owlv2SamDetector.from_files(owlv2, sam, specs, sam_type=params.sam_type,
                                       device=resolve_device(params.device), config=cfg)


def read_view_image(scan: ScanDir, view: str) -> np.ndarray:
    """uint8 [H, W, 3] RGB of a view, checked against its camera's size."""
    from PIL import Image

    path = scan.image_path(view)
    if path is None:
        raise FormatError(scan.images_dir, f"no image for view '{view}'",
                          expected=f"images/{view}.png or .jpg (the name in sparse/0)")
    try:
        with Image.open(path) as im:
            img = np.array(im.convert("RGB"))
    except Exception as exc:
        raise FormatError(path, f"cannot be read as an image ({type(exc).__name__}: {exc})") from exc
    cam = scan.cameras[view]
    if img.shape[:2] != (cam.height, cam.width):
        raise FormatError(path, f"image is {img.shape[1]}x{img.shape[0]}",
                          expected=f"the camera's {cam.width}x{cam.height} (sparse/0)")
    return img


def cut_region(masks: ViewMasks, region: np.ndarray | None) -> ViewMasks:
    """Remove ``region`` (bool [H, W]) from every mask; masks left empty are dropped."""
    if region is None or not region.any():
        return masks
    kept = []
    for m in masks.masks:
        arr = m.decode() & ~region
        if arr.any():
            kept.append(MaskRecord(m.id, m.label, MaskRecord.from_mask(m.id, m.label, arr).rle, m.score, m.extra))
    return ViewMasks(masks.view, masks.width, masks.height, kept)


def run_detection(scan_root: str | Path, params: DetectParams = DetectParams(),
                  progress: ProgressFn = no_progress) -> dict:
    """Detect every view of the scan (skipping views already done) and write masks/<view>.json."""
    t0 = time.perf_counter()
    _check_params(params)
    scan = ScanDir(scan_root)
    views = scan.view_names
    if not views:
        raise InputError(f"{scan.root}: sparse/0 registers no views")
    specs = class_specs(scan.classes, params.box_threshold, params.classes_file)
    settings = _settings(params, specs)
    todo = views if params.overwrite else [v for v in views if not scan.has_masks(v)]
    if len(todo) < len(views):
        previous = _previous_settings(scan)
        if previous != settings:
            origin = "other settings" if previous is not None else "unknown settings (no 'detection' record)"
            raise InputError(f"{scan.root}: {len(views) - len(todo)} view(s) already have masks made with {origin} "
                             f"({scan.path_scan_json} '{RECORD_KEY}'); pass --overwrite to redo every view")
    summary: dict[str, Any] = {"detector": params.detector,
               "device": resolve_device(params.device) if params.detector == "owlv2-sam" else "cpu",
               "views": len(views), "skipped": len(views) - len(todo),
               "processed": 0, "masks": 0, "per_class": {}, "seconds": 0.0, "views_per_s": None}
    if params.detector == "owlv2-sam":
        owlv2, sam = _model_files(params)
        if Path(owlv2).is_dir() and Path(sam).is_file():
            # missing files are reported by the loaders, with the file named, when the models load
            summary["checkpoints"] = checkpoint_hashes(owlv2, sam)
    if not todo:
        progress(1.0, f"all {len(views)} views already have masks")
        summary["seconds"] = time.perf_counter() - t0
        return summary
    drone = DroneMasks(scan)
    detector = make_detector(scan, params, specs)
    scan.meta.extra = {**(scan.meta.extra or {}), RECORD_KEY: {"settings": settings}}
    scan.save_meta()
    names = [s.name for s in specs]
    assoc_views = None  # gt/association/ holds the test views' masks relabelled with true ids: keep it in step
    if hasattr(detector, "last_association") and (scan.root / "gt" / "test_views.txt").is_file():
        assoc_views = set(scan.gt.test_views)
    counts: Counter[str] = Counter()
    t_start = time.perf_counter()
    progress(0.0, f"0/{len(todo)} views")
    for b in range(0, len(todo), params.batch):
        chunk = todo[b:b + params.batch]
        if params.detector == "simulated":
            results = [detector.detect(v, None, names) for v in chunk]
        else:
            images = [read_view_image(scan, v) for v in chunk]
            assert isinstance(detector, BatchDetector)  # every detector but the simulated one
            results = detector.detect_batch(chunk, images, names)
        for view, vm in zip(chunk, results, strict=False):
            cam = scan.cameras[view]
            if (vm.width, vm.height) != (cam.width, cam.height):
                raise FormatError(scan.mask_path(view), f"detector returned {vm.width}x{vm.height} masks",
                                  expected=f"the camera's {cam.width}x{cam.height}")
            region = drone.get(view, cam.width, cam.height)
            vm = cut_region(vm, region)
            scan.write_masks(vm)
            assoc = getattr(detector, "last_association", None)  # the simulated detector's ground truth
            if assoc is not None and assoc.view == view and (assoc_views is None or view in assoc_views):
                cut_region(assoc, region).write(scan.root / "gt" / "association" / f"{view}.json")
            counts.update(m.label for m in vm.masks)
            summary["processed"] += 1
        done = summary["processed"]
        progress(done / len(todo), f"{done}/{len(todo)} views")
    elapsed = time.perf_counter() - t_start
    summary.update(masks=sum(counts.values()), per_class=dict(sorted(counts.items())),
                   seconds=time.perf_counter() - t0, views_per_s=summary["processed"] / max(elapsed, 1e-9))
    return summary
