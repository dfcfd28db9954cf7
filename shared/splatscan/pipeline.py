"""The stages chained in-process: the embedded mode's pipeline, and the one dispatcher the
workers call. Each stage is exactly its entry function (docs/CONVENTIONS.md); nothing here
re-implements stage logic.

The stages, their entry functions and call signatures are declared in ``splatscan.stages``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import json
import time
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from splatscan.capture.sources import StreamedVideo, is_streamed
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


def params_problems(params: dict) -> list[tuple[str, str]]:
    """What the stages would refuse in a job's per-stage ``params`` ({stage: {name: value}}),
    found when the job is submitted rather than when each stage starts: [(dotted field, message)],
    empty when every value is one ``make_params`` takes and its ``check()`` (where the class has
    one) passes. Values are JSON: each must have its field's type (a class that converts
    strings itself, the codebook's, also gets strings). The classes come from the stages' entry
    modules, none of which imports torch at import time (the API has none;
    tests/services/test_problems.py holds them to it)."""
    problems: list[tuple[str, str]] = []
    for stage, overrides in params.items():
        if stage not in STAGES:
            problems.append((stage, f"unknown stage; stages are {', '.join(STAGES)}"))
            continue
        if not isinstance(overrides, dict):
            problems.append((stage, "expected an object of parameter names and values"))
            continue
        _, cls = _entry(stage)
        if cls is None:
            if overrides:
                problems.append((stage, f"stage '{stage}' takes no parameters"))
            continue
        hints = typing.get_type_hints(cls)
        fields = [f.name for f in dataclasses.fields(cls)]
        converts_strings = hasattr(cls, "from_overrides")
        typed = {}
        for key, value in overrides.items():
            if key not in hints or key not in fields:
                problems.append((f"{stage}.{key}", f"unknown parameter; known are {', '.join(sorted(fields))}"))
            elif (msg := _type_problem(hints[key], value)) and not (converts_strings and isinstance(value, str)):
                problems.append((f"{stage}.{key}", msg))
            else:
                typed[key] = value
        if typed and (msg := _value_problem(stage, typed)):
            # name each parameter refused on its own; when none is, the combination is refused
            singly = [(f"{stage}.{k}", m) for k, v in typed.items() if (m := _value_problem(stage, {k: v}))]
            problems += singly or [(stage, msg)]
    return problems


def _value_problem(stage: str, overrides: dict) -> str | None:
    try:
        p = make_params(stage, overrides)
        if hasattr(p, "check"):
            p.check()
    except (InputError, TypeError, ValueError) as exc:
        return str(exc).removeprefix(f"{stage} parameters: ")
    return None


@functools.lru_cache(maxsize=256)
def _adapter(hint):
    import pydantic  # the API's dependency (its only caller), not the library's

    return pydantic.TypeAdapter(hint)


def _type_problem(hint, value) -> str | None:
    """Why JSON ``value`` is not of type ``hint`` (strictly: "3" is no int, true no number), or None."""
    import pydantic

    try:
        _adapter(hint).validate_json(json.dumps(value), strict=True)
    except pydantic.ValidationError as exc:
        return "; ".join(e["msg"] for e in exc.errors(include_url=False)) + f" (got {json.dumps(value)[:100]})"
    except (TypeError, ValueError):
        return "not a JSON value"
    return None


def params_dict(params) -> dict:
    if params is None:
        return {}
    return params.to_dict() if hasattr(params, "to_dict") else dataclasses.asdict(params)


def run_stage(stage: str, *, scan_root: Path, out_root: Path, params=None, source: Path | StreamedVideo | None = None,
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
        result = fn(source if is_streamed(source) else Path(typing.cast(Path, source)), scan_root, params, progress)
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
