"""The asset register over REST (docs/register.md): a result's rooms (with asset counts), one
room with its assets, an asset's evidence (best view, every sighting, the source frame) and
its crop, and the register exports (IFC, COBie, GeoJSON, CSV, PLY) built on first request and
kept in the object store. A result without a register answers 409 saying how to make one."""

from __future__ import annotations

import base64
import json
import shutil
import tempfile
import threading
import zipfile
from pathlib import Path
from typing import Annotated

import orjson
from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import Response, StreamingResponse
from sqlalchemy import func, select

from services.api import queries, schemas
from services.api.deps import AssetId, ScanDep, SessionDep, StorageDep
from services.api.downloads import REVALIDATE, cached, content_disposition, etag_of
from splatscan.compare.exports import export
from splatscan.infra import layout, scanstore
from splatscan.infra.db import Asset
from splatscan.infra.edits import last_edit
from splatscan.infra.storage import get_tree
from splatscan.register.exports import ExportFormat, export_format

router = APIRouter(prefix="/scans/{scan_id}", tags=["register"])
JOB_ID = "^[0-9a-f]{32}$"
JobQuery = Annotated[str | None, Query(description="an inventory job of the scan (GET …/inventories); default: "
                                                   "the current inventory", pattern=JOB_ID)]
_building: dict[str, threading.Lock] = {}  # one build per export object at a time in this process
_building_guard = threading.Lock()


def resolve_job_id(request: Request, scan, session, job: str | None) -> str:
    """The inventory job whose register is read; 409 when the scan has no codebook result."""
    from services.api.routes.assets import job_of

    job_id = job_of(request, scan, session, job)
    if job_id is None:
        raise HTTPException(409, f"scan {scan.id} has no codebook result yet, so no register: run a job through "
                                 "the codebook and register stages (POST /v1/scans/{id}/jobs)".replace("{id}", scan.id))
    return job_id


def no_register(scan_id: str, job_id: str) -> HTTPException:
    return HTTPException(409, f"the result of job {job_id} of scan {scan_id} has no register: run the register stage "
                              f"(POST /v1/scans/{scan_id}/jobs with {{\"from_stage\": \"register\", \"to_stage\": "
                              f"\"register\"}}; it registers the scan's current inventory)")


def _register(session, scan_id: str, job_id: str):
    reg = queries.register_row(session, scan_id=scan_id, job_id=job_id)
    if reg is None:
        raise no_register(scan_id, job_id)
    return reg


def _encode(room_id: str) -> str:
    return base64.urlsafe_b64encode(json.dumps([room_id]).encode()).decode().rstrip("=")


def _decode(cursor: str) -> str:
    try:
        (room_id,) = json.loads(base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)))
        if not isinstance(room_id, str):
            raise ValueError(cursor)
        return room_id
    except Exception:
        raise HTTPException(422, "cursor: not a cursor this API returned") from None


def _room_body(r, n_assets: int) -> dict:
    return {"id": r.room_id, "storey": r.storey, "name": r.name, "polygon": r.polygon, "area_m2": r.area_m2,
            "height": r.height, "n_assets": int(n_assets)}


def placed_asset(row) -> dict:
    """A row of queries._LIST_COLUMNS + queries.REGISTER_COLUMNS + queries.LISTED_TAIL as
    RoomAsset's dict (the change fields exactly as the asset list's, queries.asset_listed)."""
    n = len(queries._LIST_COLUMNS)
    storey, room, obox, global_id, room_position, bx, by, bz, _ = row[n:n + len(queries.REGISTER_COLUMNS)]
    return {**queries.asset_listed(row), "storey": storey, "room": room, "obox": obox, "global_id": global_id,
            "room_position": room_position, "building_center": [bx, by, bz] if bx is not None else None}


@router.get("/rooms", response_model=schemas.RoomsPublic, summary="The register's rooms, with their asset counts")
def list_rooms(scan: ScanDep, session: SessionDep, request: Request, job: JobQuery = None,
               storey: Annotated[str | None, Query(max_length=32, description="only this storey's rooms")] = None,
               limit: Annotated[int, Query(ge=1, le=1000)] = 100,
               cursor: Annotated[str | None, Query(description="next_cursor of the previous page")] = None):
    job_id = resolve_job_id(request, scan, session, job)
    _register(session, scan.id, job_id)
    rows, total = queries.rooms_page(session, scan_id=scan.id, job_id=job_id, storey=storey,
                                     after=_decode(cursor) if cursor else None, limit=limit)
    more, rows = len(rows) > limit, rows[:limit]
    n_unassigned = session.scalar(select(func.count()).select_from(Asset).where(
        Asset.job_id == job_id, Asset.scan_id == scan.id, queries.place_filter(Asset.room, "room", True),
        queries.visible()))
    next_cursor = _encode(rows[-1][0].room_id) if more else None
    next_url = str(request.url.include_query_params(cursor=next_cursor)) if next_cursor else None
    body = {"job_id": job_id,
            "storeys": [{"id": st.storey_id, "index": st.index, "elevation": st.elevation, "height": st.height}
                        for st in queries.storeys(session, scan_id=scan.id, job_id=job_id)],
            "items": [_room_body(r, n) for r, n in rows], "unassigned": int(n_unassigned or 0),
            "next_cursor": next_cursor, "next": next_url, "total": int(total or 0)}
    return cached(request, orjson.dumps(body), "application/json", immutable=False,
                  headers={"Link": f'<{next_url}>; rel="next"'} if next_url else None)


@router.get("/rooms/{room_id}", response_model=schemas.RoomDetail, summary="One room and its assets")
def get_room(scan: ScanDep, room_id: str, session: SessionDep, request: Request, job: JobQuery = None):
    job_id = resolve_job_id(request, scan, session, job)
    _register(session, scan.id, job_id)
    r = queries.room(session, scan_id=scan.id, job_id=job_id, room_id=room_id)
    if r is None:
        raise HTTPException(404, f"room {room_id} not found in the register of job {job_id} "
                                 f"(GET /v1/scans/{scan.id}/rooms lists them; assets in no room: "
                                 f"GET /v1/scans/{scan.id}/assets?room=unassigned)")
    assets = [placed_asset(a) for a in queries.room_assets(session, scan_id=scan.id, job_id=job_id, room_id=room_id)]
    body = {**_room_body(r, len(assets)), "job_id": job_id, "assets": assets}
    return cached(request, orjson.dumps(body), "application/json", immutable=False)


@router.get("/assets/{object_id}/evidence", name="asset_evidence", response_model=schemas.EvidencePublic,
            summary="The register's proof of an asset: its best view (with a crop), every sighting, the source frame")
def asset_evidence(scan: ScanDep, object_id: AssetId, session: SessionDep, request: Request, job: JobQuery = None):
    job_id = resolve_job_id(request, scan, session, job)
    _register(session, scan.id, job_id)
    found = queries.asset_evidence(session, scan_id=scan.id, job_id=job_id, object_id=object_id)
    if found is None:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan.id}")
    global_id, evidence, crop_key = found
    if evidence is None:
        raise HTTPException(404, f"asset {object_id} is not in the register of job {job_id}")
    best = evidence.get("best_view")
    crop_url = (str(request.url_for("asset_evidence_crop", scan_id=scan.id, object_id=object_id)
                    .include_query_params(job=job_id)) if crop_key else None)
    body = {"id": object_id, "job_id": job_id, "global_id": global_id,
            "best_view": ({k: best[k] for k in ("view", "mask", "bbox", "score")} | {"crop_url": crop_url}
                          if best else None),
            "sightings": evidence.get("sightings") or [], "source_frame": evidence.get("source_frame")}
    return cached(request, orjson.dumps(body), "application/json", immutable=False)


@router.get("/assets/{object_id}/evidence/crop.jpg", name="asset_evidence_crop", response_class=Response,
            responses={200: {"content": {"image/jpeg": {}}}, 304: {"description": "the client's copy is current"}},
            summary="The asset's evidence crop: its best view around the mask's box")
def asset_evidence_crop(scan: ScanDep, object_id: AssetId, session: SessionDep, storage: StorageDep, request: Request,
                        job: JobQuery = None):
    job_id = resolve_job_id(request, scan, session, job)
    reg = _register(session, scan.id, job_id)
    found = queries.asset_evidence(session, scan_id=scan.id, job_id=job_id, object_id=object_id)
    if found is None:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan.id}")
    key = found[2]
    if not key:
        raise HTTPException(404, f"asset {object_id} has no evidence crop (the register found no view of it)")
    return stream_object(request, storage, key, "image/jpeg", etag_of(f"{reg.token}:{key}".encode()), None,
                   missing="evidence crop missing from the object store")


def stream_object(request: Request, storage, key: str, media_type: str, etag: str, filename: str | None, *,
                  missing: str):
    headers = {"ETag": etag, "Cache-Control": REVALIDATE}
    inm = request.headers.get("if-none-match")
    if inm and (inm.strip() == "*" or etag in [t.strip().removeprefix("W/") for t in inm.split(",")]):
        return Response(status_code=304, headers=headers)
    try:
        stream = storage.open(key)
    except KeyError:
        raise HTTPException(404, missing) from None
    if filename:
        headers["Content-Disposition"] = content_disposition(filename)
    info = storage.stat(key)
    if info is not None:
        headers["Content-Length"] = str(info.size)
    return StreamingResponse(iter(stream), media_type=media_type, headers=headers)


# what the corrections read of the scan (the splat's centres refit merged and split boxes)
CORRECTION_SCAN_FILES = ("scan.json", "sparse/", "gaussians.ply")


def media_type(fmt: ExportFormat) -> str:
    media = fmt.download_media_type
    return f"{media}; charset=utf-8" if media.startswith("text/") and "charset" not in media else media


def register_export(request: Request, scan, fmt: str, session, storage, job: str | None, *,
                    fallback=None) -> Response:
    """Format ``fmt`` of the job's register: built once (the scan and the result fetched from
    the object store into a temporary folder, the exporter run on this worker thread), kept
    under the result prefix (``exports/<register token>/``) so later requests stream it.
    ``fallback``: what answers when the result has no register (the inventory CSV), else 409."""
    f = export_format(fmt)
    job_id = resolve_job_id(request, scan, session, job)
    reg = queries.register_row(session, scan_id=scan.id, job_id=job_id)
    if reg is None:
        if fallback is not None:
            return fallback(job_id)
        raise no_register(scan.id, job_id)
    n_corrected = queries.corrected_count(session, scan_id=scan.id, job_id=job_id)
    token, scan_id, name = reg.token, scan.id, scan.name or scan.id
    edit = last_edit(session, scan_id) if job_id == scan.inventory_job_id else None
    if edit is not None:  # the corrected inventory: built again after every edit
        token = f"{token}-{edit.edit_id}"
    session.close()  # no database connection is held while the export builds
    key = f"{layout.export_prefix(scan_id, job_id)}/{token}/{f.file_name(f.name)}"
    etag = etag_of(f"{job_id}:{token}:{fmt}".encode())
    inm = request.headers.get("if-none-match")
    if not (inm and etag in [t.strip().removeprefix("W/") for t in inm.split(",")]) and storage.stat(key) is None:
        with _building_guard:
            lock = _building.setdefault(key, threading.Lock())
        with lock:
            if storage.stat(key) is None:
                _build(storage, scan_id, job_id, f, key, request.app.state.sessions if edit is not None else None)
        _building.pop(key, None)
    response = stream_object(request, storage, key, media_type(f), etag,
                             f.file_name(f"{name}-register-{job_id[:8]}"),
                             missing="the built export is missing from the object store; ask again")
    response.headers["X-Corrected-Assets"] = str(n_corrected)
    return response


def _build(storage, scan_id: str, job_id: str, fmt: ExportFormat, key: str, sessions=None) -> None:
    """Fetch what the export reads (its ``scan_files`` of the scan, the result without its built
    exports), correct it with the scan's edits when ``sessions`` is given
    (``splatscan.infra.edits.corrected_results``: the register too when it predates the latest
    edit), write it with the result's comparison applied, and store the file (a folder zipped)."""
    from splatscan.infra.edits import corrected_results

    tmp = Path(tempfile.mkdtemp(prefix="splatscan-export-"))
    try:
        scan_root, result_dir = tmp / "scan", tmp / "result"
        for part in dict.fromkeys((*fmt.scan_files, *(CORRECTION_SCAN_FILES if sessions is not None else ()))):
            scanstore.fetch(storage, scan_id, scan_root, under=part)
        get_tree(storage, layout.result_prefix(scan_id, job_id), result_dir, skip=(layout.RESULT_EXPORTS + "/",))
        if sessions is not None:
            result_dir = corrected_results(sessions, scan_id, job_id, scan_root, result_dir)
        out = tmp / "out" / (fmt.name if fmt.folder else fmt.file_name(fmt.name))
        out.parent.mkdir(parents=True)
        written = [Path(p) for p in export(fmt.name, scan_root, result_dir, out)]
        if fmt.folder:
            files = sorted(p for p in out.rglob("*") if p.is_file()) if out.is_dir() else \
                sorted(p for p in written if p.is_file())
            base = out if out.is_dir() else out.parent
            built = tmp / "export.zip"
            with zipfile.ZipFile(built, "w", zipfile.ZIP_DEFLATED) as z:
                for p in files:
                    z.write(p, p.relative_to(base).as_posix())
        else:
            built = out if out.is_file() else next(p for p in written if p.is_file())
        storage.put_file(key, built)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
