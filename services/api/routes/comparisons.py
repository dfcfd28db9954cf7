"""Re-scan comparisons over REST (docs/rescans.md): ``POST /v1/scans/{id}/comparisons``
{"baseline_scan_id": …} starts the ``compare`` stage (its own queue) on the scan's current
result against the baseline's; ``GET …/comparisons`` lists them, ``GET …/comparisons/{cid}``
returns the transform and the changes once the stage published (the job's status before),
``GET …/comparisons/{cid}/floorplan.png`` the figure."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query, Request, status
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from services.api.deps import CurrentOrg, EnqueuerDep, ScanDep, SessionDep, StorageDep
from splatscan.errors import InputError
from splatscan.infra import jobs as job_ops
from splatscan.infra import layout
from splatscan.infra.db import Comparison, Job, Scan, new_id

router = APIRouter(prefix="/scans/{scan_id}", tags=["comparisons"])
ChangeClass = Literal["unchanged", "moved", "removed", "added", "relabelled", "unverified"]
ID = r"^[A-Za-z0-9_-]{1,64}$"


class ComparisonCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    baseline_scan_id: str = Field(description="the earlier capture of the same building", pattern=ID)
    params: dict[str, Any] = Field(default_factory=dict, description="matching thresholds "
                                   "(splatscan.compare.params.CompareParams: moved_min_m, max_match_distance, …)")


class ComparisonPublic(BaseModel):
    id: str
    scan_id: str
    baseline_scan_id: str
    baseline_job_id: str = Field(description="the baseline's codebook result compared with")
    result_job_id: str = Field(description="this scan's codebook result compared")
    job_id: str = Field(description="the job running the compare stage")
    status: str = Field(description="the job's status: queued | running | succeeded | failed | cancelled")
    error: str | None = None
    created_at: datetime
    finished_at: datetime | None = None
    summary: dict[str, int] | None = Field(None, description="assets per change class")
    transform: dict[str, Any] | None = Field(None, description="x_base = s·R·x_new + t and its quality figures")
    classes: dict[str, Any] | None = None
    changes: list[dict[str, Any]] | None = Field(None, description="one record per asset: class, base_id, new_id, "
                                                 "asset_id (the stable id), label, displacement_m, rooms")
    floorplan_url: str | None = None


class ComparisonsPublic(BaseModel):
    items: list[ComparisonPublic]


def _public(row: Comparison, job: Job | None, request: Request, *, change: str | None = None,
            with_changes: bool = True) -> dict:
    doc = row.doc or {}
    changes = doc.get("changes")
    if changes is not None and change is not None:
        changes = [c for c in changes if c.get("class") == change]
    out = {"id": row.id, "scan_id": row.scan_id, "baseline_scan_id": row.baseline_scan_id,
           "baseline_job_id": row.baseline_job_id, "result_job_id": row.result_job_id, "job_id": row.job_id,
           "status": job.status if job is not None else "unknown", "error": job.error if job is not None else None,
           "created_at": row.created_at, "finished_at": row.finished_at, "summary": row.summary,
           "transform": doc.get("transform"), "classes": doc.get("classes"),
           "changes": changes if with_changes else None, "floorplan_url": None}
    if row.doc is not None and doc.get("figure"):
        out["floorplan_url"] = str(request.url_for("comparison_floorplan", scan_id=row.scan_id, comparison_id=row.id))
    return out


@router.post("/comparisons", status_code=status.HTTP_202_ACCEPTED, response_model=ComparisonPublic,
             summary="Compare the scan's current result with a baseline scan's (a job stage on its own queue)")
def start_comparison(scan: ScanDep, body: ComparisonCreate, session: SessionDep, enqueuer: EnqueuerDep,
                     org: CurrentOrg, request: Request):
    from splatscan.compare.run import CompareStageParams

    base = session.scalar(select(Scan).where(Scan.id == body.baseline_scan_id, Scan.org_id == org.id))
    if base is None:
        raise HTTPException(404, f"baseline scan {body.baseline_scan_id} not found")
    if scan.inventory_job_id is None:
        raise HTTPException(409, f"scan {scan.id} has no codebook result to compare: run the codebook first "
                                 f"(POST /v1/scans/{scan.id}/jobs)")
    if base.inventory_job_id is None:
        raise HTTPException(409, f"the baseline scan {base.id} has no codebook result: run the codebook on it first "
                                 f"(POST /v1/scans/{base.id}/jobs)")
    names = set(CompareStageParams.__dataclass_fields__) - {"baseline_scan_id", "baseline_job_id", "comparison_id",
                                                             "base_scan", "base_result"}
    unknown = sorted(set(body.params) - names)
    if unknown:
        raise HTTPException(422, f"params: unknown {unknown}; known are {sorted(names)}")
    if not job_ops.lock_scan(session, scan.id):  # a DELETE of the scan holds it until the scan is gone
        raise HTTPException(404, f"scan {scan.id} not found")
    active = job_ops.active_job(session, scan.id)
    if active is not None:
        raise HTTPException(409, f"job {active.id} is still {active.status} on this scan; cancel it or wait")
    cid = new_id()
    params = {**body.params, "baseline_scan_id": base.id, "baseline_job_id": base.inventory_job_id,
              "comparison_id": cid}
    try:
        CompareStageParams(**params)
    except (TypeError, ValueError, InputError) as exc:
        raise HTTPException(422, f"params: {exc}") from None
    try:
        job = job_ops.create_job(session, scan, ["compare"], {"compare": params})
        row = Comparison(id=cid, scan_id=scan.id, baseline_scan_id=base.id, baseline_job_id=base.inventory_job_id,
                         result_job_id=scan.inventory_job_id, job_id=job.id)
        session.add(row)
        session.commit()
    except IntegrityError:
        session.rollback()
        raise HTTPException(409, "another job was just started on this scan; cancel it or wait") from None
    enqueuer.enqueue("compare", job.id)
    return _public(row, job, request)


@router.get("/comparisons", response_model=ComparisonsPublic, summary="The scan's comparisons, newest first")
def list_comparisons(scan: ScanDep, session: SessionDep, request: Request):
    rows = session.scalars(select(Comparison).where(Comparison.scan_id == scan.id)
                           .order_by(Comparison.created_at.desc())).all()
    jobs = {j.id: j for j in session.scalars(select(Job).where(Job.id.in_([r.job_id for r in rows])))} if rows else {}
    return {"items": [_public(r, jobs.get(r.job_id), request, with_changes=False) for r in rows]}


def _row(session, scan_id: str, comparison_id: str) -> Comparison:
    row = session.scalar(select(Comparison).where(Comparison.id == comparison_id, Comparison.scan_id == scan_id))
    if row is None:
        raise HTTPException(404, f"comparison {comparison_id} not found for scan {scan_id}")
    return row


@router.get("/comparisons/{comparison_id}", response_model=ComparisonPublic,
            summary="A comparison: the transform and one change record per asset (?change= filters a class)")
def get_comparison(scan: ScanDep, comparison_id: str, session: SessionDep, request: Request,
                   change: Annotated[ChangeClass | None, Query(description="only this change class")] = None):
    row = _row(session, scan.id, comparison_id)
    return _public(row, session.get(Job, row.job_id), request, change=change)


@router.get("/comparisons/{comparison_id}/floorplan.png", name="comparison_floorplan", response_class=Response,
            responses={200: {"content": {"image/png": {}}}}, summary="The comparison's floor plan figure")
def comparison_floorplan(scan: ScanDep, comparison_id: str, session: SessionDep, storage: StorageDep):
    from splatscan.compare.run import COMPARISONS_DIR, FIGURE_FILE

    row = _row(session, scan.id, comparison_id)
    if row.doc is None or not (row.doc or {}).get("figure"):
        raise HTTPException(409, f"comparison {comparison_id} has no figure yet (its job {row.job_id})")
    key = f"{layout.result_prefix(scan.id, row.result_job_id)}/{COMPARISONS_DIR}/{row.id}/{FIGURE_FILE}"
    if storage.stat(key) is None:
        raise HTTPException(404, f"the figure of comparison {comparison_id} is not in the store")
    with storage.open(key) as fh:
        data = fh.read()
    return Response(data, media_type="image/png")
