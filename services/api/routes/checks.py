"""Inspection checks over REST (docs/checks.md): ``GET /v1/scans/{id}/checks`` (the rules'
outcomes on the scan's current registered result, or ``?job=``; filters ``rule`` and
``status``) and the evidence crops of the findings. A result without checks answers 409
naming the job to start."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import Response
from pydantic import BaseModel, Field, field_validator
from sqlalchemy import select

from services.api import queries
from services.api.deps import AssetId, ScanDep, SessionDep, StorageDep
from services.api.downloads import etag_of
from services.api.routes.register import JOB_ID, resolve_job_id, stream_object
from splatscan.infra import layout
from splatscan.infra.db import CheckRun
from splatscan.infra.scrub import scrub_paths

router = APIRouter(prefix="/scans/{scan_id}", tags=["checks"])
JobQuery = Annotated[str | None, Query(description="an inventory job of the scan (GET …/inventories); default: "
                                                   "the current inventory", pattern=JOB_ID)]
Status = Literal["pass", "fail", "cannot_decide"]


class ChecksPublic(BaseModel):
    job_id: str
    checks_job_id: str
    created_at: datetime
    summary: dict[str, Any]
    ruleset: dict[str, Any]
    rules: list[dict[str, Any]]
    floorplan_url: str | None = None
    corrected_assets: int = Field(0, description="how many assets of the checked inventory inspectors corrected "
                                                 "(the checks read the corrected inventory, docs/corrections.md)")
    edited_since: bool = Field(False, description="the inventory was edited after these checks ran: run the "
                                                  "register and checks stages again to check the edits")

    # a rule set's file is the server's (``ruleset.files[].path``): only its name is shown
    _public = field_validator("ruleset", "rules", mode="after")(lambda v: scrub_paths(v))


def _row(session, scan_id: str, job_id: str) -> CheckRun:
    row = session.scalar(select(CheckRun).where(CheckRun.scan_id == scan_id, CheckRun.job_id == job_id))
    if row is None:
        raise HTTPException(409, f"the result of job {job_id} of scan {scan_id} has no checks: run the checks stage "
                                 f"(POST /v1/scans/{scan_id}/jobs with {{\"from_stage\": \"checks\", \"to_stage\": "
                                 f"\"checks\"}}; it needs the result's register: run the register stage first "
                                 f"if it has none)")
    return row


@router.get("/checks", response_model=ChecksPublic, summary="The inspection checks of the scan's registered result")
def get_checks(scan: ScanDep, session: SessionDep, request: Request, job: JobQuery = None,
               rule: Annotated[str | None, Query(description="only this rule id", max_length=128)] = None,
               status: Annotated[Status | None, Query(description="only the items with this status")] = None):
    job_id = resolve_job_id(request, scan, session, job)
    row = _row(session, scan.id, job_id)
    doc = row.doc or {}
    rules = doc.get("rules") or []
    if rule is not None:
        rules = [r for r in rules if r.get("id") == rule]
        if not rules:
            raise HTTPException(404, f"rule {rule!r} is not in the checks of job {job_id}; rules are "
                                     f"{[r.get('id') for r in doc.get('rules') or []]}")
    if status is not None:
        rules = [{**r, "items": [i for i in r.get("items", []) if i.get("status") == status]} for r in rules]
    base = str(request.url_for("checks_file", scan_id=scan.id, name="floorplan.png"))
    return {"job_id": job_id, "checks_job_id": row.checks_job_id, "created_at": row.created_at,
            "summary": row.summary or {}, "ruleset": doc.get("ruleset") or {}, "rules": rules,
            "floorplan_url": base + (f"?job={job}" if job else ""), **_corrections(session, scan.id, job_id, row)}


def _corrections(session, scan_id: str, job_id: str, row: CheckRun) -> dict:
    from splatscan.infra.edits import last_edit
    from splatscan.infra.watchdog import as_utc

    edit = last_edit(session, scan_id)
    return {"corrected_assets": queries.corrected_count(session, scan_id=scan_id, job_id=job_id),
            "edited_since": edit is not None and as_utc(edit.created_at) >= as_utc(row.created_at)}


def _file(scan, session, storage, request: Request, job, rel: str, media: str, missing: str):
    job_id = resolve_job_id(request, scan, session, job)
    row = _row(session, scan.id, job_id)
    key = f"{layout.result_prefix(scan.id, job_id)}/checks/{rel}"
    return stream_object(request, storage, key, media, etag_of(f"{row.id}:{row.created_at}:{key}".encode()), None,
                   missing=missing)


@router.get("/checks/files/{name}", name="checks_file", response_class=Response,
            responses={200: {"content": {"image/png": {}}}},
            summary="A picture of the checks: floorplan.png (the floor plan of the findings) or a travel-distance "
                    "heat map (travel_<rule>_<storey>.png, named in each storey's heatmap)")
def checks_file(scan: ScanDep, name: str, session: SessionDep, storage: StorageDep, request: Request,
                job: JobQuery = None):
    import re

    if not re.fullmatch(r"[A-Za-z0-9_-]{1,120}\.png", name):
        raise HTTPException(404, f"no checks picture {name!r}")
    return _file(scan, session, storage, request, job, name, "image/png", f"checks picture {name!r} not found")


@router.get("/checks/evidence/{object_id}/crop.jpg", name="checks_evidence", response_class=Response,
            responses={200: {"content": {"image/jpeg": {}}}},
            summary="The evidence crop of an asset named in a finding (items' evidence)")
def checks_evidence(scan: ScanDep, object_id: AssetId, session: SessionDep, storage: StorageDep, request: Request,
                    job: JobQuery = None):
    return _file(scan, session, storage, request, job, f"evidence/{object_id}.jpg", "image/jpeg",
                 f"asset {object_id} has no evidence crop in the checks")
