"""/v1/scans/{id}/assets: the inventory (filter, sort, cursor pages), one asset's details and
thumbnail, exports (CSV, JSON, COCO) and the result archive."""

from __future__ import annotations

import base64
import json
import math
from typing import Annotated, Literal

import orjson
from fastapi import APIRouter, HTTPException, Path, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response, StreamingResponse
from pydantic import BaseModel, Field
from sqlalchemy import select

from services.api import inventory_index, queries, schemas
from services.api.deps import AssetId, OwnedScanId, ScanDep, SessionDep, StorageDep
from services.api.downloads import IMMUTABLE, REVALIDATE, cached, content_disposition, etag_of, stream_tar_gz
from services.api.inventory_cache import MISSING
from services.api.routes import register as register_routes
from splatscan import inventory
from splatscan.infra import layout
from splatscan.infra.db import View
from splatscan.register import exports as register_exports

router = APIRouter(prefix="/scans/{scan_id}", tags=["assets"])
Sort = Literal["-confidence", "confidence", "id", "-id", "label", "-label"]
JOB_ID = "^[0-9a-f]{32}$"
JOB_DOC = "an inventory job of the scan (GET …/inventories); default: the latest job whose codebook stage succeeded"
JobQuery = Annotated[str | None, Query(description=JOB_DOC, pattern=JOB_ID)]


def _check_job(request: Request, session, scan_id: str, job: str | None) -> None:
    """404 unless ``job`` is an inventory job of the scan (remembered: a published inventory
    stays published)."""
    if job is None:
        return
    known = request.app.state.inventory_jobs
    if (scan_id, job) in known:
        return
    if not queries.has_inventory(session, scan_id=scan_id, job_id=job):
        raise HTTPException(404, f"job {job} has no inventory in scan {scan_id}")
    if len(known) > 100_000:
        known.clear()
    known.add((scan_id, job))


def _with_session(request: Request, scan_id: str, job: str | None) -> None:
    with request.app.state.sessions() as session:
        _check_job(request, session, scan_id, job)


async def _check_job_async(request: Request, scan_id: str, job: str | None) -> None:
    """``_check_job`` for the async routes: the database only for a (scan, job) not yet seen."""
    if job is not None and (scan_id, job) not in request.app.state.inventory_jobs:
        await run_in_threadpool(_with_session, request, scan_id, job)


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


def _json(request: Request, body, job: str | None) -> Response:
    # bodies built here have the documented response model's shape: validating them through
    # pydantic again would cost more than the query
    return cached(request, orjson.dumps(body), "application/json", immutable=job is not None)


def _page_body(rows, more: bool, sort: str) -> dict:
    """A page of rows starting in ``queries._LIST_COLUMNS`` order (object_id, label, confidence, …)
    and ending with ``queries.CHANGE_COLUMNS``, from the SQL path or the held inventory alike."""
    next_cursor = None
    if more and rows:
        object_id, label, confidence = rows[-1][:3]
        value = {"confidence": confidence, "id": object_id, "label": label}[sort.lstrip("-")]
        next_cursor = _encode_cursor(value, object_id)
    return {"items": [queries.asset_listed(r) for r in rows], "next_cursor": next_cursor}


class InventoryQuery(BaseModel):
    """The asset list's query (one model: validated in one pass, the hot route's largest cost
    was FastAPI validating eight separate parameters)."""
    label: list[str] | None = Field(None, description="keep these labels (repeatable)")
    min_confidence: float | None = Field(None, allow_inf_nan=False)
    box: str | None = Field(None, description="min_x,min_y,min_z,max_x,max_y,max_z: assets whose centre lies inside")
    sort: Sort = "-confidence"
    limit: int = Field(100, ge=1, le=1000)
    cursor: str | None = None
    job: str | None = Field(None, pattern=JOB_ID, description=JOB_DOC)
    storey: str | None = Field(None, max_length=32, description="keep the assets of this storey (the register's "
                                                                "ids, e.g. L0); 'unassigned': placed in none")
    room: str | None = Field(None, max_length=64, description="keep the assets of this room (e.g. L0-R01); "
                                                              "'unassigned': the assets the register placed in no room")
    change: list[schemas.AssetChange] | None = Field(None, description="keep the assets the latest comparison "
                                                                      "gave these change classes (repeatable; "
                                                                      "docs/rescans.md)")
    include_deleted: bool = Field(False, description="also list the assets inspectors deleted (each with "
                                                     "deleted: true; docs/corrections.md)")


@router.get("/assets", response_model=schemas.AssetsPublic)
async def list_assets(scan_id: OwnedScanId, request: Request, q: Annotated[InventoryQuery, Query()]):
    label, min_confidence, box, sort, limit, cursor, job = (q.label, q.min_confidence, q.box, q.sort, q.limit,
                                                            q.cursor, q.job)
    storey, room, changes, include_deleted = q.storey, q.room, q.change, q.include_deleted
    # the API's busiest route: async, the key and the scan's owner cached; the inventory held
    # in the process (else one statement through app.state.reads)
    await _check_job_async(request, scan_id, job)
    parsed_box, parsed_cursor = _parse_box(box), _decode_cursor(cursor) if cursor else None
    cache = request.app.state.inventory_cache
    current, token = await _current(request, scan_id)
    job_id = job if job is not None else current
    if job_id is None:  # no inventory yet
        return _json(request, {"items": [], "next_cursor": None, "next": None, "total": 0}, None)
    # an inventory job's pages change only with a register publish (placements) or a recorded
    # comparison (change classes), which change the token: rendered once per process, query and
    # token, and revalidated (a named job's too)
    key = (scan_id, job_id, tuple(label or ()), min_confidence, box, sort, limit, cursor, storey, room,
           tuple(changes or ()), include_deleted, token, str(request.base_url))
    hit = cache.page(key)
    if hit is None:
        index = await _index(request, scan_id, job_id, token)
        if index is not None:
            if parsed_cursor is not None:
                queries.check_cursor(sort, parsed_cursor)
            rows, more, total = index.page(labels=label, min_confidence=min_confidence, box=parsed_box, sort=sort,
                                           limit=limit, cursor=parsed_cursor, storey=storey, room=room,
                                           changes=changes, include_deleted=include_deleted)
            rows = [r[1:] for r in rows]  # the held rows start with the row id
        else:
            q, params = queries.inventory_page(scan_id=scan_id, job_id=job_id, labels=label,
                                               min_confidence=min_confidence, box=parsed_box, sort=sort, limit=limit,
                                               cursor=parsed_cursor, storey=storey, room=room, changes=changes,
                                               include_deleted=include_deleted)
            [rows] = await request.app.state.reads.fetch((q, params))
            rows, more, total = rows[:limit], len(rows) > limit, None
        page = {**_page_body(rows, more, sort), "total": total}
        page["next"] = (str(request.url.include_query_params(cursor=page["next_cursor"]))
                        if page["next_cursor"] else None)
        body = orjson.dumps(page)
        hit = (body, etag_of(body), page["next"])
        cache.put_page(key, *hit)
    return cached(request, hit[0], "application/json", immutable=False, etag=hit[1],
                  headers={"Link": f'<{hit[2]}>; rel="next"'} if hit[2] else None)


async def _index(request: Request, scan_id: str, job_id: str, token: str | None):
    """The job's inventory held in this process (loaded on first use: two statements, and
    again after a register publish or a recorded comparison changed ``token``), or None when
    it is too large to hold (the SQL path then answers)."""
    cache = request.app.state.inventory_cache

    def held():
        index = cache.index(scan_id, job_id)
        return index if index is not None and index.token == token else None

    index = held()
    if index is not None or cache.too_large(scan_id, job_id):
        return index
    async with cache.loading(scan_id, job_id):
        index = held()
        if index is None and not cache.too_large(scan_id, job_id):
            rows, sights = await request.app.state.reads.fetch(*inventory_index.statements(scan_id, job_id))
            index = await run_in_threadpool(inventory_index.InventoryIndex.load, job_id, rows, sights)
            index.token = token
            cache.put_index(scan_id, job_id, index)
            index = held()  # None when it was too large to hold
    return index


async def _current(request: Request, scan_id: str) -> tuple[str | None, str | None]:
    """The scan's current inventory job and register token: from the process's cache while
    the broker keeps it right (``inventory_cache.py``), else from the database."""
    cache = request.app.state.inventory_cache
    known = cache.current_job(scan_id)
    if known is not MISSING:
        return known
    generation = cache.generation(scan_id)
    [rows] = await request.app.state.reads.fetch(queries.current_inventory_job(scan_id=scan_id))
    found = (rows[0][0], rows[0][1]) if rows else (None, None)
    cache.set_current(scan_id, found, generation)
    return found


def job_of(request: Request, scan, session, job: str | None) -> str | None:
    _check_job(request, session, scan.id, job)
    return job or scan.inventory_job_id


@router.get("/assets/summary", response_model=schemas.InventorySummary)
def inventory_summary(scan: ScanDep, session: SessionDep, request: Request, job: JobQuery = None):
    job_id = job_of(request, scan, session, job)
    rows = queries.label_counts(session, scan_id=scan.id, job_id=job_id) if job_id else []
    return {"job_id": job_id, "total": sum(n for _, n in rows),
            "by_label": [{"label": lbl, "count": n} for lbl, n in rows]}


@router.get("/inventories", response_model=schemas.InventoriesPublic,
            summary="The scan's inventory jobs, newest first (each keeps its assets: read one with ?job=)")
def list_inventories(scan: ScanDep, session: SessionDep):
    return {"items": [{"job_id": j, "finished_at": t, "current": j == scan.inventory_job_id}
                      for j, t in queries.inventory_jobs(session, scan_id=scan.id)]}


def _detail_body(listed, label_scores, n_masks: int, job_id: str, sightings, corrected) -> dict:
    """An asset's details: ``listed`` starting in ``queries._LIST_COLUMNS`` order, ``sightings`` as
    (view, x, y, w, h, score, source) rows, ``corrected`` in queries.DETAIL_CORRECTION_COLUMNS'
    order; from the SQL path or the held inventory alike."""
    edited, deleted, attributes, _, origin = corrected
    return {**queries.asset_public(listed), "label_scores": {k: float(v) for k, v in (label_scores or {}).items()},
            "n_masks": n_masks, "job_id": job_id,
            "score_aggregate": inventory.score_aggregate(n_masks, float(listed[2])),
            "views": [{"view": v, "bbox": (x, y, w, h), "score": sc, "source": src}
                      for v, x, y, w, h, sc, src in sightings],
            "edited": bool(edited), "deleted": bool(deleted), "attributes": attributes or {}, "origin": origin}


def _placement_body(request: Request, scan_id: str, object_id: int, job_id: str, placed) -> dict:
    """An asset's register fields from ``placed`` (queries.REGISTER_COLUMNS' order; all None
    before the register ran on the job's result)."""
    storey, room, obox, global_id, room_position, bx, by, bz, evidence_key = placed
    url = request.url_for("asset_evidence", scan_id=scan_id, object_id=object_id).include_query_params(job=job_id)
    return {"storey": storey, "room": room, "obox": obox, "global_id": global_id, "room_position": room_position,
            "building_center": [bx, by, bz] if bx is not None else None,
            "evidence_url": str(url) if global_id is not None else None}


def asset_etag(body: dict) -> str:
    """An asset's ETag (what PATCH …/assets/{id} takes as If-Match): its representation, less the
    URLs (which name the host the client asked)."""
    return etag_of(orjson.dumps({k: v for k, v in body.items() if not k.endswith("_url")},
                                option=orjson.OPT_SORT_KEYS | orjson.OPT_NON_STR_KEYS))


def merged_away(scan_id: str, object_id: int, into: int) -> HTTPException:
    """410 for an asset an inspector merged into another (docs/corrections.md): the problem's
    ``merged_into`` and the X-Merged-Into header name it."""
    from services.api.problems import ProblemError

    return ProblemError(410, f"asset {object_id} of scan {scan_id} was merged into asset {into} "
                             f"(GET /v1/scans/{scan_id}/assets/{into})", headers={"X-Merged-Into": str(into)},
                        extensions={"merged_into": into})


def _change_statement(scan_id: str, job_id: str, object_id: int):
    from splatscan.infra.db import Asset

    return select(Asset.change, Asset.baseline_asset_id).where(
        Asset.scan_id == scan_id, Asset.job_id == job_id, Asset.object_id == object_id)


def _sql_detail(request: Request, scan_id: str, object_id: int, rows, sightings, change) -> dict:
    """The asset's details from queries.asset_detail's rows (404 without one, 410 merged away)."""
    if not rows:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan_id}")
    a = rows[0]
    if a.merged_into is not None:
        raise merged_away(scan_id, object_id, a.merged_into)
    body = _detail_body(a, a.label_scores, a.n_masks, a.job_id, sightings,
                        (a.edited, a.deleted, a.attributes, a.merged_into, a.origin))
    body.update(_placement_body(request, scan_id, object_id, body["job_id"], tuple(a)[-len(queries.REGISTER_COLUMNS):]))
    body.update(change)
    url = request.url_for("asset_thumbnail", scan_id=scan_id, object_id=object_id)
    body["thumbnail_url"] = str(url.include_query_params(job=body["job_id"])) if a.thumbnail_key else None
    return body


def asset_body(request: Request, session, scan_id: str, object_id: int, job_id: str | None) -> dict:
    """GET …/assets/{id}'s body through ``session`` (what an edit compares If-Match with, inside
    its transaction)."""
    (q1, p1), (q2, p2) = queries.asset_detail(scan_id=scan_id, object_id=object_id, job_id=job_id)
    rows, sightings = session.execute(q1, p1).all(), session.execute(q2, p2).all()
    change = session.execute(_change_statement(scan_id, rows[0].job_id, object_id)).first() if rows else None
    return _sql_detail(request, scan_id, object_id, rows, sightings,
                       {"change": change[0] if change else None, "baseline_asset_id": change[1] if change else None})


@router.get("/assets/{object_id}", response_model=schemas.AssetDetail,
            responses={410: {"model": schemas.Problem, "description": "merged into another asset (the detail and "
                                                                      "X-Merged-Into name it)"}})
async def get_asset(scan_id: OwnedScanId, object_id: AssetId, request: Request, job: JobQuery = None):
    await _check_job_async(request, scan_id, job)
    current, token = await _current(request, scan_id)
    job_id = job if job is not None else current
    index = await _index(request, scan_id, job_id, token) if job_id is not None else None
    if index is not None:
        found = index.detail(object_id)
        if found is None:
            raise HTTPException(404, f"asset {object_id} not found in scan {scan_id}")
        row, sightings = found
        if row[inventory_index.MERGED_INTO] is not None:
            raise merged_away(scan_id, object_id, row[inventory_index.MERGED_INTO])
        listed, (label_scores, n_masks, thumbnail_key) = row[1:14], row[14:17]
        corrected = (row[inventory_index.EDITED], row[inventory_index.DELETED], row[inventory_index.ATTRIBUTES],
                     *row[inventory_index.CORRECTION])
        body = _detail_body(listed, label_scores, n_masks, job_id, sightings, corrected)
        body.update(_placement_body(request, scan_id, object_id, job_id, row[inventory_index.REGISTER]))
        body.update(await _change_of(request, scan_id, job_id, object_id))
        url = request.url_for("asset_thumbnail", scan_id=scan_id, object_id=object_id)
        body["thumbnail_url"] = str(url.include_query_params(job=job_id)) if thumbnail_key else None
    else:
        rows, sightings = await request.app.state.reads.fetch(*queries.asset_detail(
            scan_id=scan_id, object_id=object_id, job_id=job_id))
        change = await _change_of(request, scan_id, rows[0].job_id, object_id) if rows else {}
        body = _sql_detail(request, scan_id, object_id, rows, sightings, change)
    # a register publish changes the placement, an edit the asset: revalidate
    return cached(request, orjson.dumps(body), "application/json", immutable=False, etag=asset_etag(body))


async def _change_of(request: Request, scan_id: str, job_id: str, object_id: int) -> dict:
    """The asset's change class and baseline asset id from the latest comparison (docs/rescans.md)."""
    rows = (await request.app.state.reads.fetch((_change_statement(scan_id, job_id, object_id), {})))[0]
    change, base_id = (rows[0][0], rows[0][1]) if rows else (None, None)
    return {"change": change, "baseline_asset_id": base_id}


@router.get("/assets/{object_id}/thumbnail", name="asset_thumbnail",
            responses={200: {"content": {"image/jpeg": {}}}}, response_class=Response)
def asset_thumbnail(scan: ScanDep, object_id: AssetId, session: SessionDep, storage: StorageDep, request: Request,
                    job: JobQuery = None):
    _check_job(request, session, scan.id, job)
    key = queries.asset_thumbnail_key(session, scan_id=scan.id, object_id=object_id, job_id=job)
    if not key:
        raise HTTPException(404, f"asset {object_id} has no thumbnail (its views have no images)")
    try:
        stream = storage.open(key)
    except KeyError:
        raise HTTPException(404, "thumbnail object missing from the store") from None
    return StreamingResponse(iter(stream), media_type="image/jpeg", background=None,
                             headers={"Cache-Control": IMMUTABLE} if job else None)


def _export_name(scan, job_id: str, suffix: str) -> str:
    return f"{scan.name or scan.id}-assets-{job_id[:8]}.{suffix}"


# the inventory's own exports (any codebook result); the register's are splatscan.register.exports.FORMATS
INVENTORY_FORMATS = {"json": ("JSON", "application/json"), "coco": ("COCO", "application/json")}


def export_listing() -> list[dict]:
    """Every format of GET …/exports/{fmt}, as GET /v1/export-formats lists them: the inventory's,
    then the register's (the CSV answers from the inventory while a result has no register)."""
    out = [{"name": n, "title": t, "media_type": m, "file_suffix": f"{n}.json" if n == "coco" else "json",
            "folder": False, "carries_changes": False, "needs": "inventory"} for n, (t, m) in INVENTORY_FORMATS.items()]
    for f in register_exports.FORMATS.values():
        out.append({**f.to_dict(), "needs": "inventory" if f.name == "csv" else "register"})
    return out


@router.get("/exports/{fmt}", response_class=Response,
            summary="The inventory as JSON or COCO detections, or the register's exports (IFC4, COBie, GeoJSON, "
                    "CSV, per-asset PLY, …: GET /v1/export-formats)",
            description="`json`, `coco`: the inventory. The register's formats (GET /v1/export-formats lists "
                        "them: `ifc`, `cobie` (.xlsx), `cobie-csv`, `geojson`, `ply`, the folders as a .zip; "
                        "docs/register.md) are built on the first request and kept; a result without a register "
                        "answers 409. `csv`: the register's CSV (storey, room and building-frame columns), or "
                        "the inventory CSV while the result has no register. An unknown format answers 404 with "
                        "the list.",
            responses={200: {"content": {"text/csv": {}, "application/json": {}, "application/zip": {},
                                         "application/x-step": {}}},
                       304: {"description": "the client's copy is current"},
                       404: {"model": schemas.Problem, "description": "no such format, or no inventory yet"},
                       409: {"model": schemas.Problem, "description": "no register: run the register stage"}})
def export_inventory(scan: ScanDep, fmt: Annotated[str, Path(max_length=64)], session: SessionDep,
                     storage: StorageDep, request: Request, job: JobQuery = None):
    if fmt in register_exports.FORMATS:
        if job_of(request, scan, session, job) is None and fmt == "csv":
            raise HTTPException(404, "the scan has no inventory yet: run a job through the codebook stage")
        fallback = (lambda job_id: _inventory_export(scan, "csv", session, request, job, job_id)) if fmt == "csv" \
            else None
        return register_routes.register_export(request, scan, fmt, session, storage, job, fallback=fallback)
    if fmt not in INVENTORY_FORMATS:
        names = [*INVENTORY_FORMATS, *register_exports.FORMATS]
        raise HTTPException(404, f"no export format {fmt!r}: the formats are {', '.join(names)} "
                                 "(GET /v1/export-formats)")
    job_id = job_of(request, scan, session, job)
    if job_id is None:
        raise HTTPException(404, "the scan has no inventory yet: run a job through the codebook stage")
    return _inventory_export(scan, fmt, session, request, job, job_id)


CORRECTED_HEADER = "X-Corrected-Assets"  # how many assets of the exported inventory inspectors corrected


def _inventory_export(scan, fmt: str, session, request: Request, job: str | None, job_id: str) -> Response:
    recs = queries.all_records(session, scan_id=scan.id, job_id=job_id)
    n_corrected = queries.corrected_count(session, scan_id=scan.id, job_id=job_id)
    if fmt == "csv":
        body, media = inventory.to_csv(recs).encode(), "text/csv; charset=utf-8"
    elif fmt == "json":  # each asset also says what inspectors changed (edited, attributes)
        fields = queries.correction_fields(session, scan_id=scan.id, job_id=job_id)
        body = orjson.dumps([{**d, **fields.get(d["object_id"], {})} for d in inventory.to_json(recs)])
        media = "application/json"
    else:
        sizes = {v.name: (v.width, v.height) for v in session.scalars(select(View).where(View.scan_id == scan.id))}
        coco = inventory.to_coco(recs, list(scan.classes), sizes)
        coco["info"] = {**coco.get("info", {}), "corrected_assets": n_corrected}
        body, media = orjson.dumps(coco), "application/json"
    name = _export_name(scan, job_id, "csv" if fmt == "csv" else f"{fmt}.json" if fmt == "coco" else "json")
    # the corrected inventory (docs/corrections.md): an edit changes the current job's export, named or not
    return cached(request, body, media, immutable=job is not None and job_id != scan.inventory_job_id,
                  headers={"Content-Disposition": content_disposition(name),
                           CORRECTED_HEADER: str(n_corrected)})


@router.get("/result", summary="The codebook result directory as a .tar.gz (streamed while it is built)",
            responses={200: {"content": {"application/gzip": {}}}}, response_class=Response)
def result_archive(scan: ScanDep, storage: StorageDep, session: SessionDep, request: Request, job: JobQuery = None):
    job_id = job_of(request, scan, session, job)
    if not job_id:
        raise HTTPException(404, "the scan has no codebook result yet")
    prefix = layout.result_prefix(scan.id, job_id) + "/"
    objects = [o for o in storage.list(prefix)  # not the exports the API built from it
               if not o.key[len(prefix):].startswith(layout.RESULT_EXPORTS + "/")]
    members = ((f"result/{o.key[len(prefix):]}", o.size, lambda key=o.key: storage.open(key)) for o in objects)
    headers = {"Content-Disposition": content_disposition(f"{scan.name or scan.id}-result-{job_id[:8]}.tar.gz"),
               "Cache-Control": IMMUTABLE if job else REVALIDATE}
    return StreamingResponse(stream_tar_gz(members), media_type="application/gzip", headers=headers)
