"""Creating and cancelling jobs (the API's side; the workers' side is ``worker.py``)."""

from __future__ import annotations

from typing import Any, cast

from sqlalchemy import select, update
from sqlalchemy.engine import CursorResult
from sqlalchemy.orm import Session

from splatscan.errors import InputError
from splatscan.infra import events
from splatscan.infra.db import Job, Scan, StageRun, utcnow
from splatscan.stages import STAGES, spec

ACTIVE = ("queued", "running")  # a job in these holds its scan (uq_jobs_one_active_per_scan)


def active_job(session: Session, scan_id: str) -> Job | None:
    """The scan's queued or running job, if any."""
    return session.scalar(select(Job).where(Job.scan_id == scan_id, Job.status.in_(ACTIVE)))


def plan_stages(scan: Scan, first: str | None, last: str | None) -> list[str]:
    """The stages a job runs. ``first`` defaults to the first stage whose inputs the scan has
    not yet produced; evaluation is included only when the scan has ground truth."""
    if first is None:
        first = "detection" if scan.has_reconstruction and not scan.has_masks else (
            "codebook" if scan.has_masks else "ingestion")
    last = last or "evaluation"
    for s in (first, last):
        if s not in STAGES:
            raise InputError(f"unknown stage '{s}'; stages are {', '.join(STAGES)}")
    i, j = STAGES.index(first), STAGES.index(last)
    if i > j:
        raise InputError(f"from_stage '{first}' comes after to_stage '{last}'")
    stages = list(STAGES[i:j + 1])
    if stages[-1] == "evaluation" and not scan.has_gt:
        if len(stages) == 1:
            raise InputError("the scan has no ground truth: upload it first (PUT .../ground-truth)")
        stages.pop()
    needs = spec(stages[0]).needs
    if not needs.met(scan):
        raise InputError(f"cannot start at '{stages[0]}': the scan needs {needs.what}")
    return stages


def check_server_requirements(stages: list[str], params: dict[str, dict], settings) -> None:
    """Refuse a job at submit that would fail later for want of server configuration (model
    weights). (Parameters naming server files or settings are refused by ``job_params``.)"""
    detector = (params.get("detection") or {}).get("detector", "owlv2-sam")
    if "detection" in stages and detector == "owlv2-sam":
        missing = settings.detection.missing()
        if missing:
            raise InputError(f"this server has no detection model weights configured: set {' and '.join(missing)} "
                             f"on the API and the detection workers (docs/detection.md), or run the job with "
                             f"params.detection.detector = \"simulated\" on a synthetic scan")


def create_job(session: Session, scan: Scan, stages: list[str], params: dict[str, dict]) -> Job:
    unknown = sorted(set(params) - set(STAGES))
    if unknown:
        raise InputError(f"params for unknown stage(s) {unknown}; stages are {list(STAGES)}")
    job = Job(scan_id=scan.id, stages=stages, params=params,
              reproducibility={"requested": {"stages": stages, "params": params}})
    job.stage_runs = [StageRun(stage=s, position=i) for i, s in enumerate(stages)]
    session.add(job)
    session.flush()
    return job


def lock_job(session: Session, job_id: str) -> None:
    """Take the job's row lock before reading its state, so that one change of state (a
    cancel, a stage's end, a sweep) is decided on what the others committed: a no-op UPDATE
    holds the row on PostgreSQL as SELECT … FOR UPDATE does, and on SQLite, which ignores FOR
    UPDATE, it takes the database's write lock at once (the embedded server: without it three
    concurrent cancels all read ``running`` and each wrote an end)."""
    session.execute(update(Job).where(Job.id == job_id).values(status=Job.status)
                    .execution_options(synchronize_session=False))


def lock_scan(session: Session, scan_id: str) -> bool:
    """Take the scan's row lock (as ``lock_job`` does for a job) so that starting a job and
    deleting the scan exclude each other; False when the scan no longer exists."""
    statement = (update(Scan).where(Scan.id == scan_id).values(name=Scan.name)
                 .execution_options(synchronize_session=False))
    done = cast(CursorResult[Any], session.execute(statement))  # an UPDATE's result is a CursorResult
    return done.rowcount == 1


def cancel_job(session: Session, job: Job) -> list[str]:
    """Mark the job and its unfinished stages cancelled; returns the task ids of the stages
    that may still be queued or running. A running stage's guard sees the cancel within a
    second and stops it (``worker.py``); whatever it still produces is never published. One
    transition: a job that ended meanwhile (another cancel, its last stage published) is
    left as it is, with no second end event."""
    lock_job(session, job.id)  # the worker locks the job first too
    session.refresh(job)
    for r in job.stage_runs:
        session.refresh(r)
    if job.status in ("succeeded", "failed", "cancelled"):
        return []
    now = utcnow()
    job.status, job.finished_at, job.error = "cancelled", now, "cancelled by the user"
    running = [r for r in job.stage_runs if r.status == "running"]
    tasks = []
    for r in job.stage_runs:
        if r.status in ("pending", "running"):
            if r.status == "running":
                r.message = "cancelled: stopping"
            r.status, r.finished_at, r.owner = "cancelled", now, None
            r.error = "cancelled by the user"
            tasks.append(f"{job.id}-{r.stage}")
    for r in running:  # the stages that had started end here; pending ones never started
        events.stage(session, job, r)
    events.end(session, job)
    return tasks
