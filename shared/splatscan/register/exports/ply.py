"""Each asset's Gaussians as its own INRIA PLY (``<id>.ply``), the scene's labels.npy beside them.

The rows of ``OUT/object_gaussians.npz`` (docs/formats.md) picked out of ``SCAN/gaussians.ply``
(world frame, the scene's own parameters: the files load in any 3DGS viewer)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from splatscan.errors import FormatError
from splatscan.register.model import Register
from splatscan.scene import ScanDir, write_ply


def _object_rows(result_dir: Path, register: Register, n: int) -> dict[int, np.ndarray]:
    from splatscan.register.geometry import read_object_gaussians

    sets = read_object_gaussians(result_dir, n)
    for a in register.assets:
        if a.id not in sets:
            raise FormatError(result_dir / "object_gaussians.npz", f"has no entry for asset {a.id} of the register",
                              field=str(a.id), expected="one int64 array per codebook object",
                              hint="the register and the codebook result differ: rerun `splatscan register`")
    return {a.id: sets[a.id] for a in register.assets}


def export_ply(register: Register, scan_root: str | Path, result_dir: str | Path, out: str | Path) -> list[Path]:
    result_dir, folder = Path(result_dir), Path(out)
    labels_path = result_dir / "labels.npy"
    if not labels_path.is_file():
        raise FormatError(labels_path, "file not found", hint="run `splatscan register SCAN RESULT` first")
    scene = ScanDir(scan_root).gaussians()
    rows = _object_rows(result_dir, register, len(scene))
    try:
        labels = np.load(labels_path, mmap_mode="r")
    except (OSError, ValueError) as exc:
        raise FormatError(labels_path, f"not a readable .npy ({exc})") from exc
    if labels.shape != (len(scene),):
        raise FormatError(labels_path, f"shape {labels.shape}", expected=f"[{len(scene)}]: one id per Gaussian of "
                          "gaussians.ply")
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for a in register.assets:
        path = folder / f"{a.id}.ply"
        write_ply(scene.subset(rows[a.id]), path)
        paths.append(path)
    dest = folder / "labels.npy"
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.copyfile(labels_path, tmp)
    tmp.replace(dest)
    paths.append(dest)
    return paths
