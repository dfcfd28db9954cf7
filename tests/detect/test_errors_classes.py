"""Class files and the errors a user can act on (files named, keys reported)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
import torch

from splatscan.detect.classes import class_specs, read_class_file
from splatscan.detect.loading import load_owlv2, load_sam
from splatscan.detect.run import DetectParams, run_detection
from splatscan.errors import FormatError, InputError
from tests.detect.conftest import CLASSES
from tests.timing import scaled


def test_class_file_yaml_and_txt(tmp_path):
    y = tmp_path / "c.yaml"
    y.write_text("default_threshold: 0.2\nclasses:\n  - door\n  - {name: exit sign, threshold: 0.35}\n"
                 "  - {name: fire extinguisher, prompt: red extinguisher}\n")
    specs = read_class_file(y, CLASSES, 0.1)
    assert [(s.name, s.prompt, s.threshold) for s in specs] == [
        ("door", "door", 0.2), ("exit sign", "exit sign", 0.35), ("fire extinguisher", "red extinguisher", 0.2)]
    t = tmp_path / "c.txt"
    t.write_text("# classes\ndoor\nexit sign: 0.4   # a comment\n\nwindow\n")
    assert [(s.name, s.threshold) for s in read_class_file(t, CLASSES, 0.1)] == [
        ("door", 0.1), ("exit sign", 0.4), ("window", 0.1)]
    assert [s.name for s in class_specs(CLASSES, 0.1)] == CLASSES


@pytest.mark.parametrize("text, match", [
    ("", "non-empty"),
    ("door\ndoor\n", "twice"),
    ("door\nsofa\n", "sofa"),
    ("door: 1.5\n", "threshold"),
    ("door: high\n", "threshold"),
])
def test_bad_class_files(tmp_path, text, match):
    f = tmp_path / "classes.txt"
    f.write_text(text)
    with pytest.raises((FormatError, InputError), match=match) as err:
        read_class_file(f, CLASSES, 0.1)
    assert str(f) in str(err.value)


def test_bad_yaml_class_file(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("classes:\n  - {name: door, thresh: 0.2}\n")
    with pytest.raises(FormatError, match="thresh"):
        read_class_file(f, CLASSES, 0.1)
    f.write_text("classes:\n  - door\n  - {name: window, prompt: door}\n")
    with pytest.raises(FormatError, match="prompt 'door'"):
        read_class_file(f, CLASSES, 0.1)


def test_prompt_too_long_for_owlv2(scan, models, tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("classes:\n  - door\n  - {name: window, prompt: a window with a very wide wooden frame}\n")
    params = DetectParams(owlv2=str(models["owlv2"]), sam=str(models["sam"]), classes_file=str(f))
    with pytest.raises(InputError, match=r"'window'.* tokens.* at most 16"):
        run_detection(scan, params)


def test_sam_checkpoint_errors(models, tmp_path):
    with pytest.raises(InputError, match="nothere.pth"):
        load_sam(tmp_path / "nothere.pth")
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(FormatError, match="junk.pth.*PyTorch checkpoint"):
        load_sam(junk)
    with pytest.raises(FormatError, match=r"does not fit vit_b.*missing key.*of another shape"):
        load_sam(models["sam"], "vit_b")  # the real ViT-B layout: tiny weights don't fit
    sd = torch.load(models["sam"], weights_only=True)
    cfg = models["sam"].with_suffix(".json")
    for name, change in (("missing", lambda d: d.pop("mask_decoder.iou_token.weight")),
                         ("unexpected", lambda d: d.__setitem__("extra.weight", torch.zeros(1)))):
        bad = dict(sd)
        change(bad)
        path = tmp_path / f"{name}.pth"
        torch.save(bad, path)
        shutil.copy(cfg, path.with_suffix(".json"))
        with pytest.raises(FormatError, match=f"{name}.pth.*{name} key") as err:
            load_sam(path)
        assert ("iou_token" if name == "missing" else "extra.weight") in str(err.value)
    nocfg = tmp_path / "nocfg.pth"
    shutil.copy(models["sam"], nocfg)  # no sidecar config: width 32 is no registry type
    with pytest.raises(FormatError, match="cannot tell the SAM type"):
        load_sam(nocfg)
    badcfg = tmp_path / "badcfg.pth"
    shutil.copy(models["sam"], badcfg)
    badcfg.with_suffix(".json").write_text(json.dumps({"format": "splatscan-sam-config/1", "encoder_depth": -1}))
    with pytest.raises(FormatError, match="encoder_depth"):
        load_sam(badcfg)


def test_owlv2_folder_errors(models, tmp_path):
    with pytest.raises(InputError, match="nofolder"):
        load_owlv2(tmp_path / "nofolder")
    broken = tmp_path / "owl"
    shutil.copytree(models["owlv2"], broken)
    cfg = json.loads((broken / "config.json").read_text())
    (broken / "config.json").write_text(json.dumps({**cfg, "model_type": "owlvit"}))
    with pytest.raises(FormatError, match="config.json.*model_type.*owlv2"):
        load_owlv2(broken)
    cfg["vision_config"]["hidden_size"] = 48
    cfg["vision_config"]["intermediate_size"] = 96
    (broken / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(FormatError, match="model.safetensors.*do not fit"):
        load_owlv2(broken)
    (broken / "model.safetensors").unlink()
    with pytest.raises(FormatError, match="no weights file"):
        load_owlv2(broken)
    (broken / "config.json").unlink()
    with pytest.raises(FormatError, match="config.json.*not found"):
        load_owlv2(broken)


def test_unreadable_and_missing_views(scan, models):
    from tests.detect.conftest import VIEWS

    params = DetectParams(owlv2=str(models["owlv2"]), sam=str(models["sam"]))
    img = scan / "images" / f"{VIEWS[1][0]}.png"
    img.write_bytes(b"\x89PNG garbage")
    with pytest.raises(FormatError, match=f"{img.name}.*cannot be read as an image"):
        run_detection(scan, params)
    img.unlink()
    with pytest.raises(FormatError, match=f"no image for view '{VIEWS[1][0]}'"):
        run_detection(scan, params)
    with pytest.raises(InputError, match="--owlv2"):
        run_detection(scan, DetectParams(sam=str(models["sam"])))


def test_cli_prints_errors_without_traceback(scan, tmp_path):
    res = subprocess.run([sys.executable, "-m", "splatscan", "detect", str(scan), "--owlv2", str(tmp_path / "none"),
                          "--sam", str(tmp_path / "none.pth")], capture_output=True, text=True, timeout=scaled(120))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr and "none" in res.stderr
