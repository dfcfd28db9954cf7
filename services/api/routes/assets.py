"""/v1/scans/{id}/assets: the inventory (filter, sort, cursor pages), one asset's details and
thumbnail, exports (CSV, JSON, COCO) and the result archive."""

from __future__ import annotations

import base64
import math
import json
import tarfile
import tempfile
from typing import Annotated, Literal

import orjson
from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import Response, StreamingResponse
from sqlalchemy import select

from services.api import queries, schemas
from services.api.deps import OwnedScanId, ScanDep, SessionDep, StorageDep
from splatscan import inventory
from splatscan.infra import layout
from splatscan.infra.db import View

router = APIRouter(prefix="/scans/{scan_id}", tags=["assets"])
Sort = Literal["-confidence", "confidence", "id", "-id", "label", "-label"]


def _encode_cursor(value, object_id: int) -> str:
    return base64.urlsafe_b64encode(json.dumps([value, object_id]).encode()).decode().rstrip("=")


def _decode_cursor(cursor: str):
    try:
        value, oid = json.loads(base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)))
        return value, int(oid)
    except Exception:
        raise HTTPException(422, "cursor: not a cursor this API returned") from None


def _parse_box(box: str | None):
    if box is None:
        return None
    try:
        v = [float(x) for x in box.split(",")]
    except ValueError:
        v = []
    if len(v) != 6 or not all(math.isfinite(x) for x in v) or any(v[i] > v[i + 3] for i in range(3)):
        raise HTTPException(422, "box: expected 'min_x,min_y,min_z,max_x,max_y,max_z', finite numbers with "
                                 f"min <= max; got {box[:100]!r}")
    return v


def _json(body) -> Response:
    # bodies built here have the documented response model's shape: validating them through
    # pydantic again would cost more than the query
    return Response(orjson.dumps(body), media_type="application/json")


def _inventory_page(rows, sort: str, limit: int) -> dict:
    more = len(rows) > limit
    rows = rows[:limit]
    next_cursor = None
    if more:
        last = rows[-1]
        key = {"confidence": last.confidence, "id": last.object_id, "label": last.label}[sort.lstrip("-")]
        next_cursor = _encode_cursor(key, last.object_id)
    return {"items": [queries.asset_public(a) for a in rows], "next_cursor": next_cursor}


@router.get("/assets", response_model=schemas.AssetsPublic)
async def list_assets(scan_id: OwnedScanId, request: Request,
                      label: Annotated[list[str] | None, Query(description="keep these labels (repeatable)")] = None,
                      min_confidence: Annotated[float | None, Query(allow_inf_nan=False)] = None,
                      box: Annotated[str | None, Query(description="min_x,min_y,min_z,max_x,max_y,max_z: "
                                                                   "assets whose centre lies inside")] = None,
                      sort: Sort = "-confidence",
                      limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                      cursor: str | None = None):
    # the API's busiest route: async, the key and the scan's owner cached, one statement
    # through app.state.reads (services/api/reads.py)
    q, params = queries.inventory_page(scan_id=scan_id, labels=label, min_confidence=min_confidence,
                                       box=_parse_box(box), sort=sort, limit=limit,
                                       cursor=_decode_cursor(cursor) if cursor else None)
    [rows] = await request.app.state.reads.fetch((q, params))
    return _json(_inventory_page(rows, sort, limit))


@router.get("/assets/summary", response_model=schemas.InventorySummary)
def inventory_summary(scan: ScanDep, session: SessionDep):
    rows = queries.label_counts(session, scan_id=scan.id)
    return {"job_id": scan.inventory_job_id, "total": sum(n for _, n in rows),
            "by_label": [{"label": lbl, "count": n} for lbl, n in rows]}


def _asset_detail(found, views, scan_id: str, object_id: int) -> tuple[dict, bool]:
    if not found:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan_id}")
    a = found[0]
    body = {**queries.asset_public(a), "label_scores": {k: float(v) for k, v in (a.label_scores or {}).items()},
            "n_masks": a.n_masks, "job_id": a.job_id,
            "views": [{"view": o.view, "bbox": (o.x, o.y, o.w, o.h), "score": o.score, "source": o.source}
                      for o in views]}
    return body, bool(a.thumbnail_key)


@router.get("/assets/{object_id}", response_model=schemas.AssetDetail)
async def get_asset(scan_id: OwnedScanId, object_id: int, request: Request):
    found, views = await request.app.state.reads.fetch(*queries.asset_detail(scan_id=scan_id, object_id=object_id))
    body, has_thumb = _asset_detail(found, views, scan_id, object_id)
    body["thumbnail_url"] = (str(request.url_for("asset_thumbnail", scan_id=scan_id, object_id=object_id))
                             if has_thumb else None)
    return _json(body)


@router.get("/assets/{object_id}/thumbnail", name="asset_thumbnail",
            responses={200: {"content": {"image/jpeg": {}}}}, response_class=Response)
def asset_thumbnail(scan: ScanDep, object_id: int, session: SessionDep, storage: StorageDep):
    key = queries.asset_thumbnail_key(session, scan_id=scan.id, object_id=object_id)
    if not key:
        raise HTTPException(404, f"asset {object_id} has no thumbnail (its views have no images)")
    try:
        stream = storage.open(key)
    except KeyError:
        raise HTTPException(404, "thumbnail object missing from the store") from None
    return StreamingResponse(iter(stream), media_type="image/jpeg", background=None)


@router.get("/exports/{fmt}", summary="The inventory as CSV, JSON or COCO detections",
            responses={200: {"content": {"text/csv": {}, "application/json": {}}}})
def export_inventory(scan: ScanDep, fmt: Literal["csv", "json", "coco"], session: SessionDep):
    recs = queries.all_records(session, scan_id=scan.id)
    name = f"{scan.name or scan.id}-assets"
    if fmt == "csv":
        return Response(inventory.to_csv(recs), media_type="text/csv",
                        headers={"Content-Disposition": f'attachment; filename="{name}.csv"'})
    if fmt == "json":
        return Response(json.dumps(inventory.to_json(recs)), media_type="application/json")
    sizes = {v.name: (v.width, v.height) for v in session.scalars(select(View).where(View.scan_id == scan.id))}
    return Response(json.dumps(inventory.to_coco(recs, list(scan.classes), sizes)), media_type="application/json")


@router.get("/result", summary="The codebook result directory as a .tar.gz (streamed)",
            responses={200: {"content": {"application/gzip": {}}}}, response_class=Response)
def result_archive(scan: ScanDep, storage: StorageDep):
    if not scan.inventory_job_id:
        raise HTTPException(404, "the scan has no codebook result yet")
    prefix = layout.result_prefix(scan.id, scan.inventory_job_id) + "/"
    spool = tempfile.SpooledTemporaryFile(max_size=8 * 1024 * 1024)
    with tarfile.open(fileobj=spool, mode="w:gz") as tar:
        for info in storage.list(prefix):
            ti = tarfile.TarInfo(f"result/{info.key[len(prefix):]}")
            ti.size = info.size
            with storage.open(info.key) as f:
                tar.addfile(ti, f)
    spool.seek(0)

    def chunks():
        with spool:
            while chunk := spool.read(1024 * 1024):
                yield chunk

    return StreamingResponse(chunks(), media_type="application/gzip",
                             headers={"Content-Disposition": f'attachment; filename="{scan.id}-result.tar.gz"'})
