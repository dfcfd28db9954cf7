"""The end of a codebook run, sharded or not: the objects' boxes in the detection views, the
result directory, cleaning.png, the timings, and the run's summary."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.params import CodebookParams
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene import ScanDir


@dataclass(frozen=True)
class RunState:
    """What a run has when its objects are final (the objects, their masks, where they are)."""

    scan: ScanDir
    out_root: Path
    params: CodebookParams
    test_views: Sequence[str]
    entries: Sequence[MaskEntry]
    objects: Sequence[CodebookObject]
    means: npt.NDArray[np.float32]
    choices: dict[str, Any]


def end_run(run: RunState, timings: dict[str, float], t_start: float, *,
            cleaning: tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]] | None = None,
            depth_settings: dict[str, Any] | None = None, members: npt.NDArray[np.int64] | None = None,
            extra: Mapping[str, Any] | None = None, progress: ProgressFn = no_progress,
            done: str = "") -> dict[str, Any]:
    """Detections (``compute_detections``), the result directory (``write_result``), cleaning.png
    when the splat was cleaned (``cleaning``: its (keep, isolated), [N] bool each) and the
    timings (``timings``, "total" from ``t_start``). ``depth_settings``: the depth tile cache's,
    where a detection view has no depth/<view>.npy; ``extra``: the caller's own figures for the
    summary; ``done``: appended to the last progress message. Returns the run's summary."""
    from splatscan.codebook.result import compute_detections, update_timings, write_result

    scan, params, objects = run.scan, run.params, run.objects
    t0 = time.perf_counter()
    keep = cleaning[0] if cleaning is not None else None
    detections = compute_detections(scan, run.test_views, objects, run.means, params, keep,
                                    depth_settings=depth_settings, members=members)
    timings["detections"] = timings.get("detections", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    write_result(run.out_root, scan, params, run.entries, objects, run.means, detections, timings,
                 choices=run.choices)
    if cleaning is not None:  # where a person would rather look: what the cleaning left out
        from splatscan.report.figures import cleaning_plan

        centres = np.array([c.center for c in scan.cameras.values()])
        (run.out_root / "cleaning.png").write_bytes(cleaning_plan(run.means, *cleaning, centres))
    timings["write"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    update_timings(run.out_root, timings)
    progress(1.0, f"{len(objects)} objects{done}")
    views = scan.view_names
    return {
        "method": params.method_name,
        "n_views": len(views),
        "n_views_with_masks": sum(1 for v in views if scan.has_masks(v)),
        "n_masks": len(run.entries),
        "n_masks_without_inliers": int(sum(1 for e in run.entries if e.gaussians.size == 0)),
        "n_objects": len(objects),
        "object_filter_rule": run.choices.get("object_filter", {}).get("rule", "none"),
        **(extra or {}),
        "clean": run.choices.get("clean"),
        "n_detection_views": len(run.test_views),
        "timings_s": timings,
        "out": str(run.out_root),
    }
