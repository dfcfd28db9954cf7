"""The reconstruction stage: SfM (pycolmap, with the panorama rig) then 3DGS training.

Writes ``SCAN/sparse/0`` and ``SCAN/gaussians.ply`` (docs/formats.md), plus a report folder
``SCAN/reconstruction/`` (summary.json, heldout_side_by_side.png) and pycolmap's workspace
``SCAN/colmap/`` (database, image links, drone masks).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from splatscan.devices import check_device_name
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress, scaled
from splatscan.reconstruct.sfm import SfmParams, run_sfm
from splatscan.reconstruct.train import TrainParams, train_gaussians
from splatscan.scene.scandir import ScanDir

REPORT_DIR = "reconstruction"
STAGES = ("sfm", "train", "all")


@dataclass(frozen=True)
class ReconstructParams:
    stage: str = "all"  # sfm | train | all
    # SfM
    matcher: str = "sequential"  # sequential | exhaustive
    mapper: str = "incremental"  # incremental | global
    overlap: int = 3  # sequential: frames matched after each frame
    max_num_features: int = 8192
    peak_threshold: float = 0.0067  # SIFT; lower (e.g. 0.002) for low-contrast scenes
    num_threads: int = -1
    # 3DGS (the paper: vanilla 3DGS, 30k iterations)
    iterations: int | None = None  # None: 30k on CUDA; on the CPU as many as fit cpu_budget_s
    device: str = "auto"  # auto (CUDA when present) | cpu | cuda
    cpu_budget_s: float = 3600.0  # CPU training time aimed for when iterations is None
    sh_degree: int = 3
    downscale: int | None = None  # None: 1 on CUDA; on the CPU the images' long side brought to 640
    max_gaussians: int = 200_000  # CPU only
    max_init_points: int | None = None  # subsample the SfM points (small CPU runs)
    test_every: int = 8
    threads: int | None = None  # torch CPU threads for training
    seed: int = 0

    def __post_init__(self) -> None:
        if self.stage not in STAGES:
            raise InputError(f"--stage {self.stage!r}: expected one of {', '.join(STAGES)}")

    def check(self) -> None:
        """The values' checks that need no input (also run when a job is submitted)."""
        if self.matcher not in ("sequential", "exhaustive"):
            raise InputError(f"--matcher {self.matcher!r}: expected sequential or exhaustive")
        if self.mapper not in ("incremental", "global"):
            raise InputError(f"--mapper {self.mapper!r}: expected incremental or global")
        check_device_name(self.device)

    def to_dict(self) -> dict:
        return asdict(self)

    def sfm(self) -> SfmParams:
        return SfmParams(matcher=self.matcher, mapper=self.mapper, overlap=self.overlap,
                         max_num_features=self.max_num_features, peak_threshold=self.peak_threshold,
                         num_threads=self.num_threads, seed=self.seed)

    def train(self) -> TrainParams:
        return TrainParams(iterations=self.iterations, device=self.device, cpu_budget_s=self.cpu_budget_s,
                           sh_degree=self.sh_degree,
                           downscale=self.downscale, max_gaussians=self.max_gaussians, test_every=self.test_every,
                           max_init_points=self.max_init_points, threads=self.threads, seed=self.seed)


def run_reconstruction(scan_root: str | Path, params: ReconstructParams = ReconstructParams(),
                       progress: ProgressFn = no_progress) -> dict:
    """SfM and/or 3DGS on an ingested scan. Returns {"sfm": {...}, "train": {...}, "seconds"}."""
    params.check()
    scan = ScanDir(scan_root)
    t0 = time.perf_counter()
    summary: dict = {"stage": params.stage}
    do_sfm = params.stage in ("sfm", "all")
    do_train = params.stage in ("train", "all")
    if do_sfm:
        summary["sfm"] = run_sfm(scan, params.sfm(), scaled(progress, 0.0, 0.4 if do_train else 1.0))
    if do_train:
        if not scan.path_sparse.is_dir():
            raise InputError(f"{scan.root}: no sparse/0 model; run `splatscan reconstruct --stage sfm` first "
                             "(or `splatscan import` a model made elsewhere)")
        summary["train"] = train_gaussians(scan, params.train(), scaled(progress, 0.4 if do_sfm else 0.0, 1.0),
                                           report_dir=scan.root / REPORT_DIR)
    summary["seconds"] = round(time.perf_counter() - t0, 2)
    report = scan.root / REPORT_DIR / "summary.json"
    report.parent.mkdir(parents=True, exist_ok=True)
    previous = json.loads(report.read_text()) if report.is_file() else {}
    report.write_text(json.dumps({**previous, **summary}, indent=1))
    return summary
