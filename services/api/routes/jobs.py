"""/v1/scans/{id}/jobs and /v1/jobs/{id}: start the pipeline (or part of it), follow it
stage by stage, cancel it."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request, Response, status
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import selectinload

from services.api import pages, schemas
from services.api.deps import EnqueuerDep, JobDep, ScanDep, SessionDep, SettingsDep
from services.api.idempotency import Idempotent, KeyHeader
from services.api.problems import ProblemError, field_error
from splatscan import pipeline
from splatscan.errors import InputError
from splatscan.infra import job_params
from splatscan.infra import jobs as job_ops
from splatscan.infra.db import Job

router = APIRouter(tags=["jobs"])


@router.post("/scans/{scan_id}/jobs", status_code=status.HTTP_202_ACCEPTED, response_model=schemas.JobPublic)
def start_job(scan: ScanDep, body: schemas.JobCreate, session: SessionDep, enqueuer: EnqueuerDep,
              settings: SettingsDep, request: Request, idempotency_key: KeyHeader = None):
    once = Idempotent(request.app.state.sessions, scan.org_id, f"POST /v1/scans/{scan.id}/jobs", idempotency_key, body)
    return once.respond(202, lambda: schemas.JobPublic.model_validate(
        _start_job(scan, body, session, enqueuer, settings)).model_dump(mode="json"))


def _start_job(scan, body: schemas.JobCreate, session, enqueuer, settings) -> Job:
    if not job_ops.lock_scan(session, scan.id):  # a DELETE of the scan holds it until the scan is gone
        raise HTTPException(404, f"scan {scan.id} not found")
    active = job_ops.active_job(session, scan.id)
    if active is not None:
        raise HTTPException(409, f"job {active.id} is still {active.status} on this scan; cancel it or wait")
    _check_params(body.params)
    params = _check_references(session, scan, body.params)
    try:
        stages = job_ops.plan_stages(scan, body.from_stage, body.to_stage)
        job_ops.check_server_requirements(stages, params, settings)
        job = job_ops.create_job(session, scan, stages, params)
        session.commit()
    except InputError as exc:
        raise HTTPException(422, str(exc)) from None
    except IntegrityError:  # another request started a job on this scan since the check above
        session.rollback()
        raise HTTPException(409, "another job was just started on this scan; cancel it or wait") from None
    enqueuer.enqueue(stages[0], job.id)
    return job


def _check_params(params: dict) -> None:
    """422 naming every parameter a stage would refuse when it starts (hours later, for the
    stages after reconstruction)."""
    problems = [field_error("body", f"params.{name}", msg) for name, msg in pipeline.params_problems(params)]
    if problems:
        raise ProblemError(422, "invalid job parameters: " + "; ".join(f"{p['name']}: {p['message']}"
                                                                        for p in problems), problems)


def _check_references(session, scan, params: dict) -> dict:
    """404 for an id of another organisation (or none), 422 for a parameter naming a server
    file or setting (``job_params``, docs/jobs.md); the parameters with implied ids filled in."""
    try:
        return job_params.check_submitted(session, scan, params)
    except job_params.ParamRefused as exc:
        raise ProblemError(exc.status, str(exc), [field_error("body", f"params.{exc.field}", exc.message)]) from None


@router.get("/scans/{scan_id}/jobs", response_model=schemas.JobsPublic,
            summary="The scan's jobs, newest first (cursor pages)")
def list_jobs(scan: ScanDep, session: SessionDep, request: Request, response: Response,
              limit: Annotated[int, Query(ge=1, le=500)] = 100,
              cursor: Annotated[str | None, Query(description="next_cursor of the previous page")] = None):
    q = select(Job).where(Job.scan_id == scan.id).options(selectinload(Job.stage_runs))
    if (after := pages.after_cursor(Job.created_at, Job.id, cursor)) is not None:
        q = q.where(after)
    rows = session.scalars(q.order_by(Job.created_at.desc(), Job.id.desc()).limit(limit + 1)).all()
    total = session.scalar(select(func.count()).select_from(Job).where(Job.scan_id == scan.id))  # ix_jobs_scan_id
    return pages.page(rows, limit, total, request, response)


@router.get("/jobs/{job_id}", response_model=schemas.JobPublic)
def get_job(job: JobDep) -> Job:
    return job


@router.post("/jobs/{job_id}/cancel", response_model=schemas.JobPublic)
def cancel_job(job: JobDep, session: SessionDep, enqueuer: EnqueuerDep) -> Job:
    task_ids = job_ops.cancel_job(session, job)
    session.commit()
    for t in task_ids:  # queued stages are dropped; a running one stops at its next progress report
        enqueuer.revoke(t)
    session.refresh(job)
    return job
