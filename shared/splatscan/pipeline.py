"""The stages chained in-process: the embedded mode's pipeline, and the one dispatcher the
workers call. Each stage is exactly its entry function (docs/CONVENTIONS.md); nothing here
re-implements stage logic.

The stages, their entry functions and call signatures are declared in ``splatscan.stages``.
"""

from __future__ import annotations

import dataclasses
import importlib
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene.scandir import ScanDir
from splatscan.stages import SPECS, STAGES, spec


def check_stage(stage: str) -> str:
    return spec(stage).name


def stages_between(first: str, last: str = "evaluation") -> list[str]:
    i, j = STAGES.index(check_stage(first)), STAGES.index(check_stage(last))
    if i > j:
        raise InputError(f"stage '{first}' comes after '{last}'")
    return list(STAGES[i:j + 1])


def _entry(stage: str):
    s = spec(stage)
    module, fn = s.entry.split(":")
    mod = importlib.import_module(module)
    return getattr(mod, fn), (getattr(mod, s.params) if s.params else None)


def make_params(stage: str, overrides: dict | None = None):
    """The stage's frozen params dataclass with ``overrides`` applied (None for evaluation)."""
    _, cls = _entry(stage)
    overrides = dict(overrides or {})
    if cls is None:
        if overrides:
            raise InputError(f"stage '{stage}' takes no parameters (got {sorted(overrides)})")
        return None
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise InputError(f"{stage} parameters: unknown {unknown}; known are {sorted(names)}")
    try:
        if hasattr(cls, "from_overrides"):  # the one override path of the codebook's parameters
            fixed = {k: overrides.pop(k) for k in ("method", "without") if k in overrides}
            base = cls.from_preset(overrides.pop("preset", "default"), **fixed)
            return cls.from_overrides(base, **overrides)
        return cls(**overrides)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{stage} parameters: {exc}") from exc


def params_dict(params) -> dict:
    if params is None:
        return {}
    return params.to_dict() if hasattr(params, "to_dict") else dataclasses.asdict(params)


def run_stage(stage: str, *, scan_root: Path, out_root: Path, params=None, source: Path | None = None,
              progress: ProgressFn = no_progress) -> dict:
    """Run one stage's entry function; returns its JSON-serialisable summary."""
    fn, _ = _entry(stage)
    if params is None or isinstance(params, dict):
        params = make_params(stage, params)
    scan_root, out_root = Path(scan_root), Path(out_root)
    signature = spec(stage).signature
    if signature == "source":
        if source is None:
            raise InputError(f"{stage} needs a source (a 360° video or a folder of frames)")
        result = fn(Path(source), scan_root, params, progress)
    elif signature == "scan":
        result = fn(scan_root, params, progress)
    elif signature == "scan_out":
        result = fn(scan_root, out_root, params, progress)
    else:
        result = fn(scan_root, out_root, progress)
    return dict(result or {})


def first_missing_stage(scan_root: Path) -> str:
    """Where a scan directory's pipeline resumes: the first stage whose outputs are missing
    (the first without an outputs test always runs)."""
    scan_root = Path(scan_root)
    for s in SPECS:
        if s.done is None or not s.done(scan_root):
            return s.name
    return STAGES[-1]


@dataclass(frozen=True)
class StageOutcome:
    stage: str
    seconds: float
    summary: dict


def run_pipeline(scan_root: Path, out_root: Path, *, source: Path | None = None, first: str | None = None,
                 last: str = "evaluation", params: dict[str, dict] | None = None,
                 progress_for: Callable[[str], ProgressFn] = lambda stage: no_progress) -> list[StageOutcome]:
    """Chain the stages ``first``..``last`` in this process. ``first`` defaults to ingestion
    when ``source`` is given, else to the first stage whose outputs are missing. Evaluation
    runs only when the scan has ground truth (gt/objects.json)."""
    scan_root, out_root = Path(scan_root), Path(out_root)
    first = first or ("ingestion" if source is not None else first_missing_stage(scan_root))
    params = params or {}
    unknown = sorted(set(params) - set(STAGES))
    if unknown:
        raise InputError(f"parameters for unknown stage(s) {unknown}; stages are {list(STAGES)}")
    outcomes = []
    for stage in stages_between(first, last):
        if stage == "evaluation" and not ScanDir(scan_root).has_gt:
            break
        t0 = time.perf_counter()
        summary = run_stage(stage, scan_root=scan_root, out_root=out_root, params=params.get(stage),
                            source=source, progress=progress_for(stage))
        outcomes.append(StageOutcome(stage, time.perf_counter() - t0, summary))
    return outcomes
