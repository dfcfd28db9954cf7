"""The design check over REST (docs/design-check.md): upload the building's design model
(``PUT /v1/scans/{id}/design``, an IFC STEP file as the raw body, validated with the check's own
reader and kept beside the scan in the object store), read what was uploaded
(``GET …/design``), and the check of a result: ``GET …/design-check`` (its JSON, filtered by
status), ``…/design-check.bcf`` (BCF 3.0, one topic per deviation), ``…/design-check.csv`` and
the floor plan per storey. A result without a check answers 409 saying how to make one."""

from __future__ import annotations

import json
import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response
from pydantic import BaseModel

from services.api.deps import ScanDep, SessionDep, SettingsDep, StorageDep
from services.api.downloads import etag_of
from services.api.routes.register import JobQuery, resolve_job_id, stream_object
from services.api.routes.scans import Sha256Header, end_transaction, no_active_job
from services.api.uploads import check_checksum, receive_to_file, remove
from splatscan.design import keys
from splatscan.design.output import BCF_NAME, CSV_NAME, JSON_NAME
from splatscan.design.params import DesignParams
from splatscan.errors import SplatScanError
from splatscan.infra import layout
from splatscan.infra.scrub import scrub_paths

router = APIRouter(prefix="/scans/{scan_id}", tags=["design"])
ElementStatus = Literal["installed", "displaced", "other_type", "missing", "not_seen", "unverified", "not_checked",
                        "not_in_design", "unconfirmed", "duplicate"]
IFC_SUFFIXES = (".ifc",)
PLAN_PREFIX = "design_plan_"  # plan.write_plans: design_plan_<storey>.png


class DesignPublic(BaseModel):
    filename: str
    bytes: int
    sha256: str
    ifc_schema: str
    """FILE_SCHEMA of the model (IFC2X3, IFC4, IFC4X3)."""
    elements: int
    """Elements of an asset class (the default class table of docs/design-check.md)."""
    checked_by_class: dict[str, int]
    not_checked_by_class: dict[str, int]
    storeys: list[dict[str, Any]]
    ignored_by_ifc_class: dict[str, int]
    uploaded_at: str


class DesignCheckPublic(BaseModel):
    job_id: str
    format: str
    scan: str | None = None
    design: dict[str, Any]
    design_current: bool | None = None
    """Whether the check read the scan's current design (its SHA-256 is the upload's); None: unknown."""
    alignment: dict[str, Any]
    visibility: str | None = None
    summary: dict[str, int]
    elements: list[dict[str, Any]]
    assets: list[dict[str, Any]]
    bcf_url: str | None = None
    csv_url: str
    plan_urls: list[str]


def _limit(settings) -> int:
    return min(DesignParams().max_ifc_bytes, settings.max_upload_bytes)


def _filename(name: str) -> str:
    if Path(name).suffix.lower() not in IFC_SUFFIXES or "/" in name or "\\" in name:
        raise HTTPException(422, f"filename {name!r}: expected an IFC STEP file's name ending in .ifc (ifcZIP and "
                                 "ifcXML are not read: unzip or convert the model first)")
    return name


def _describe(path: Path, filename: str, classes: list[str], limit: int) -> dict:
    """The check's reader on the upload; its refusals as a 422 naming the upload, not the server's file."""
    from splatscan.design.describe import describe_design

    try:
        return describe_design(path, classes, max_bytes=limit, filename=filename)
    except SplatScanError as exc:
        problem = str(exc).replace(f"{path}: ", "").replace(f"{path}", filename)
        raise HTTPException(422, f"design model '{filename}' rejected: {problem}") from None


def _store(storage, scan_id: str, path: Path, description: dict) -> None:
    """The model, then its description (what GET …/design and the check read): a reader never
    sees a description of a model that is not there."""
    import io

    storage.put_file(keys.model_key(scan_id), path)
    body = json.dumps(description, indent=1).encode()
    storage.put_stream(keys.description_key(scan_id), io.BytesIO(body), len(body))


def _public(description: dict) -> dict:
    out = {k: v for k, v in description.items() if k not in ("format", "schema")}
    return {**out, "ifc_schema": description.get("schema")}


@router.put("/design", response_model=DesignPublic,
            summary="Upload the building's design model (IFC STEP: IFC2X3, IFC4 or IFC4X3) as the raw request body; "
                    "it is read as the design check reads it and kept beside the scan, replacing an earlier one")
async def upload_design(scan: ScanDep, request: Request, session: SessionDep, storage: StorageDep,
                        settings: SettingsDep, sha256: Sha256Header = None,
                        filename: Annotated[str, Query(description="the model's name (ends in .ifc)",
                                                       max_length=255)] = "design.ifc"):
    name = _filename(filename)
    classes = list(scan.classes)
    no_active_job(session, scan)
    end_transaction(session)
    limit = _limit(settings)
    path, _, digest = await receive_to_file(request, limit, settings.work_dir / "uploads")
    try:
        check_checksum(sha256, digest)
        description = await run_in_threadpool(_describe, path, name, classes, limit)
        description["uploaded_at"] = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        await run_in_threadpool(_store, storage, scan.id, path, description)
    finally:
        remove(path)
    return _public(description)


def _read_json(storage, key: str) -> dict | None:
    try:
        with storage.open(key) as f:
            return json.loads(f.read())
    except KeyError:
        return None


@router.get("/design", response_model=DesignPublic, summary="The scan's design model as its upload read it")
def get_design(scan: ScanDep, storage: StorageDep):
    description = _read_json(storage, keys.description_key(scan.id))
    if description is None:
        raise HTTPException(409, f"scan {scan.id} has no design model: upload one with PUT /v1/scans/{scan.id}/design "
                                 "(an IFC STEP file as the request body)")
    return _public(description)


def _no_check(scan_id: str, job_id: str, storage) -> HTTPException:
    if storage.stat(keys.description_key(scan_id)) is None:
        how = f"upload the design model first (PUT /v1/scans/{scan_id}/design), then run the design_check stage"
    else:
        how = "run the design_check stage"
    return HTTPException(409, f"the result of job {job_id} of scan {scan_id} has no design check: {how} "
                              f"(POST /v1/scans/{scan_id}/jobs with {{\"from_stage\": \"design_check\", \"to_stage\": "
                              f"\"design_check\"}}; it needs the result's register)")


def _check_of(request: Request, scan, session, storage, job: str | None) -> tuple[str, dict]:
    job_id = resolve_job_id(request, scan, session, job)
    doc = _read_json(storage, keys.check_key(layout.result_prefix(scan.id, job_id), JSON_NAME))
    if doc is None:
        raise _no_check(scan.id, job_id, storage)
    return job_id, doc


def _urls(request: Request, storage, scan_id: str, job_id: str, doc: dict, job: str | None) -> dict:
    q = f"?job={job}" if job else ""
    folder = keys.check_key(layout.result_prefix(scan_id, job_id), "")
    names = (o.key[len(folder):] for o in storage.list(folder))
    storeys = sorted(n[len(PLAN_PREFIX):-len(".png")] for n in names
                     if n.startswith(PLAN_PREFIX) and n.endswith(".png"))
    plans = [str(request.url_for("design_check_plan", scan_id=scan_id, storey=s)) + q for s in storeys]
    has_bcf = doc.get("alignment", {}).get("status") in ("trusted", "given")
    return {"bcf_url": str(request.url_for("design_check_bcf", scan_id=scan_id)) + q if has_bcf else None,
            "csv_url": str(request.url_for("design_check_csv", scan_id=scan_id)) + q, "plan_urls": plans}


@router.get("/design-check", response_model=DesignCheckPublic,
            summary="The design check of the scan's result (default: the current inventory): each design element's "
                    "status (installed, displaced, other_type, missing, not_seen, …) and the assets not in the design")
def get_design_check(scan: ScanDep, session: SessionDep, storage: StorageDep, request: Request, job: JobQuery = None,
                     status_: Annotated[ElementStatus | None, Query(alias="status", description="only the elements "
                                                                     "and assets with this status")] = None):
    job_id, doc = _check_of(request, scan, session, storage, job)
    elements, assets = doc.get("elements", []), doc.get("assets", [])
    if status_ is not None:
        elements = [e for e in elements if e.get("status") == status_]
        assets = [a for a in assets if a.get("status") == status_]
    current = _read_json(storage, keys.description_key(scan.id))
    sha = (doc.get("design") or {}).get("sha256")
    body = {"job_id": job_id, "format": doc.get("format"), "scan": doc.get("scan"),
            "design": scrub_paths(doc.get("design") or {}),
            "design_current": None if not sha or current is None else sha == current.get("sha256"),
            "alignment": doc.get("alignment") or {}, "visibility": doc.get("visibility"),
            "summary": doc.get("summary") or {}, "elements": elements, "assets": assets,
            **_urls(request, storage, scan.id, job_id, doc, job)}
    return body


def _file(request: Request, scan, session, storage, job, name: str, media: str, filename: str | None):
    job_id, doc = _check_of(request, scan, session, storage, job)
    key = keys.check_key(layout.result_prefix(scan.id, job_id), name)
    info = storage.stat(key)
    if info is None:
        why = ("the alignment was not trusted, so no deviation was reported: "
               + "; ".join(doc.get("alignment", {}).get("reasons") or ["see GET …/design-check"])
               if name == BCF_NAME else f"{name} is not in the design check of job {job_id}")
        raise HTTPException(404, why)
    etag = etag_of(f"{key}:{info.size}:{info.etag}".encode())
    return stream_object(request, storage, key, media, etag, filename,
                         missing=f"{name} is missing from the object store")


@router.get("/design-check.bcf", name="design_check_bcf", response_class=Response,
            responses={200: {"content": {"application/zip": {}}}},
            summary="The design check's deviations as BCF 3.0 (BIM Collaboration Format): one topic per displaced, "
                    "other_type, missing and not_in_design finding, with the element's GlobalId and a viewpoint")
def design_check_bcf(scan: ScanDep, session: SessionDep, storage: StorageDep, request: Request, job: JobQuery = None):
    name = f"{scan.name or scan.id}-design-check.bcf"
    return _file(request, scan, session, storage, job, BCF_NAME, "application/zip", name)


@router.get("/design-check.csv", name="design_check_csv", response_class=Response,
            responses={200: {"content": {"text/csv": {}}}},
            summary="The design check as CSV: one row per design element and per asset not in the design")
def design_check_csv(scan: ScanDep, session: SessionDep, storage: StorageDep, request: Request, job: JobQuery = None):
    name = f"{scan.name or scan.id}-design-check.csv"
    return _file(request, scan, session, storage, job, CSV_NAME, "text/csv; charset=utf-8", name)


@router.get("/design-check/plans/{storey}.png", name="design_check_plan", response_class=Response,
            responses={200: {"content": {"image/png": {}}}},
            summary="The design check's floor plan of a storey: each element at its designed place by status")
def design_check_plan(scan: ScanDep, storey: str, session: SessionDep, storage: StorageDep, request: Request,
                      job: JobQuery = None):
    if not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", storey):
        raise HTTPException(404, f"no design check plan of storey {storey!r}")
    return _file(request, scan, session, storage, job, f"{PLAN_PREFIX}{storey}.png", "image/png", None)

