"""`splatscan detect` end to end through the production loading path, checked against direct
calls of the two models (transformers' OWLv2, segment-anything's SamPredictor)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

import splatscan.cli as cli
from splatscan.cli.app import app
from splatscan.errors import InputError
from splatscan.scene.masks import encode_rle
from splatscan.scene.scandir import ScanDir

cli._load_commands()


def run_cli(scan, models, *extra):
    args = ["detect", str(scan), "--owlv2", str(models["owlv2"]), "--sam", str(models["sam"]), *extra]
    res = CliRunner().invoke(app, args)
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise res.exception
    assert res.exit_code == 0, res.output
    return json.loads(res.output[res.output.index("{"):])


def direct_owlv2(models, img):
    """(scores [P], labels [P], xyxy [P, 4] in the view's pixels) straight from the model."""
    from transformers import Owlv2ForObjectDetection, Owlv2Processor

    proc = Owlv2Processor.from_pretrained(models["owlv2"], local_files_only=True)
    model = Owlv2ForObjectDetection.from_pretrained(models["owlv2"], local_files_only=True).eval()
    from tests.detect.conftest import CLASSES

    inputs = proc(text=[CLASSES], images=[img], return_tensors="pt", padding="max_length", truncation=True)
    with torch.no_grad():
        out = model(**inputs)
    probs = out.logits[0].sigmoid()  # [P, C]
    scores, labels = probs.max(-1)
    cx, cy, w, h = out.pred_boxes[0].unbind(-1)
    side = max(img.shape[:2])
    xyxy = torch.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], -1) * side
    xyxy[:, 0::2] = xyxy[:, 0::2].clamp(0, img.shape[1])
    xyxy[:, 1::2] = xyxy[:, 1::2].clamp(0, img.shape[0])
    return scores.numpy(), labels.numpy(), xyxy.numpy()


def test_cli_masks_match_direct_model_calls(scan, models):
    from segment_anything import SamPredictor

    from splatscan.detect.loading import load_sam
    from splatscan.detect.run import read_view_image
    from tests.detect.conftest import CLASSES, VIEWS

    summary = run_cli(scan, models, "--box-threshold", "0.3", "--min-confidence", "0.05")
    assert summary["processed"] == len(VIEWS) and summary["skipped"] == 0 and summary["masks"] > 0
    s = ScanDir(scan)
    predictor = SamPredictor(load_sam(models["sam"]))
    n_overlapping = 0
    for view, w, h in VIEWS:
        vm = s.read_masks(view)  # validates sizes, labels, RLE consistency
        assert (vm.width, vm.height) == (w, h)
        img = read_view_image(s, view)
        scores, labels, xyxy = direct_owlv2(models, img)
        predictor.set_image(img)
        arrays = []
        for m in vm.masks:
            arr = m.decode()
            assert arr.shape == (h, w) and arr.any()
            assert encode_rle(arr) == m.rle  # RLE round trip
            x, y, bw, bh = m.extra["box"]
            d = np.abs(xyxy - [x, y, x + bw, y + bh]).max(1)
            k = int(d.argmin())
            assert d[k] < 0.02, "mask box is not one of OWLv2's boxes"
            assert CLASSES[labels[k]] == m.label and scores[k] > 0.3
            assert m.extra["detector_score"] == pytest.approx(float(scores[k]), abs=1e-5)
            masks, ious, _ = predictor.predict(box=xyxy[k], multimask_output=True)
            best = int(ious.argmax())
            assert m.extra["mask_iou"] == pytest.approx(float(ious[best]), abs=1e-4)
            assert m.score == pytest.approx(float(scores[k]) * float(np.clip(ious[best], 0, 1)), abs=1e-4)
            assert m.score >= 0.05
            assert (masks[best] != arr).mean() < 1e-3
            arrays.append(arr)
        assert [m.score for m in vm.masks] == sorted((m.score for m in vm.masks), reverse=True)
        n_overlapping += sum((a & b).any() for i, a in enumerate(arrays) for b in arrays[i + 1:])
    assert n_overlapping > 0  # overlapping masks are all kept


def test_resume_skips_done_views_and_refuses_other_settings(scan, models):
    from tests.detect.conftest import VIEWS

    run_cli(scan, models, "--box-threshold", "0.3")
    s = ScanDir(scan)
    first = s.mask_path(VIEWS[0][0])
    before = first.read_text(), first.stat().st_mtime_ns
    s.mask_path(VIEWS[1][0]).unlink()
    summary = run_cli(scan, models, "--box-threshold", "0.3")
    assert summary["skipped"] == len(VIEWS) - 1 and summary["processed"] == 1
    assert (first.read_text(), first.stat().st_mtime_ns) == before
    assert s.has_masks(VIEWS[1][0])
    with pytest.raises(InputError, match="overwrite"):
        run_cli(scan, models, "--box-threshold", "0.5")
    summary = run_cli(scan, models, "--box-threshold", "0.5", "--overwrite")
    assert summary["processed"] == len(VIEWS)
    assert ScanDir(scan).meta.extra["detection"]["settings"]["classes"][0]["threshold"] == 0.5
