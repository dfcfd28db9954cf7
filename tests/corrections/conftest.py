"""A tiny synthetic corridor and its default codebook result, shared by the corrections tests."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest


@pytest.fixture(scope="session")
def tiny(tmp_path_factory) -> tuple[Path, Path]:
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.synthetic.generate import generate_scan

    root = tmp_path_factory.mktemp("corrections")
    scan, out = root / "scan", root / "out"
    generate_scan(scan, "corridor", "tiny", seed=0, contact_sheet=False)
    run_codebook(scan, out, CodebookParams())
    return scan, out


def renumbered(result: Path, dst: Path) -> dict[int, int]:
    """A copy of ``result`` whose object ids run the other way (another job on the same splat:
    the same Gaussians, other ids); returns old id → new id."""
    shutil.copytree(result, dst, ignore=shutil.ignore_patterns("edits.json"))
    doc = json.loads((dst / "codebook.json").read_text())
    ids = [o["id"] for o in doc["objects"]]
    new = {old: max(ids) + 1 - old for old in ids}
    for o in doc["objects"]:
        o["id"] = new[o["id"]]
    doc["objects"].sort(key=lambda o: o["id"])
    (dst / "codebook.json").write_text(json.dumps(doc))
    with np.load(result / "object_gaussians.npz") as z:
        np.savez(dst / "object_gaussians.npz", **{str(new[int(k)]): z[k] for k in z.files})
    for path in (dst / "masks").rglob("*.json"):
        vm = json.loads(path.read_text())
        for m in vm["masks"]:
            m["id"] = new[m["id"]]
        path.write_text(json.dumps(vm))
    dets = json.loads((dst / "detections.json").read_text())
    for items in dets.values():
        for d in items:
            d["object"] = new[d["object"]]
    (dst / "detections.json").write_text(json.dumps(dets))
    return new
