"""/v1/scans/{id}/assets: the inventory (filter, sort, cursor pages), one asset's details and
thumbnail, exports (CSV, JSON, COCO) and the result archive."""

from __future__ import annotations

import base64
import math
import json
import tarfile
import tempfile
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import Response, StreamingResponse
from sqlalchemy import and_, func, or_, select
from sqlalchemy.orm import selectinload

from services.api import schemas
from services.api.deps import ScanDep, SessionDep, StorageDep
from splatscan import inventory
from splatscan.infra import layout
from splatscan.infra.db import Asset, Scan, View
from splatscan.infra.records import asset_record

router = APIRouter(prefix="/scans/{scan_id}", tags=["assets"])
Sort = Literal["-confidence", "confidence", "id", "-id", "label", "-label"]
_SORT_COLUMNS = {"confidence": Asset.confidence, "id": Asset.object_id, "label": Asset.label}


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


def _asset_public(a: Asset) -> dict:
    return {"id": a.object_id, "label": a.label, "confidence": a.confidence, "center": (a.cx, a.cy, a.cz),
            "box": {"min": (a.min_x, a.min_y, a.min_z), "max": (a.max_x, a.max_y, a.max_z)},
            "n_gaussians": a.n_gaussians}


@router.get("/assets", response_model=schemas.AssetsPublic)
def list_assets(scan: ScanDep, session: SessionDep,
                label: Annotated[list[str] | None, Query(description="keep these labels (repeatable)")] = None,
                min_confidence: Annotated[float | None, Query(allow_inf_nan=False)] = None,
                box: Annotated[str | None, Query(description="min_x,min_y,min_z,max_x,max_y,max_z: "
                                                             "assets whose centre lies inside")] = None,
                sort: Sort = "-confidence",
                limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                cursor: str | None = None):
    col = _SORT_COLUMNS[sort.lstrip("-")]
    desc = sort.startswith("-")
    q = select(Asset).where(Asset.scan_id == scan.id)
    if label:
        q = q.where(Asset.label.in_(label))
    if min_confidence is not None:
        q = q.where(Asset.confidence >= min_confidence)
    b = _parse_box(box)
    if b is not None:
        q = q.where(Asset.cx.between(b[0], b[3]), Asset.cy.between(b[1], b[4]), Asset.cz.between(b[2], b[5]))
    if cursor:
        value, oid = _decode_cursor(cursor)
        if col is Asset.object_id:
            q = q.where(Asset.object_id < oid if desc else Asset.object_id > oid)
        else:
            beyond = col < value if desc else col > value
            q = q.where(or_(beyond, and_(col == value, Asset.object_id > oid)))
    order = [col.desc() if desc else col.asc()]
    if col is not Asset.object_id:
        order.append(Asset.object_id.asc())
    rows = session.scalars(q.order_by(*order).limit(limit + 1)).all()
    more = len(rows) > limit
    rows = rows[:limit]
    next_cursor = None
    if more:
        last = rows[-1]
        key = {"confidence": last.confidence, "id": last.object_id, "label": last.label}[sort.lstrip("-")]
        next_cursor = _encode_cursor(key, last.object_id)
    return {"items": [_asset_public(a) for a in rows], "next_cursor": next_cursor}


@router.get("/assets/summary", response_model=schemas.InventorySummary)
def inventory_summary(scan: ScanDep, session: SessionDep):
    rows = session.execute(select(Asset.label, func.count()).where(Asset.scan_id == scan.id)
                           .group_by(Asset.label).order_by(Asset.label)).all()
    return {"job_id": scan.inventory_job_id, "total": sum(n for _, n in rows),
            "by_label": [{"label": lbl, "count": n} for lbl, n in rows]}


def _get_asset(session, scan: Scan, object_id: int) -> Asset:
    a = session.scalar(select(Asset).options(selectinload(Asset.observations))
                       .where(Asset.scan_id == scan.id, Asset.object_id == object_id))
    if a is None:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan.id}")
    return a


@router.get("/assets/{object_id}", response_model=schemas.AssetDetail)
def get_asset(scan: ScanDep, object_id: int, session: SessionDep, request: Request):
    a = _get_asset(session, scan, object_id)
    thumb = str(request.url_for("asset_thumbnail", scan_id=scan.id, object_id=object_id)) if a.thumbnail_key else None
    return {**_asset_public(a), "label_scores": a.label_scores, "n_masks": a.n_masks, "job_id": a.job_id,
            "views": [{"view": o.view, "bbox": (o.x, o.y, o.w, o.h), "score": o.score, "source": o.source}
                      for o in a.observations],
            "thumbnail_url": thumb}


@router.get("/assets/{object_id}/thumbnail", name="asset_thumbnail",
            responses={200: {"content": {"image/jpeg": {}}}}, response_class=Response)
def asset_thumbnail(scan: ScanDep, object_id: int, session: SessionDep, storage: StorageDep):
    a = _get_asset(session, scan, object_id)
    if not a.thumbnail_key:
        raise HTTPException(404, f"asset {object_id} has no thumbnail (its views have no images)")
    try:
        stream = storage.open(a.thumbnail_key)
    except KeyError:
        raise HTTPException(404, "thumbnail object missing from the store") from None
    return StreamingResponse(iter(stream), media_type="image/jpeg", background=None)


def _all_records(session, scan: Scan) -> list[inventory.AssetRecord]:
    rows = session.scalars(select(Asset).options(selectinload(Asset.observations))
                           .where(Asset.scan_id == scan.id).order_by(Asset.object_id)).all()
    return [asset_record(r) for r in rows]


@router.get("/exports/{fmt}", summary="The inventory as CSV, JSON or COCO detections",
            responses={200: {"content": {"text/csv": {}, "application/json": {}}}})
def export_inventory(scan: ScanDep, fmt: Literal["csv", "json", "coco"], session: SessionDep):
    recs = _all_records(session, scan)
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
