"""/v1/scans/{id}/evaluation: the metrics of the scan's latest evaluated job."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from sqlalchemy import select

from services.api import schemas
from services.api.deps import ScanDep, SessionDep
from splatscan.infra.db import Evaluation

router = APIRouter(prefix="/scans/{scan_id}", tags=["evaluation"])


@router.get("/evaluation", response_model=schemas.EvaluationPublic)
def get_evaluation(scan: ScanDep, session: SessionDep):
    row = session.scalar(select(Evaluation).where(Evaluation.scan_id == scan.id)
                         .order_by(Evaluation.created_at.desc(), Evaluation.id.desc()).limit(1))
    if row is None:
        raise HTTPException(404, "no evaluation yet: upload ground truth and run a job through 'evaluation'")
    return row
