"""/v1/scans/{id}/assets: the inventory (filter, sort, cursor pages), one asset's details and
thumbnail, exports (CSV, JSON, COCO) and the result archive."""

from __future__ import annotations

import base64
import functools
import math
import json
import tarfile
import tempfile
from typing import Annotated, Literal

import orjson
from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import Response, StreamingResponse
from sqlalchemy import and_, bindparam, func, or_, select
from sqlalchemy.orm import selectinload

from services.api import schemas
from services.api.deps import OwnedScanId, ScanDep, SessionDep, StorageDep
from splatscan import inventory
from splatscan.infra import layout
from splatscan.infra.db import Asset, Observation, Scan, View
from splatscan.infra.records import asset_record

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


_A = Asset.__table__
_O = Observation.__table__
# Core columns (not ORM attributes): the hot path runs plain statements on a connection
_LIST_COLUMNS = (_A.c.object_id, _A.c.label, _A.c.confidence, _A.c.cx, _A.c.cy, _A.c.cz, _A.c.min_x,
                 _A.c.min_y, _A.c.min_z, _A.c.max_x, _A.c.max_y, _A.c.max_z, _A.c.n_gaussians)
_SORT_KEYS = {"confidence": _A.c.confidence, "id": _A.c.object_id, "label": _A.c.label}


def _asset_public(row) -> dict:
    """A row starting with _LIST_COLUMNS as AssetPublic's dict. (Rows are unpacked as tuples:
    attribute access on a Row costs more than the rest of building the page.)"""
    oid, label, conf, cx, cy, cz, x0, y0, z0, x1, y1, z1, n_gaussians = row[:13]
    return {"id": oid, "label": label, "confidence": conf, "center": (cx, cy, cz),
            "box": {"min": (x0, y0, z0), "max": (x1, y1, z1)}, "n_gaussians": n_gaussians}


def _json(body) -> Response:
    # bodies built here have the documented response model's shape: validating them through
    # pydantic again would cost more than the query
    return Response(orjson.dumps(body), media_type="application/json")


@functools.lru_cache(maxsize=256)
def _inventory_statement(n_labels: int, min_confidence: bool, box: bool, sort: str, cursor: bool):
    """The keyset-paginated statement of one query shape, built once (values are bound
    parameters: scan_id, labels, min_confidence, box_*, cursor_value, cursor_id, limit).
    It is served by the indexes ix_assets_scan_*."""
    key = sort.lstrip("-")
    col, desc = _SORT_KEYS[key], sort.startswith("-")
    q = select(*_LIST_COLUMNS).where(_A.c.scan_id == bindparam("scan_id"))
    if n_labels:
        q = q.where(_A.c.label.in_(bindparam("labels", expanding=True)))
    if min_confidence:
        q = q.where(_A.c.confidence >= bindparam("min_confidence"))
    if box:
        q = q.where(*(c.between(bindparam(f"box_lo{i}"), bindparam(f"box_hi{i}"))
                      for i, c in enumerate((_A.c.cx, _A.c.cy, _A.c.cz))))
    if cursor:
        value, oid = bindparam("cursor_value", type_=col.type), bindparam("cursor_id")
        if key == "id":
            q = q.where(_A.c.object_id < oid if desc else _A.c.object_id > oid)
        else:
            beyond = col < value if desc else col > value
            # the first bound is implied by the second; it lets the index range-scan from the cursor
            q = q.where(col <= value if desc else col >= value,
                        or_(beyond, and_(col == value, _A.c.object_id > oid)))
    order = [col.desc() if desc else col.asc()]
    if key != "id":
        order.append(_A.c.object_id.asc())
    return q.order_by(*order).limit(bindparam("limit"))


def _inventory_query(scan_id: str, label, min_confidence, box, sort: str, limit: int, cursor):
    """(statement, parameters) of one inventory page (``limit + 1`` rows: one tells whether
    there is a next page)."""
    params = {"scan_id": scan_id, "limit": limit + 1}
    if label:
        params["labels"] = list(label)
    if min_confidence is not None:
        params["min_confidence"] = min_confidence
    if box is not None:
        params.update({f"box_lo{i}": box[i] for i in range(3)} | {f"box_hi{i}": box[i + 3] for i in range(3)})
    if cursor is not None:
        value, params["cursor_id"] = cursor
        kind = {"confidence": (int, float), "label": (str,), "id": (object,)}[sort.lstrip("-")]
        if not isinstance(value, kind) or isinstance(value, bool):
            raise HTTPException(422, "cursor: not a cursor this API returned for this sort order")
        params["cursor_value"] = value
    stmt = _inventory_statement(len(label or ()), min_confidence is not None, box is not None, sort,
                                cursor is not None)
    return stmt, params


def _inventory_page(rows, sort: str, limit: int) -> dict:
    more = len(rows) > limit
    rows = rows[:limit]
    next_cursor = None
    if more:
        last = rows[-1]
        key = {"confidence": last.confidence, "id": last.object_id, "label": last.label}[sort.lstrip("-")]
        next_cursor = _encode_cursor(key, last.object_id)
    return {"items": [_asset_public(a) for a in rows], "next_cursor": next_cursor}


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
    q, params = _inventory_query(scan_id, label, min_confidence, _parse_box(box), sort, limit,
                                 _decode_cursor(cursor) if cursor else None)
    [rows] = await request.app.state.reads.fetch((q, params))
    return _json(_inventory_page(rows, sort, limit))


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


_DETAIL_COLUMNS = (*_LIST_COLUMNS, _A.c.id, _A.c.label_scores, _A.c.n_masks, _A.c.job_id, _A.c.thumbnail_key)
_DETAIL = select(*_DETAIL_COLUMNS).where(_A.c.scan_id == bindparam("scan_id"),
                                         _A.c.object_id == bindparam("object_id"))
# the asset's sightings, found by the same parameters (both statements go out together)
_SIGHTINGS = (select(_O.c.view, _O.c.x, _O.c.y, _O.c.w, _O.c.h, _O.c.score, _O.c.source)
              .join(_A, _A.c.id == _O.c.asset_id)
              .where(_A.c.scan_id == bindparam("scan_id"), _A.c.object_id == bindparam("object_id"))
              .order_by(_O.c.id))


def _asset_detail(found, views, scan_id: str, object_id: int) -> tuple[dict, bool]:
    if not found:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan_id}")
    a = found[0]
    body = {**_asset_public(a), "label_scores": {k: float(v) for k, v in (a.label_scores or {}).items()},
            "n_masks": a.n_masks, "job_id": a.job_id,
            "views": [{"view": o.view, "bbox": (o.x, o.y, o.w, o.h), "score": o.score, "source": o.source}
                      for o in views]}
    return body, bool(a.thumbnail_key)


@router.get("/assets/{object_id}", response_model=schemas.AssetDetail)
async def get_asset(scan_id: OwnedScanId, object_id: int, request: Request):
    params = {"scan_id": scan_id, "object_id": object_id}
    found, views = await request.app.state.reads.fetch((_DETAIL, params), (_SIGHTINGS, params))
    body, has_thumb = _asset_detail(found, views, scan_id, object_id)
    body["thumbnail_url"] = (str(request.url_for("asset_thumbnail", scan_id=scan_id, object_id=object_id))
                             if has_thumb else None)
    return _json(body)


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
