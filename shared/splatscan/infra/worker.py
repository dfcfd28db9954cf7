"""Running one stage of a job: what every stage's Celery task (and the in-process runner of
``splatscan serve``) does. Fetch the job's state, download the stage's inputs, call the
stage's entry function through ``splatscan.pipeline.run_stage``, upload its outputs, write
progress and the result to the database, and name the next stage."""

from __future__ import annotations

import copy
import importlib.metadata
import logging
import platform
import shutil
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy.exc import DBAPIError, OperationalError
from sqlalchemy.orm import sessionmaker

from splatscan import inventory, pipeline, stages
from splatscan.errors import InputError
from splatscan.infra import layout, records
from splatscan.infra.db import Job, Scan, StageRun, utcnow
from splatscan.infra.storage import Storage, TransientStorageError, get_tree, put_tree
from splatscan.infra.watchdog import Heartbeat

log = logging.getLogger(__name__)

TRANSIENT_ERRORS = (TransientStorageError, OperationalError, ConnectionError, TimeoutError)
PACKAGES = ("splatscan", "numpy", "scipy", "torch", "torchvision", "pycolmap", "gsplat", "transformers",
            "segment-anything", "hdbscan", "numba", "pycocotools", "opencv-python-headless")


class JobCancelled(Exception):
    pass


@dataclass
class WorkerContext:
    sessions: sessionmaker
    storage: Storage
    work_dir: Path
    heartbeat_s: float = 30.0  # stage runs stamp heartbeat_at this often (splatscan.infra.watchdog)


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for p in PACKAGES:
        try:
            out[p] = importlib.metadata.version(p)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


def _seeds(params: dict) -> dict:
    return {k: v for k, v in params.items() if "seed" in k}


def _checkpoints(summary: dict) -> dict:
    for key in ("checkpoints", "checkpoint_sha256", "models"):
        if isinstance(summary.get(key), dict):
            return summary[key]
    return {}


class _ProgressWriter:
    """Throttled progress into the stage run's row; raises JobCancelled once the job is."""

    def __init__(self, ctx: WorkerContext, run_id: int, job_id: str, every_s: float = 0.5):
        self.ctx, self.run_id, self.job_id, self.every_s = ctx, run_id, job_id, every_s
        self.last = 0.0

    def __call__(self, fraction: float, message: str = "") -> None:
        now = time.monotonic()
        if now - self.last < self.every_s and fraction < 1.0:
            return
        self.last = now
        with self.ctx.sessions.begin() as s:
            run = s.get(StageRun, self.run_id)
            run.progress, run.message = float(min(max(fraction, 0.0), 1.0)), message[:500]
            if s.get(Job, self.job_id).status == "cancelled":
                raise JobCancelled()


def _begin(ctx: WorkerContext, job_id: str, stage: str, task_id: str | None):
    """Mark the stage running. Returns (run id, scan id, params) or None when there is nothing
    to do (the job was cancelled or failed, or a redelivered message for a finished stage)."""
    with ctx.sessions.begin() as s:
        job = s.get(Job, job_id)
        if job is None:
            log.warning("job %s does not exist; dropping its %s task", job_id, stage)
            return None
        run = next((r for r in job.stage_runs if r.stage == stage), None)
        if run is None or job.status in ("cancelled", "failed") or run.status in ("succeeded", "cancelled"):
            if run is not None and job.status == "cancelled" and run.status in ("pending", "running"):
                run.status = "cancelled"
            return None
        run.status, run.attempts, run.task_id = "running", run.attempts + 1, task_id
        run.started_at = run.started_at or utcnow()
        run.error = None
        if job.status == "queued":
            job.status, job.started_at = "running", utcnow()
        return run.id, job.scan_id, dict((job.params or {}).get(stage) or {})


def _local_dirs(ctx: WorkerContext, scan_id: str, job_id: str) -> tuple[Path, Path]:
    base = Path(ctx.work_dir) / "scans" / scan_id
    return base / "scan", base / "results" / job_id


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    return {p.relative_to(root).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in root.rglob("*") if p.is_file()} if root.is_dir() else {}


def _fetch_inputs(ctx: WorkerContext, scan: Scan, job_id: str, stage: str, scan_root: Path,
                  out_root: Path) -> Path | None:
    """Download what the stage's declaration names; returns the video's local path for a
    stage that takes it."""
    inputs = stages.spec(stage).inputs
    if "scan" in inputs:
        get_tree(ctx.storage, layout.scan_prefix(scan.id), scan_root)
    if "results" in inputs:
        get_tree(ctx.storage, layout.result_prefix(scan.id, job_id), out_root)
    if "video" in inputs:
        if not scan.video_key:
            raise InputError(f"scan {scan.id} has no uploaded video to ingest")
        source = scan_root.parent / "source" / Path(scan.video_key).name
        if not source.is_file():
            ctx.storage.get_file(scan.video_key, source)
        return source
    return None


def _clear_for_rerun(ctx: WorkerContext, scan_id: str, stage: str, scan_root: Path, out_root: Path) -> None:
    """A redelivered task starts from clean outputs (the declaration's ``clears``)."""
    clears = stages.spec(stage).clears
    if "results" in clears and out_root.exists():
        shutil.rmtree(out_root)
    if "masks" in clears and (scan_root / "masks").exists():
        # masks a killed attempt left in this worker's cache were never published: keep
        # only the store's (they may be a finished earlier detection's)
        shutil.rmtree(scan_root / "masks")
        get_tree(ctx.storage, f"{layout.scan_prefix(scan_id)}/masks", scan_root / "masks")
    if "scan" in clears:
        for p in [p for p in scan_root.iterdir()] if scan_root.is_dir() else []:
            shutil.rmtree(p) if p.is_dir() else p.unlink()


def _publish(ctx: WorkerContext, scan_id: str, job_id: str, stage: str, scan_root: Path, out_root: Path,
             before: dict, summary: dict) -> None:
    """Upload the scan files the stage changed, then its declared publish step."""
    changed = {k for k, v in _snapshot(scan_root).items() if before.get(k) != v}
    put_tree(ctx.storage, layout.scan_prefix(scan_id), scan_root, only=changed)
    declared = stages.spec(stage)
    if declared.publish == "inventory":
        from splatscan.scene import ScanDir

        scan_dir = ScanDir(scan_root)
        assets = inventory.read_inventory(out_root)
        thumbs = inventory.write_thumbnails(scan_dir, out_root, assets)
        put_tree(ctx.storage, layout.result_prefix(scan_id, job_id), out_root)
        prefix = layout.result_prefix(scan_id, job_id)
        views = [(v, c.width, c.height, f"{layout.scan_prefix(scan_id)}/images/{c.image_name}"
                  if c.image_name and (scan_root / "images" / c.image_name).is_file() else None)
                 for v, c in scan_dir.cameras.items()]
        with ctx.sessions.begin() as s:
            records.replace_views(s, scan_id, views)
            records.replace_inventory(s, scan_id, job_id, assets,
                                      {i: f"{prefix}/thumbnails/{p.name}" for i, p in thumbs.items()})
    elif declared.publish == "evaluation":
        put_tree(ctx.storage, layout.result_prefix(scan_id, job_id), out_root)
        with ctx.sessions.begin() as s:
            records.record_evaluation(s, scan_id, job_id, summary)
    elif declared.publish == "scan_flags":
        with ctx.sessions.begin() as s:
            setattr(s.get(Scan, scan_id), declared.scan_flag, True)


def _finish(ctx: WorkerContext, job_id: str, run_id: int, *, status: str, summary: dict | None = None,
            error: str | None = None, params: dict | None = None) -> str | None:
    """Record the stage's end; returns the next stage to enqueue (None at the end or on failure)."""
    with ctx.sessions.begin() as s:
        job, run = s.get(Job, job_id), s.get(StageRun, run_id)
        run.status, run.finished_at = status, utcnow()
        if run.started_at is not None:
            started = run.started_at if run.started_at.tzinfo else run.started_at.replace(tzinfo=utcnow().tzinfo)
            run.duration_s = (run.finished_at - started).total_seconds()
        run.error = error
        if summary is not None:
            run.summary, run.progress = summary, 1.0
            repro = copy.deepcopy(job.reproducibility or {})  # a new object, or the JSON change goes unseen
            repro.setdefault("stages", {})[run.stage] = {
                "params": params or {}, "seeds": _seeds(params or {}), "checkpoints": _checkpoints(summary),
                "packages": package_versions(), "host": platform.node()}
            job.reproducibility = repro
        if status == "failed":
            job.status, job.error, job.finished_at = "failed", error, utcnow()
            for r in job.stage_runs:
                if r.status == "pending":
                    r.status = "skipped"
            return None
        if status == "cancelled":
            return None
        stages = list(job.stages)
        i = stages.index(run.stage)
        if i + 1 < len(stages):
            return stages[i + 1]
        job.status, job.finished_at = "succeeded", utcnow()
        return None


def fail_stage(ctx: WorkerContext, job_id: str, stage: str, message: str) -> None:
    """Mark a stage (and its job) failed: a deterministic error, or retries exhausted."""
    with ctx.sessions.begin() as s:
        job = s.get(Job, job_id)
        run = next((r for r in job.stage_runs if r.stage == stage), None) if job else None
        run_id = run.id if run else None
    if run_id is not None:
        _finish(ctx, job_id, run_id, status="failed", error=message)


def process_stage(ctx: WorkerContext, job_id: str, stage: str, task_id: str | None = None) -> str | None:
    """Run ``stage`` of job ``job_id``. Returns the next stage to enqueue, or None. Transient
    errors propagate (the caller retries); any other error fails the job with its message."""
    begun = _begin(ctx, job_id, stage, task_id)
    if begun is None:
        return _next_if_done(ctx, job_id, stage)
    run_id, scan_id, overrides = begun
    heartbeat = Heartbeat(ctx.sessions, run_id, ctx.heartbeat_s).start()
    try:
        with ctx.sessions() as s:
            scan = s.get(Scan, scan_id)
        scan_root, out_root = _local_dirs(ctx, scan_id, job_id)
        source = _fetch_inputs(ctx, scan, job_id, stage, scan_root, out_root)
        if "video" in stages.spec(stage).inputs:  # ingestion: the scan record names the scan and its classes
            overrides = {"name": scan.name, "classes": list(scan.classes), **overrides}
        params = pipeline.make_params(stage, overrides)
        _clear_for_rerun(ctx, scan_id, stage, scan_root, out_root)
        before = _snapshot(scan_root)
        summary = pipeline.run_stage(stage, scan_root=scan_root, out_root=out_root, params=params,
                                     source=source, progress=_ProgressWriter(ctx, run_id, job_id))
        _publish(ctx, scan_id, job_id, stage, scan_root, out_root, before, summary)
        return _finish(ctx, job_id, run_id, status="succeeded", summary=summary,
                       params=pipeline.params_dict(params))
    except JobCancelled:
        return _finish(ctx, job_id, run_id, status="cancelled", error="cancelled by the user")
    except TRANSIENT_ERRORS:
        raise
    except DBAPIError:
        raise
    except Exception as exc:  # deterministic: fail the job with a readable message
        log.error("job %s stage %s failed:\n%s", job_id, stage, traceback.format_exc())
        message = f"{stage} failed: {type(exc).__name__}: {exc}"
        return _finish(ctx, job_id, run_id, status="failed", error=message)
    finally:
        heartbeat.stop()


def _next_if_done(ctx: WorkerContext, job_id: str, stage: str) -> str | None:
    """A redelivered message for a stage that already succeeded: pass the chain on, in case
    the first delivery died between finishing and enqueueing the next stage."""
    with ctx.sessions() as s:
        job = s.get(Job, job_id)
        if job is None or job.status in ("cancelled", "failed", "succeeded"):
            return None
        runs = {r.stage: r for r in job.stage_runs}
        if stage in runs and runs[stage].status == "succeeded":
            stages = list(job.stages)
            i = stages.index(stage)
            if i + 1 < len(stages) and runs[stages[i + 1]].status == "pending":
                return stages[i + 1]
    return None


def make_context(settings) -> WorkerContext:
    """A worker's database sessions, object store and local work folder, from ``settings``."""
    from splatscan.infra.db import make_engine, make_session_factory
    from splatscan.infra.storage import make_storage

    engine = make_engine(settings.database_url, settings.database_schema)
    return WorkerContext(make_session_factory(engine), make_storage(settings), Path(settings.work_dir),
                         heartbeat_s=getattr(settings, "heartbeat_s", 30.0))
