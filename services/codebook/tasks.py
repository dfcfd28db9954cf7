"""The codebook stage's Celery tasks: ``splatscan.stage.codebook``. For a sharded codebook
(``shards`` != 1, docs/shards.md) that task sends a chord instead of running the stage: the
shards (``splatscan.codebook.shard``), a group on the codebook queue that any codebook worker
takes from, each uploading its masks after 2A and the depth it rendered under
``scans/<scan>/results/<job>/shards/<k>/``; and the callback ``splatscan.codebook.merge``,
which runs the stage as every stage runs (``process_stage``: it holds, publishes and chains
it) with the shards' results in place of the local process pool.

A shard task is idempotent and cheap to repeat: a finished shard leaves ``done.json`` (its
inputs and summary) after everything it uploaded, and a redelivered task for the same inputs
returns that summary without fetching or computing anything (docs/shards.md: the broker
redelivers a task still unacknowledged after the visibility timeout)."""

from __future__ import annotations

import io
import json
import logging
import os
import tempfile
from pathlib import Path

from celery import chord, group

from services.worker import StageTask, context, stage_task
from splatscan import pipeline
from splatscan.codebook.shard_merge import PROCESSES_ENV, use_runner
from splatscan.codebook.shards import MEMORY_ENV, max_worker_memory_gib, resolve_k, run_shard, stations
from splatscan.errors import InputError, SplatScanError
from splatscan.infra import layout, scanstore
from splatscan.infra.db import Job
from splatscan.infra.jobs import ACTIVE
from splatscan.infra.queue import SHARD_TASKS, CeleryEnqueuer, celery_app, queue_name
from splatscan.infra.settings import get_settings
from splatscan.infra.worker import TRANSIENT_ERRORS, StageBusy, fail_stage, process_stage
from splatscan.scene import ScanDir

SHARD_TASK, MERGE_TASK = SHARD_TASKS
DONE_FILE = "done.json"  # a finished shard's inputs and summary, written after its files
log = logging.getLogger(__name__)
settings = get_settings()
for _var, _value in ((MEMORY_ENV, settings.codebook.max_worker_memory),
                      (PROCESSES_ENV, settings.codebook.shard_processes)):
    if _value is not None:  # the library reads the variables; a .env file sets only the settings
        os.environ.setdefault(_var, str(_value))


def _job(job_id: str) -> tuple[str, dict, str] | None:
    """(scan id, the job's codebook parameters, the codebook stage's status), None when the job
    is gone or no longer active."""
    with context().sessions() as s:
        job = s.get(Job, job_id)
        if job is None or job.status not in ACTIVE:
            return None
        run = next((r for r in job.stage_runs if r.stage == "codebook"), None)
        return job.scan_id, dict((job.params or {}).get("codebook") or {}), run.status if run else "missing"


def _scan_root(scan_id: str) -> Path:
    return Path(context().work_dir) / "scans" / scan_id / "scan"


def _shard_prefix(scan_id: str, job_id: str) -> str:
    return f"{layout.result_prefix(scan_id, job_id)}/shards"


def _n_shards(scan_id: str, params) -> int:
    """``params.shards`` resolved against the scan's view count (its cameras only are fetched);
    1 when the scan has fewer camera positions, for ``run_codebook`` to refuse readably."""
    root = _scan_root(scan_id)
    for under in ("scan.json", "sparse/"):
        scanstore.fetch(context().storage, scan_id, root, under=under)
    scan = ScanDir(root)
    k = resolve_k(params.shards, len(scan.cameras), max_worker_memory_gib())
    return k if k <= len(stations(scan)) else 1


def shard_inputs(scan_id: str, job_id: str, k: int, n_shards: int, params) -> dict:
    """What a shard's partial depends on (JSON-normalised, so that a stored copy compares equal)."""
    return json.loads(json.dumps({"scan": scan_id, "job": job_id, "shard": k, "n_shards": n_shards,
                                  "params": params.to_dict()}, sort_keys=True))


def finished_shard(storage, prefix: str, inputs: dict) -> dict | None:
    """The summary a finished run of this shard left under ``prefix`` for the same ``inputs``,
    None when there is none (not finished, other inputs, or one of its files missing)."""
    if storage.stat(f"{prefix}/{DONE_FILE}") is None:
        return None
    with storage.open(f"{prefix}/{DONE_FILE}") as fh:
        try:
            doc = json.load(fh)
        except ValueError:  # a torn or foreign file: run the shard again
            return None
    if not isinstance(doc, dict) or doc.get("inputs") != inputs or not isinstance(doc.get("summary"), dict):
        return None
    summary = doc["summary"]
    files = ["partial.npz"] + [f"scan/{rel}" for rel in summary.get("depth_files", [])]
    if any(storage.stat(f"{prefix}/{rel}") is None for rel in files):
        return None
    return summary


def record_finished_shard(storage, prefix: str, inputs: dict, summary: dict) -> None:
    """``done.json``: written last, so that its presence means every file it names is stored."""
    data = json.dumps({"inputs": inputs, "summary": summary}).encode()
    storage.put_stream(f"{prefix}/{DONE_FILE}", io.BytesIO(data), len(data))


def dispatch_shards(task, job_id: str) -> bool:
    """The stage task's first step: for a pending sharded codebook, send the chord and return
    True. Anything it cannot decide (a bad parameter, a scan whose cameras do not read) is left
    to ``process_stage``, which fails the stage with the same message the library gives."""
    info = _job(job_id)
    if info is None or info[2] != "pending":
        return False
    scan_id, overrides, _ = info
    try:
        params = pipeline.make_params("codebook", overrides)
        if params.shards == 1:
            return False
        k = _n_shards(scan_id, params)
    except SplatScanError:
        return False
    if k == 1:  # unsharded after all, or an error process_stage reports
        return False
    q = queue_name("codebook", settings.queue_prefix)
    header = group(celery_app.signature(SHARD_TASK, args=[job_id, i, k], queue=q, task_id=f"{job_id}-codebook-shard{i}")
                   for i in range(k))
    chord(header)(celery_app.signature(MERGE_TASK, args=[job_id, k], queue=q, task_id=f"{job_id}-codebook-merge"))
    return True


run_codebook = stage_task("codebook", dispatch=dispatch_shards)

_retrying = dict(bind=True, base=StageTask, acks_late=True, reject_on_worker_lost=True, autoretry_for=TRANSIENT_ERRORS,
                 retry_backoff=5, retry_backoff_max=600, retry_jitter=True, max_retries=settings.task_max_retries)


@celery_app.task(name=SHARD_TASK, ignore_result=False, **_retrying)
def run_codebook_shard(self, job_id: str, k: int, n_shards: int) -> dict:
    """Shard ``k``: its masks after 2A and the depth it rendered, uploaded for the merge; a
    redelivery of a finished shard returns the stored summary, computing nothing."""
    info = _job(job_id)
    if info is None:
        return {"shard": k, "skipped": "the job is no longer active"}
    scan_id, overrides, _ = info
    ctx = context()
    try:
        params = pipeline.make_params("codebook", overrides)
        prefix = f"{_shard_prefix(scan_id, job_id)}/{k}"
        inputs = shard_inputs(scan_id, job_id, k, n_shards, params)
        done = finished_shard(ctx.storage, prefix, inputs)
        if done is not None:  # delivered again (the broker's visibility timeout): nothing to redo
            log.info("shard %d of %d of job %s: finished before, its stored partial reused", k + 1, n_shards, job_id)
            return done
        root = _scan_root(scan_id)
        scanstore.fetch(ctx.storage, scan_id, root)
        with tempfile.TemporaryDirectory(prefix="splatscan-shard-") as work:
            summary = run_shard(root, work, params, k, None, n_shards=n_shards)
            ctx.storage.put_file(f"{prefix}/partial.npz", Path(summary.pop("partial")))
        for rel in summary["depth_files"]:
            ctx.storage.put_file(f"{prefix}/scan/{rel}", root / rel)
        record_finished_shard(ctx.storage, prefix, inputs, summary)
        return summary
    except TRANSIENT_ERRORS:
        raise
    except Exception as exc:  # the chord's callback will not run: the stage fails here, readably
        fail_stage(ctx, job_id, "codebook", f"codebook failed: shard {k + 1} of {n_shards}: "
                                            f"{type(exc).__name__}: {exc}")
        raise


run_codebook_shard.stage = "codebook"


class MergeTask(StageTask):
    stage = "codebook"

    def on_failure(self, exc, task_id, args, kwargs, einfo):  # a chord callback's first argument: the results
        super().on_failure(exc, task_id, args[1:], kwargs, einfo)


@celery_app.task(name=MERGE_TASK, **{**_retrying, "base": MergeTask})
def merge_codebook_shards(self, results: list[dict], job_id: str, n_shards: int) -> None:
    """The chord's callback: the codebook stage, its shards taken from the store."""
    info = _job(job_id)
    if info is None:
        return
    scan_id = info[0]
    ctx = context()
    prefix = _shard_prefix(scan_id, job_id)

    def stored(scan_root: Path, work_dir: Path, params, n: int, detection_views, progress) -> list[dict]:
        if n != n_shards or sorted(r.get("shard") for r in results) != list(range(n)):
            raise InputError(f"the scan now cuts into {n} shards, its shards were {n_shards}: it changed while "
                             f"they ran; run the codebook again")
        out = []
        for r in sorted(results, key=lambda r: r["shard"]):
            dst = Path(work_dir) / f"shard-{r['shard']}.npz"
            ctx.storage.get_file(f"{prefix}/{r['shard']}/partial.npz", dst)
            for rel in r["depth_files"]:  # published with the stage, as an unsharded run's depth is
                ctx.storage.get_file(f"{prefix}/{r['shard']}/scan/{rel}", Path(scan_root) / rel)
            out.append({**r, "partial": str(dst)})
            progress(len(out) / n, f"shard {len(out)}/{n} fetched")
        return out

    try:
        with use_runner(stored):
            next_stage = process_stage(ctx, job_id, "codebook", self.request.id)
    except StageBusy as busy:
        raise self.retry(countdown=busy.retry_in_s, max_retries=None, exc=busy) from None
    ctx.storage.delete_prefix(prefix)
    if next_stage is not None:
        CeleryEnqueuer(celery_app, settings.queue_prefix).enqueue(next_stage, job_id)

