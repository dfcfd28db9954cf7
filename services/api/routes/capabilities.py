"""What a job can be on this server, for the web app's job dialog (docs/web.md):

- ``GET /v1/capabilities``: which detectors this server can run (OWLv2 + SAM only with its
  weights configured), which stage queues have a worker listening, whether a GPU worker
  (the reconstruction and detection services) is registered;
- ``GET /v1/job-params``: every stage's parameters (name, type, default, what it does), read
  from the stages' parameter classes, so a new parameter appears in the dialog by itself;
- ``GET /v1/scans/{id}/job-options``: the stages a job on that scan can start at, given what the
  scan holds, and where a job without ``from_stage`` would start;
- ``GET /v1/export-formats``: the formats of ``GET /v1/scans/{id}/exports/{format}`` (the web app's
  downloads), read from ``splatscan.register.exports.FORMATS``.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import threading
import time
import typing
from functools import lru_cache

from fastapi import APIRouter, Request

from services.api.deps import CurrentOrg, ScanDep, SettingsDep
from splatscan import pipeline
from splatscan.errors import InputError
from splatscan.infra import jobs as job_ops
from splatscan.infra.job_params import CHECKED_FIELDS
from splatscan.infra.queue import CeleryEnqueuer, queue_name
from splatscan.stages import SPECS, STAGES

router = APIRouter(tags=["jobs"])
REFUSED_KINDS = ("server_setting", "server_file", "worker_filled")
GPU_STAGES = tuple(s.name for s in SPECS if s.worker.gpu)  # their workers run on the CUDA image
_WORKERS_TTL_S = 15.0
_workers_lock = threading.Lock()
_workers_seen: dict[str, tuple[float, dict]] = {}


def _field_help(cls) -> dict[str, str]:
    """Each field's comment in the class's source: its docstring line below it, else the
    ``# …`` comment on its line (the parameter classes use both)."""
    try:
        lines = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):
        return {}
    found: dict[str, str] = {}
    for i, line in enumerate(lines):
        m = re.match(r"\s+(\w+)\s*:\s*[^=#]+(?:=[^#]*)?(?:#\s*(.*))?$", line)
        if not m or m.group(1) in found:
            continue
        text = _docstring_at(lines, i + 1) or m.group(2)
        if text:
            found[m.group(1)] = text.strip()
    return found


def _docstring_at(lines: list[str], i: int) -> str | None:
    """The attribute docstring starting at line ``i`` (one line or several), joined; else None."""
    if i >= len(lines) or not lines[i].strip().startswith('"""'):
        return None
    text = lines[i].strip()[3:]
    while '"""' not in text and i + 1 < len(lines):
        i += 1
        text += " " + lines[i].strip()
    return " ".join(text.split('"""', 1)[0].split()) or None


def _json_default(value):
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (list, tuple)) and all(isinstance(v, (bool, int, float, str)) for v in value):
        return list(value)
    return None  # a default the dialog cannot show as a value (a nested object): left to the server


def _type_of(kind) -> dict:
    """{"type": a JSON-ish name (int, float, str, bool, choice, or the annotation), "choices"?}."""
    if typing.get_origin(kind) is typing.Literal:
        return {"type": "choice", "choices": list(typing.get_args(kind))}
    if kind in (int, float, str, bool):
        return {"type": kind.__name__}
    return {"type": str(kind).replace("typing.", "").replace("NoneType", "None")}


@lru_cache(maxsize=1)
def stage_params() -> dict:
    """{stage: [{name, type, default, help}]} from the stages' parameter classes."""
    out = {}
    for stage in STAGES:
        _, cls = pipeline._entry(stage)
        if cls is None:
            out[stage] = []
            continue
        hints, helps = typing.get_type_hints(cls), _field_help(cls)
        fields = []
        for f in dataclasses.fields(cls):
            if f.name.startswith("_") or not f.init:
                continue
            default = f.default if f.default is not dataclasses.MISSING else (
                f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
            fields.append({"name": f.name, **_type_of(hints.get(f.name, f.type)), "default": _json_default(default),
                           "help": helps.get(f.name, ""),
                           # model weights, server files, ids the worker fills in: refused in a job (job_params)
                           "submittable": CHECKED_FIELDS.get((stage, f.name)) not in REFUSED_KINDS})
        out[stage] = fields
    return out


def _listening_queues(enqueuer) -> dict | None:
    """{queue: True} for the queues a Celery worker consumes (asked at most every 15 s), None
    where the server does not use Celery workers."""
    if not isinstance(enqueuer, CeleryEnqueuer):
        return None
    now = time.monotonic()
    with _workers_lock:
        seen = _workers_seen.get(enqueuer.prefix)
        if seen and now - seen[0] < _WORKERS_TTL_S:
            return seen[1]
    try:
        replies = enqueuer.app.control.inspect(timeout=0.5).active_queues() or {}
    except Exception:  # noqa: BLE001 - no broker: no worker known
        replies = {}
    queues = {q["name"]: True for qs in replies.values() for q in qs}
    with _workers_lock:
        _workers_seen[enqueuer.prefix] = (now, queues)
    return queues


@router.get("/export-formats", summary="The export formats of GET /v1/scans/{id}/exports/{format}")
def export_formats(org: CurrentOrg):
    """Each format: ``name`` (the path's ``{format}``), ``title``, the download's ``media_type`` and
    ``file_suffix``, whether it is a ``folder`` (served as a .zip), whether it ``carries_changes``
    of a re-scan, and what a result ``needs`` for it: an ``inventory`` or a ``register``."""
    from services.api.routes.assets import export_listing

    return {"formats": export_listing()}


@router.get("/capabilities", summary="What this server can run: detectors with their weights, stage workers, "
                                     "a GPU worker")
def capabilities(org: CurrentOrg, settings: SettingsDep, request: Request):
    missing = settings.detection.missing()
    detectors = [
        {"name": "owlv2-sam", "available": not missing,
         "why": "" if not missing else f"no model weights on this server: {' and '.join(missing)} unset "
                                       "(docs/detection.md)"},
        {"name": "simulated", "available": True,
         "why": "the scan's ground-truth masks (gt/): synthetic scans only"}]
    enqueuer = request.app.state.enqueuer
    queues = _listening_queues(enqueuer)
    prefix = getattr(enqueuer, "prefix", "")
    if queues is None:
        workers = {"known": False, "stages": None, "gpu": None,
                   "note": "this server runs the stages itself (no separate workers to ask)"}
    else:
        stages = {s: queue_name(s, prefix) in queues for s in STAGES}
        workers = {"known": True, "stages": stages, "gpu": any(stages[s] for s in GPU_STAGES),
                   "note": "" if queues else "no worker answered"}
    return {"detectors": detectors, "default_detector": "owlv2-sam", "workers": workers}


@router.get("/job-params", summary="Every stage's parameters: name, type, default and what it does")
def job_params(org: CurrentOrg):
    return {"stages": [{"name": s, "params": stage_params()[s]} for s in STAGES]}


@router.get("/scans/{scan_id}/job-options", summary="Where a job on this scan can start, given what it holds")
def job_options(scan: ScanDep):
    starts = []
    for stage in STAGES:
        try:
            runs = job_ops.plan_stages(scan, stage, None)
            starts.append({"stage": stage, "possible": True, "runs": runs, "why": ""})
        except InputError as exc:
            starts.append({"stage": stage, "possible": False, "runs": [], "why": str(exc)})
    try:
        default = job_ops.plan_stages(scan, None, None)
    except InputError as exc:
        default, why = [], str(exc)
    else:
        why = ""
    return {"scan_id": scan.id, "default": default, "default_why": why, "starts": starts,
            "holds": {"video": scan.video_key is not None, "reconstruction": scan.has_reconstruction,
                      "masks": scan.has_masks, "ground_truth": scan.has_gt,
                      "inventory": scan.inventory_job_id is not None}}
