"""Running one stage of a job: what every stage's Celery task (and the in-process runner of
``splatscan serve``) does. Fetch the job's state, download the stage's inputs, call the
stage's entry function through ``splatscan.pipeline.run_stage``, upload its outputs, write
progress and the result to the database, and name the next stage.

The state machine's guarantees:
- one attempt holds a stage (``stage_runs.owner``, taken under a row lock): a duplicate
  delivery while the holder's heartbeat is fresh waits (``StageBusy``), one whose holder
  went silent takes over, and after ``max_worker_losses`` dead holders the stage fails
  resumably instead of being redelivered forever;
- only the holder of a still-active job publishes, in the same transaction that ends the
  stage, so a stage that ends after a cancel or after the watchdog failed it changes
  nothing;
- a cancel stops the stage: progress calls raise at once, and a stage that does not report
  (native code) is ended by the guard thread after ``cancel_grace_s`` (process workers);
- a scan's files switch as a whole (``scanstore``): a crash mid-publish leaves the old set."""

from __future__ import annotations

import copy
import importlib.metadata
import json
import logging
import platform
import shutil
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError
from sqlalchemy.orm import Session, sessionmaker

from splatscan import pipeline, stages
from splatscan.errors import InputError
from splatscan.infra import edits, events, job_params, layout, scanstore
from splatscan.infra.db import Job, Scan, StageRun, utcnow
from splatscan.infra.jobs import ACTIVE, lock_job
from splatscan.infra.publish import Publication, publisher
from splatscan.infra.ranged import StoreVideo
from splatscan.infra.scrub import scrub_paths
from splatscan.infra.storage import Storage, TransientStorageError, get_tree
from splatscan.infra.watchdog import Heartbeat, as_utc, fail_run, resume_hint

log = logging.getLogger(__name__)

TRANSIENT_ERRORS = (TransientStorageError, OperationalError, InterfaceError, ConnectionError, TimeoutError)
PACKAGES = ("splatscan", "numpy", "scipy", "torch", "torchvision", "pycolmap", "gsplat", "transformers",
            "segment-anything", "hdbscan", "numba", "pycocotools", "opencv-python-headless")
LOCAL_ONLY = (scanstore.CACHE_INDEX,)  # a worker's bookkeeping in its scan copy, never published
# the result documents that name files: written with the worker's local paths, published without
PORTABLE_DOCUMENTS = ("codebook.json", "metrics.json", "checks.json", "changes.json", "register.json",
                      "design_check.json")


class JobCancelled(Exception):
    """The stage must stop: the job was cancelled or failed, or another attempt holds it."""


class StageBusy(Exception):
    """Another attempt holds this stage and is alive: try again in ``retry_in_s``."""

    def __init__(self, stage: str, job_id: str, retry_in_s: float):
        super().__init__(f"{stage} of job {job_id} is held by a live attempt; retry in {retry_in_s:.0f} s")
        self.retry_in_s = retry_in_s


@dataclass
class WorkerContext:
    sessions: sessionmaker
    storage: Storage
    work_dir: Path
    heartbeat_s: float = 30.0  # stage runs stamp heartbeat_at this often (splatscan.infra.watchdog)
    max_worker_losses: int = 3  # a stage whose worker died this many times fails (resumably)
    cancel_grace_s: float = 5.0  # a cancelled stage that does not stop by itself is ended after this
    hard_stop: bool = False  # process workers: end the process when a cancelled stage ignores it
    server_params: dict = field(default_factory=dict)  # stage -> parameters only the server sets (weights)
    announce_inventory: Callable[[str], object] | None = None  # a scan's current inventory changed

    @property
    def takeover_after_s(self) -> float:
        """A holder whose heartbeat is older than this is gone (it beats every heartbeat_s)."""
        return max(3.0 * self.heartbeat_s, 3.0)


@dataclass(frozen=True)
class Begun:
    run_id: int
    scan_id: str
    owner: str
    params: dict
    results_job: str | None  # whose results/ the stage reads (evaluation: the scan's inventory job)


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


def is_transient(exc: BaseException) -> bool:
    """Worth a retry: the store or the database did not answer. Constraint violations, bad
    data and SQL errors are deterministic: rerunning the stage gives the same error."""
    if isinstance(exc, DBAPIError):
        return bool(exc.connection_invalidated) or isinstance(exc, (OperationalError, InterfaceError))
    return isinstance(exc, TRANSIENT_ERRORS)


class _ProgressWriter:
    """Throttled progress into the stage run's row (only while this attempt holds it); raises
    JobCancelled as soon as the guard saw the job cancelled or the stage taken away."""

    def __init__(self, ctx: WorkerContext, begun: Begun, guard: Heartbeat, every_s: float = 1.0):
        self.ctx, self.begun, self.guard, self.every_s = ctx, begun, guard, every_s
        self.last = 0.0

    def __call__(self, fraction: float, message: str = "") -> None:
        if self.guard.stopped.is_set():
            raise JobCancelled(self.guard.reason)
        now = time.monotonic()
        if now - self.last < self.every_s and fraction < 1.0:
            return
        self.last = now
        with self.ctx.sessions.begin() as s:
            run = s.get(StageRun, self.begun.run_id)
            if run.owner == self.begun.owner:
                run.progress, run.message = float(min(max(fraction, 0.0), 1.0)), message[:500]
                events.progress(s, run)


def _lock(s: Session, job_id: str, stage: str) -> tuple[Job | None, StageRun | None]:
    """The job and its stage run, row-locked (job first, as the cancel route does)."""
    lock_job(s, job_id)
    job = s.scalar(select(Job).where(Job.id == job_id).with_for_update())
    if job is None:
        return None, None
    run = s.scalar(select(StageRun).where(StageRun.job_id == job_id, StageRun.stage == stage).with_for_update())
    return job, run


def _results_job(job: Job, scan: Scan, stage: str) -> str | None:
    """An evaluation reads the codebook result of its own job when the job ran one, else the
    scan's inventory job's."""
    if "results" not in stages.spec(stage).inputs:
        return None
    earlier = list(job.stages)[:list(job.stages).index(stage)]
    return job.id if "codebook" in earlier else scan.inventory_job_id


def _begin(ctx: WorkerContext, job_id: str, stage: str, task_id: str | None) -> Begun | None:
    """Take the stage for this attempt. None when there is nothing to do (the job is no
    longer active, the stage already ended, or it failed here after too many worker losses);
    raises StageBusy while another live attempt holds it."""
    with ctx.sessions.begin() as s:
        job, run = _lock(s, job_id, stage)
        if job is None:
            log.warning("job %s does not exist; dropping its %s task", job_id, stage)
            return None
        if run is None or job.status not in ACTIVE or run.status not in ("pending", "running"):
            return None
        if run.status == "running" and run.owner is not None:
            beat = as_utc(run.heartbeat_at or run.started_at)
            age = (utcnow() - beat).total_seconds() if beat else float("inf")
            if age < ctx.takeover_after_s:
                raise StageBusy(stage, job_id, ctx.takeover_after_s - age + 1.0)
            run.worker_losses = (run.worker_losses or 0) + 1
            log.warning("job %s stage %s: attempt %s went silent %.0f s ago (worker lost %d time(s))",
                        job_id, stage, run.attempts, age, run.worker_losses)
            if run.worker_losses >= ctx.max_worker_losses:
                fail_run(job, run, f"{stage} failed: its worker died {run.worker_losses} times in a row "
                                       f"(killed for memory? a crash in native code?), so it is not retried "
                                       f"again; {resume_hint(job, stage)}")
                return None
        owner = scanstore.new_token()
        run.status, run.attempts, run.task_id, run.owner = "running", run.attempts + 1, task_id, owner
        run.started_at = run.started_at or utcnow()
        run.heartbeat_at = utcnow()
        run.error = None
        if job.status == "queued":
            job.status, job.started_at = "running", utcnow()
        events.stage(s, job, run)
        scan = s.get(Scan, job.scan_id)
        return Begun(run.id, job.scan_id, owner, dict((job.params or {}).get(stage) or {}),
                     _results_job(job, scan, stage))


def _local_dirs(ctx: WorkerContext, scan_id: str, job_id: str) -> tuple[Path, Path]:
    base = layout.local_scan_dir(ctx.work_dir, scan_id)
    return base / "scan", base / "results" / job_id


def prune_deleted_scans(ctx: WorkerContext) -> list[str]:
    """Remove the local copies of scans that no longer exist (DELETE /v1/scans/{id} reaches
    only the store and the database; a worker on another machine keeps its cache until now).
    Best effort; returns the scan ids removed."""
    root = Path(ctx.work_dir) / "scans"
    local = [p.name for p in root.iterdir() if p.is_dir()] if root.is_dir() else []
    if not local:
        return []
    with ctx.sessions() as s:
        alive = set(s.scalars(select(Scan.id).where(Scan.id.in_(local))))
    gone = [sid for sid in local if sid not in alive]
    for sid in gone:
        shutil.rmtree(root / sid, ignore_errors=True)
        log.info("removed the local copy of deleted scan %s", sid)
    return gone


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    return {p.relative_to(root).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in root.rglob("*") if p.is_file() and p.name not in LOCAL_ONLY} if root.is_dir() else {}


def _fetch_video(ctx: WorkerContext, scan: Scan, scan_root: Path) -> StoreVideo:
    """The uploaded video as ingestion reads it: straight from the store, in ranges (no local
    copy: a worker's disk holds the frames only, its memory a few blocks of the video). Copies
    an older worker downloaded are removed."""
    if not scan.video_key:
        raise InputError(f"scan {scan.id} has no uploaded video to ingest")
    info = ctx.storage.stat(scan.video_key)
    if info is None:
        raise InputError(f"scan {scan.id}: its video {scan.video_key} is not in the object store; upload it again")
    shutil.rmtree(scan_root.parent / "source", ignore_errors=True)
    return StoreVideo(ctx.storage, scan.video_key, info.size)


def _verify_video(ctx: WorkerContext, scan: Scan, video: StoreVideo) -> None:
    """A checksum the upload claimed (a pre-signed or resumable upload) is checked against the
    SHA-256 computed while ingestion read the video: a mismatch fails the stage before it
    publishes; no claim records the one computed."""
    if getattr(scan, "video_verified", True):
        return
    actual = video.sha256()
    if scan.video_sha256 and scan.video_sha256 != actual:
        raise InputError(f"the uploaded video's SHA-256 is {actual}, the upload said {scan.video_sha256}: "
                         "the transfer was corrupted; upload the video again")
    with ctx.sessions.begin() as s:
        row = s.get(Scan, scan.id)
        row.video_sha256, row.video_verified = actual, True


def _fetch_inputs(ctx: WorkerContext, scan: Scan, begun: Begun, stage: str, scan_root: Path,
                  out_root: Path) -> StoreVideo | None:
    """Download what the stage's declaration names; returns the video's local path for a
    stage that takes it."""
    inputs = stages.spec(stage).inputs
    if "scan" in inputs:
        scanstore.fetch(ctx.storage, scan.id, scan_root)
    if "results" in inputs:
        if begun.results_job is None:
            raise InputError(f"scan {scan.id} has no codebook result to {stage}: run the codebook first")
        get_tree(ctx.storage, layout.result_prefix(scan.id, begun.results_job), out_root,
                 skip=(layout.RESULT_EXPORTS + "/",))  # the API's built exports are no stage's input
    if "video" in inputs:
        return _fetch_video(ctx, scan, scan_root)
    return None


def _clear_for_rerun(stage: str, scan_root: Path, out_root: Path) -> None:
    """A redelivered task starts from clean outputs (the declaration's ``clears``, and what its
    publisher rewrites whole)."""
    declared = stages.spec(stage)
    clears = declared.clears
    if "results" in clears and out_root.exists():
        shutil.rmtree(out_root)
    clear = publisher(declared).clear
    if clear is not None:
        clear(out_root)
    if "scan" in clears:
        for p in [p for p in scan_root.iterdir()] if scan_root.is_dir() else []:
            shutil.rmtree(p) if p.is_dir() else p.unlink()


def _make_portable(out_root: Path) -> None:
    """The result's documents name the worker's copies (``"result": "/var/lib/…/results/<job>"``)
    and installed files (a built-in rule set): rewritten in place before the upload as names
    relative to the scan or the result (``splatscan/infra/scrub.py``), so that no server path
    reaches the result archive or a response built from them."""
    for path in sorted(out_root.rglob("*.json")) if out_root.is_dir() else []:
        if path.name in PORTABLE_DOCUMENTS:
            doc = json.loads(path.read_text())
            portable = scrub_paths(doc)
            if portable != doc:
                tmp = path.with_name(path.name + ".tmp")
                tmp.write_text(json.dumps(portable, indent=1))
                tmp.replace(path)


def _stage_outputs(ctx: WorkerContext, begun: Begun, job_id: str, stage: str, scan_root: Path, out_root: Path,
                   before: dict, summary: dict) -> Callable[[Session], None]:
    """Upload what the stage made (invisible until the switch) and return the step that makes
    it visible, run inside the transaction that ends the stage."""
    scan_id = begun.scan_id
    _make_portable(out_root)
    now = _snapshot(scan_root)
    changed = {k for k, v in now.items() if before.get(k) != v}
    removed = set(before) - set(now)
    declared = stages.spec(stage)
    replace = "scan" in declared.clears
    staged = (scanstore.stage_files(ctx.storage, scan_id, scan_root, changed, removed=removed, replace=replace,
                                    token=begun.owner) if changed or removed or replace else None)
    record = publisher(declared).publish(Publication(ctx.storage, begun, job_id, declared, scan_root, out_root,
                                                     staged, summary))

    def commit(s: Session) -> None:
        if record is not None:
            record(s)
            s.flush()
        if staged is not None:
            scanstore.switch(ctx.storage, staged)
    return commit


def _fetch_baseline(ctx: WorkerContext, params: dict) -> dict:
    """Download the baseline scan and its result the comparison's params name; their local paths."""
    base_id, base_job = params.get("baseline_scan_id"), params.get("baseline_job_id")
    if not base_id or not base_job:
        raise InputError("the comparison stage needs baseline_scan_id and baseline_job_id "
                         "(start it with POST /v1/scans/{id}/comparisons)")
    base_scan, base_result = _local_dirs(ctx, base_id, base_job)
    scanstore.fetch(ctx.storage, base_id, base_scan)
    get_tree(ctx.storage, layout.result_prefix(base_id, base_job), base_result, skip=(layout.RESULT_EXPORTS + "/",))
    # the baseline as its inspectors corrected it: their labels, deletions and added assets carry forward
    base_result = edits.corrected_results(ctx.sessions, base_id, base_job, base_scan, base_result)
    return {"base_scan": str(base_scan), "base_result": str(base_result)}


def _fetch_design(ctx: WorkerContext, scan_id: str, folder: Path) -> str:
    """Download the scan's design model (``PUT /v1/scans/{id}/design``) under its uploaded name;
    its local path."""
    from splatscan.design import keys

    try:
        with ctx.storage.open(keys.description_key(scan_id)) as f:
            description = json.loads(f.read())
    except KeyError:
        raise InputError(f"scan {scan_id} has no design model: upload one with PUT /v1/scans/{scan_id}/design "
                         "(an IFC STEP file), then run the design_check stage") from None
    name = Path(str(description.get("filename") or keys.MODEL_NAME)).name
    if Path(name).suffix.lower() != ".ifc":
        name = keys.MODEL_NAME
    folder.mkdir(parents=True, exist_ok=True)
    local = folder / name
    ctx.storage.get_file(keys.model_key(scan_id), local)
    return str(local)


def _finish(ctx: WorkerContext, job_id: str, stage: str, begun: Begun, *, status: str, summary: dict | None = None,
            error: str | None = None, params: dict | None = None, commit=None) -> str | None:
    """End the stage, if this attempt still holds it and the job is still active (else the
    outcome is dropped: nothing published, nothing changed). Returns the next stage to
    enqueue (None at the end, on failure, or when dropped)."""
    with ctx.sessions.begin() as s:
        job, run = _lock(s, job_id, stage)
        if (job is None or run is None or run.owner != begun.owner or run.status != "running"
                or job.status not in ACTIVE):
            if job is not None and run is not None and job.status == "cancelled" and run.owner == begun.owner:
                run.status, run.owner, run.finished_at = "cancelled", None, utcnow()
                run.error = "cancelled by the user"
            log.warning("job %s stage %s: attempt ended (%s) after the stage was %s / the job %s; dropped",
                        job_id, stage, status, run.status if run else "gone", job.status if job else "gone")
            return None
        if commit is not None:
            commit(s)
        finished_at = utcnow()
        run.status, run.finished_at, run.owner = status, finished_at, None
        if run.started_at is not None:
            run.duration_s = (finished_at - as_utc(run.started_at)).total_seconds()
        run.error = error
        if summary is not None:
            run.summary, run.progress = summary, 1.0
            repro = copy.deepcopy(job.reproducibility or {})  # a new object, or the JSON change goes unseen
            repro.setdefault("stages", {})[run.stage] = {
                "params": params or {}, "seeds": _seeds(params or {}), "checkpoints": _checkpoints(summary),
                "packages": package_versions()}
            job.reproducibility = repro
        if status == "failed":
            fail_run(job, run, error or f"{stage} failed")
            return None
        events.stage(s, job, run)
        if status == "cancelled":
            return None
        order = list(job.stages)
        i = order.index(run.stage)
        if i + 1 < len(order):
            return order[i + 1]
        job.status, job.finished_at = "succeeded", utcnow()
        events.end(s, job)
        return None


def _release(ctx: WorkerContext, job_id: str, stage: str, begun: Begun, exc: BaseException) -> None:
    """A transient error: give the stage back (pending) so that the retry starts at once
    rather than waiting for this attempt's heartbeat to go stale. Best effort: the database
    may be what failed."""
    try:
        with ctx.sessions.begin() as s:
            job, run = _lock(s, job_id, stage)
            if run is not None and run.owner == begun.owner and run.status == "running":
                run.status, run.owner, run.heartbeat_at = "pending", None, utcnow()
                run.message = f"retrying after a transient error: {type(exc).__name__}: {exc}"[:500]
    except Exception as release_exc:
        log.warning("could not release %s of job %s: %s", stage, job_id, release_exc)


def fail_stage(ctx: WorkerContext, job_id: str, stage: str, message: str) -> None:
    """Mark a stage (and its job) failed: retries exhausted. A stage that already ended, or
    a job no longer active, is left as it is."""
    with ctx.sessions.begin() as s:
        job, run = _lock(s, job_id, stage)
        if job is not None and run is not None and job.status in ACTIVE and run.status in ("pending", "running"):
            fail_run(job, run, message)


def process_stage(ctx: WorkerContext, job_id: str, stage: str, task_id: str | None = None) -> str | None:
    """Run ``stage`` of job ``job_id``. Returns the next stage to enqueue, or None. Transient
    errors propagate (the caller retries), as does StageBusy (the caller retries later); any
    other error fails the job with its message."""
    begun = _begin(ctx, job_id, stage, task_id)
    if begun is None:
        return _next_if_done(ctx, job_id, stage)
    guard = Heartbeat(ctx.sessions, begun.run_id, ctx.heartbeat_s, owner=begun.owner, job_id=job_id,
                      grace_s=ctx.cancel_grace_s, hard_stop=ctx.hard_stop).start()
    try:
        with ctx.sessions() as s:
            scan = s.get(Scan, begun.scan_id)
            if scan is None:  # deleted since the stage was taken (its job with it): nothing to run or record
                raise JobCancelled("the scan was deleted")
            job_params.check_in_worker(s, scan, stage, begun.params)  # the job's params are not trusted either
        scan_root, out_root = _local_dirs(ctx, begun.scan_id, job_id)
        source = _fetch_inputs(ctx, scan, begun, stage, scan_root, out_root)
        if stage in edits.READS_CORRECTED and begun.results_job is not None:  # the inspectors' corrections
            out_root = edits.corrected_results(ctx.sessions, begun.scan_id, begun.results_job, scan_root, out_root)
        overrides = {**begun.params, **ctx.server_params.get(stage, {})}
        if "video" in stages.spec(stage).inputs:  # ingestion: the scan record names the scan and its classes
            overrides = {"name": scan.name, "classes": list(scan.classes), **overrides}
        if "baseline" in stages.spec(stage).inputs:  # the comparison: local copies of the baseline and its result
            overrides.update(_fetch_baseline(ctx, overrides))
        if "design" in stages.spec(stage).inputs:  # the design check: the scan's uploaded design model
            overrides["design"] = _fetch_design(ctx, begun.scan_id, out_root.parent / f"{job_id}.design")
        params = pipeline.make_params(stage, overrides)
        _clear_for_rerun(stage, scan_root, out_root)
        before = _snapshot(scan_root)
        progress = _ProgressWriter(ctx, begun, guard)
        summary = pipeline.run_stage(stage, scan_root=scan_root, out_root=out_root, params=params,
                                     source=source, progress=progress)
        if source is not None:
            _verify_video(ctx, scan, source)
        progress(1.0, "publishing")
        commit = _stage_outputs(ctx, begun, job_id, stage, scan_root, out_root, before, summary)
        nxt = _finish(ctx, job_id, stage, begun, status="succeeded", summary=summary,
                      params=pipeline.params_dict(params), commit=commit)
        if publisher(stages.spec(stage)).changes_inventory and ctx.announce_inventory is not None:
            ctx.announce_inventory(begun.scan_id)  # the API processes drop their cached "latest" inventory
        return nxt
    except JobCancelled as exc:
        return _finish(ctx, job_id, stage, begun, status="cancelled", error=str(exc) or "cancelled by the user")
    except Exception as exc:
        if is_transient(exc):
            _release(ctx, job_id, stage, begun, exc)
            raise
        log.error("job %s stage %s failed:\n%s", job_id, stage, traceback.format_exc())
        message = f"{stage} failed: {type(exc).__name__}: {exc}"
        return _finish(ctx, job_id, stage, begun, status="failed", error=message)
    finally:
        guard.stop()
        try:
            prune_deleted_scans(ctx)
        except Exception as exc:  # a cache: never worth failing a stage over
            log.warning("could not prune local copies of deleted scans: %s", exc)


def _next_if_done(ctx: WorkerContext, job_id: str, stage: str) -> str | None:
    """A redelivered message for a stage that already succeeded: pass the chain on, in case
    the first delivery died between finishing and enqueueing the next stage."""
    with ctx.sessions() as s:
        job = s.get(Job, job_id)
        if job is None or job.status not in ACTIVE:
            return None
        runs = {r.stage: r for r in job.stage_runs}
        if stage in runs and runs[stage].status == "succeeded":
            order = list(job.stages)
            i = order.index(stage)
            if i + 1 < len(order) and runs[order[i + 1]].status == "pending":
                return order[i + 1]
    return None


def make_context(settings, *, hard_stop: bool = True) -> WorkerContext:
    """A worker's database sessions, object store and local work folder, from ``settings``.
    ``hard_stop``: this process runs stages only (a Celery pool child, ``splatscan serve``'s
    worker child), so a cancelled stage that ignores the cancel may end the process."""
    from splatscan.infra.db import make_engine, make_session_factory
    from splatscan.infra.keys import announce_inventory_change
    from splatscan.infra.storage import make_storage

    engine = make_engine(settings.database_url, settings.database_schema)
    return WorkerContext(make_session_factory(engine), make_storage(settings), Path(settings.work_dir),
                         heartbeat_s=settings.heartbeat_s, max_worker_losses=settings.stage_max_worker_losses,
                         cancel_grace_s=settings.cancel_grace_s, hard_stop=hard_stop,
                         server_params={"detection": settings.detection.params()},
                         announce_inventory=lambda scan_id: announce_inventory_change(
                             settings.broker_url, settings.queue_prefix, scan_id))
