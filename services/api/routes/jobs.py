"""/v1/scans/{id}/jobs and /v1/jobs/{id}: start the pipeline (or part of it), follow it
stage by stage, cancel it."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, status
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from services.api import schemas
from services.api.deps import EnqueuerDep, JobDep, ScanDep, SessionDep, SettingsDep
from splatscan.errors import InputError
from splatscan.infra import jobs as job_ops
from splatscan.infra.db import Job

router = APIRouter(tags=["jobs"])


@router.post("/scans/{scan_id}/jobs", status_code=status.HTTP_202_ACCEPTED, response_model=schemas.JobPublic)
def start_job(scan: ScanDep, body: schemas.JobCreate, session: SessionDep, enqueuer: EnqueuerDep,
              settings: SettingsDep) -> Job:
    active = session.scalar(select(Job).where(Job.scan_id == scan.id, Job.status.in_(("queued", "running"))))
    if active is not None:
        raise HTTPException(409, f"job {active.id} is still {active.status} on this scan; cancel it or wait")
    try:
        stages = job_ops.plan_stages(scan, body.from_stage, body.to_stage)
        job_ops.check_server_requirements(stages, body.params, settings)
        job = job_ops.create_job(session, scan, stages, {k: v for k, v in body.params.items()})
        session.commit()
    except InputError as exc:
        raise HTTPException(422, str(exc)) from None
    except IntegrityError:  # another request started a job on this scan since the check above
        session.rollback()
        raise HTTPException(409, "another job was just started on this scan; cancel it or wait") from None
    enqueuer.enqueue(stages[0], job.id)
    return job


@router.get("/scans/{scan_id}/jobs", response_model=schemas.JobsPublic)
def list_jobs(scan: ScanDep, session: SessionDep):
    rows = session.scalars(select(Job).where(Job.scan_id == scan.id).order_by(Job.created_at.desc())).all()
    return {"items": rows}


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
