"""Inspectors' corrections of a scan's inventory (docs/corrections.md): edit an asset (label,
deletion, 3D box, attributes; ``If-Match`` with its ETag), add one the codebook missed, merge
assets, split one; the scan's edit log (who, when, what, before and after) with its reverts, and
the edits a newer inventory job could not take (conflicts).

Edits belong to the scan (``asset_edits``); the library (``splatscan.corrections``) says what
each does and re-anchors them onto a new job's assets; the asset rows of the current inventory
job hold the corrected inventory (``splatscan.infra.edits.sync_inventory``), so every read of the
inventory (lists, details, rooms, exports) serves it."""

from __future__ import annotations

import base64
import json
import logging
import threading
from collections import OrderedDict
from pathlib import Path as FsPath
from typing import Annotated, Any

from fastapi import APIRouter, Header, HTTPException, Path, Query, Request, status
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, Response
from sqlalchemy import func, or_, select

from services.api import schemas
from services.api.deps import AssetId, CurrentOrg, ScanDep, SessionDep
from services.api.idempotency import Idempotent, KeyHeader
from services.api.problems import ProblemError, field_error
from services.api.routes.assets import asset_body, asset_etag
from splatscan.errors import InputError, SplatScanError
from splatscan.infra import layout, scanstore
from splatscan.infra.db import ApiKey, AssetEdit, EditConflict, Organisation, Scan
from splatscan.infra.edits import Actor, record_edit, scan_edits, sync_inventory
from splatscan.infra.jobs import lock_scan
from splatscan.infra.keys import announce_inventory_change
from splatscan.infra.scrub import scrub_text
from splatscan.infra.storage import get_tree

router = APIRouter(prefix="/scans/{scan_id}", tags=["corrections"])
log = logging.getLogger(__name__)
IfMatch = Annotated[str | None, Header(alias="If-Match", description="the asset's ETag (GET …/assets/{id}): "
                                                                     "a stale one answers 412")]
_ERRORS = {404: "no such asset (or edit) in the scan", 409: "the edit does not apply to the asset as it is now "
           "(already deleted, the same label, a split box holding none of it, an edit reverted already, …)",
           410: "the asset was merged into another (X-Merged-Into names it)", 412: "If-Match is not the asset's "
           "current ETag: read it again", 422: "invalid request: errors names the field"}
# the result folders an edit reads (load_base): not the thumbnails, register, checks, comparisons, exports
_RESULT_SKIP = ("thumbnails/", "register/", "checks/", "comparisons/", "design/", layout.RESULT_EXPORTS + "/")
_SCAN_PARTS = ("scan.json", "sparse/", "gaussians.ply", "depth/")  # what add and split project into a view


def _responses(*codes: int) -> dict:
    return {c: {"model": schemas.Problem, "description": _ERRORS[c]} for c in codes}


# -- the library's state of a job, held per process (a job's result never changes) ----------------

_bases: OrderedDict[tuple[str, str], Any] = OrderedDict()
_local_lock = threading.Lock()


def _work(request: Request, scan_id: str) -> FsPath:
    return FsPath(request.app.state.settings.work_dir) / "api-corrections" / scan_id


def _base(request: Request, scan_id: str, job_id: str):
    """The job's ``splatscan.corrections.Base`` with the splat's centres (merges and splits refit
    boxes to them): its result and the scan's splat fetched once into this process's work folder,
    read once."""
    from splatscan.corrections import load_base

    scan = _scan_dir(request, scan_id)
    with _local_lock:
        hit = _bases.get((scan_id, job_id))
        if hit is not None:
            _bases.move_to_end((scan_id, job_id))
            return hit
        root = _work(request, scan_id) / "results" / job_id
        get_tree(request.app.state.storage, layout.result_prefix(scan_id, job_id), root, skip=_RESULT_SKIP)
        means = scan.gaussians().means if scan.path_gaussians.is_file() else None
        base = load_base(root, job=job_id, means=means)
        _bases[(scan_id, job_id)] = base
        while len(_bases) > 4:  # each holds the splat's centres (24 bytes a Gaussian)
            _bases.popitem(last=False)
        return base


def forget_scan(work_dir, scan_id: str) -> None:
    """A deleted scan: what this process mirrored and held of it for edits goes too."""
    import shutil

    with _local_lock:
        for key in [k for k in _bases if k[0] == scan_id]:
            del _bases[key]
        shutil.rmtree(FsPath(work_dir) / "api-corrections" / scan_id, ignore_errors=True)


def _scan_dir(request: Request, scan_id: str):
    """The scan's cameras and splat (what add and split project into a view), mirrored into this
    process's work folder."""
    from splatscan.scene import ScanDir

    root = _work(request, scan_id) / "scan"
    with _local_lock:
        for part in _SCAN_PARTS:
            scanstore.fetch(request.app.state.storage, scan_id, root, under=part)
    return ScanDir(root)


# -- who, and the errors of the library as problems ------------------------------------------------

def _actor(session, request: Request, org_id: int) -> Actor:
    token = request.headers.get("authorization", "").partition(" ")[2]
    key_id = token.split("_")[1] if token.count("_") >= 2 else ""
    row = session.execute(select(ApiKey.key_id, ApiKey.name, Organisation.name).join(
        Organisation, Organisation.id == ApiKey.org_id).where(ApiKey.key_id == key_id, ApiKey.org_id == org_id)).first()
    if row is None:
        raise HTTPException(401, "a valid API key is required (Authorization: Bearer …)")
    return Actor(row[0], row[1] or "", row[2])


def _problem(exc: InputError) -> HTTPException:
    from splatscan.corrections import AssetNotFound, AssetRedirected, EditRejected

    text = str(exc)
    if isinstance(exc, AssetRedirected):
        return ProblemError(410, text, headers={"X-Merged-Into": str(exc.into)}, extensions={"merged_into": exc.into})
    if isinstance(exc, AssetNotFound):
        return HTTPException(404, text)
    if isinstance(exc, EditRejected):
        return HTTPException(409, text)
    name, sep, message = text.partition(": ")
    field = name if sep and " " not in name else "body"
    return ProblemError(422, f"invalid request: {text}", [field_error("body", field, message if sep else text)])


def _etag_matches(if_match: str, etag: str) -> bool:
    return if_match.strip() == "*" or etag in [t.strip().removeprefix("W/") for t in if_match.split(",")]


# -- making edits ------------------------------------------------------------------------------------

def _apply(request: Request, scan_id: str, org_id: int, parse, comment: str | None, *, target: int | None = None,
           if_match: str | None = None, needs_scan: bool = False) -> tuple[list, Any, str]:
    """Parse, make and record the edits ``parse(scan)`` asks for on the scan's current inventory,
    under the scan's row lock (edits of one scan one at a time), and write the corrected
    inventory. Returns (the edits, the corrected inventory, the job)."""
    from splatscan.corrections import apply_edits, new_edit

    with request.app.state.sessions.begin() as s:
        if not lock_scan(s, scan_id):
            raise HTTPException(404, f"scan {scan_id} not found")
        scan = s.get(Scan, scan_id)
        job_id = scan.inventory_job_id
        if job_id is None:
            raise HTTPException(409, f"scan {scan_id} has no inventory to correct yet: run a job through the codebook "
                                     "stage")
        try:
            requests = parse(scan)
            if if_match is not None and target is not None:
                current = asset_body(request, s, scan_id, target, job_id)
                if not _etag_matches(if_match, asset_etag(current)):
                    raise HTTPException(412, f"If-Match {if_match} is not asset {target}'s current ETag (it was "
                                             f"changed since): GET /v1/scans/{scan_id}/assets/{target} again")
            actor = _actor(s, request, org_id)
            base = _base(request, scan_id, job_id)
            scan_dir = _scan_dir(request, scan_id) if needs_scan else None  # mirrored by _base already
            edits, made = scan_edits(s, scan_id), []
            for r in requests:
                e = new_edit(r, base, edits, scan=scan_dir, author=actor.author, comment=comment, job=job_id)
                record_edit(s, scan_id, job_id, e, actor)
                edits.append(e)
                made.append(e)
            corrected = apply_edits(base, edits)
        except InputError as exc:
            raise _problem(exc) from None
        except (ArithmeticError, ValueError) as exc:  # values the library could not compute with (logged)
            log.exception("scan %s: an edit request the corrections library could not compute", scan_id)
            raise ProblemError(422, f"invalid request: the edit could not be computed from these values ({exc})",
                               [field_error("body", "body", str(exc))]) from None
        except SplatScanError as exc:  # the stored scan or result is not what a job wrote: no server path
            raise HTTPException(500, f"the scan's stored files could not be read: {scrub_text(str(exc))}") from None
        sync_inventory(s, scan_id, job_id, corrected)
    _changed(request, scan_id)
    return made, corrected, job_id


def _changed(request: Request, scan_id: str) -> None:
    """This process and the others drop what they held of the scan's inventory."""
    request.app.state.inventory_cache.drop_scan(scan_id)
    settings = request.app.state.settings
    if settings.broker_url.startswith(("redis://", "rediss://")):
        announce_inventory_change(settings.broker_url, settings.queue_prefix, scan_id)


def _asset_response(request: Request, scan_id: str, object_id: int, made: list, status_code: int = 200,
                    location: bool = False) -> Response:
    with request.app.state.sessions() as s:
        body = asset_body(request, s, scan_id, object_id, None)
    headers = {"ETag": asset_etag(body), "X-Edit-Ids": ",".join(e.id for e in made)}
    if location:
        headers["Location"] = str(request.url_for("get_asset", scan_id=scan_id, object_id=object_id))
    return JSONResponse(body, status_code=status_code, headers=headers)


def _new_asset(made: list) -> int:
    """The asset an add or a split made: the last state of the edit's ``after``."""
    return made[-1].after[-1].id


@router.patch("/assets/{object_id}", response_model=schemas.AssetDetail,
              summary="Correct an asset: its label, deletion (or restoring), 3D box, attributes",
              description="Any of `label`, `box`, `attributes`, `deleted` (one edit each, in that order); `comment` "
                          "goes into the edit log. `If-Match` with the asset's ETag makes the edit conditional (412 "
                          "when the asset changed since). Answers the corrected asset with its new ETag; "
                          "`X-Edit-Ids` names the edits made (GET …/edits).",
              responses=_responses(409, 410, 412))
async def patch_asset(scan: ScanDep, object_id: AssetId, body: schemas.AssetPatch, org: CurrentOrg,
                      request: Request, if_match: IfMatch = None):
    from splatscan.corrections import parse_patch

    fields = body.model_dump(exclude_unset=True, exclude={"comment"})
    if isinstance(fields.get("box"), dict):  # {"box": null} goes on to the library, which names the field
        fields["box"] = {k: list(v) for k, v in fields["box"].items() if v is not None}
    scan_id = scan.id

    def parse(row):
        return parse_patch(object_id, fields, classes=list(row.classes))

    made, _, _ = await run_in_threadpool(_apply, request, scan_id, org.id, parse, body.comment, target=object_id,
                                         if_match=if_match)
    return await run_in_threadpool(_asset_response, request, scan_id, object_id, made)


def _post(request: Request, scan, org_id: int, route: str, key: str | None, body, produce, *,
          status_code: int = 201, location: bool = True) -> Response:
    """An edit POST: ``status_code`` and the asset it made or kept (with its Location where it is
    new), replayed for the same Idempotency-Key."""
    out = Idempotent(request.app.state.sessions, org_id, f"{route} {scan.id}", key, body).respond(status_code,
                                                                                                  produce)
    return _made_response(request, scan.id, out, status_code, location=location)


def _made_response(request: Request, scan_id: str, out, status_code: int, *, location: bool) -> Response:
    """``_made``'s answer as the response (a replayed one as it was first answered)."""
    replayed = isinstance(out, Response)
    if replayed:
        out = json.loads(bytes(out.body))
    headers = {"ETag": out["etag"], "X-Edit-Ids": out["edits"]}
    if location:
        headers["Location"] = str(request.url_for("get_asset", scan_id=scan_id, object_id=out["body"]["id"]))
    if replayed:
        headers["Idempotent-Replayed"] = "true"
    return JSONResponse(out["body"], status_code=status_code, headers=headers)


def _made(request: Request, scan_id: str, object_id: int, made: list) -> dict:
    with request.app.state.sessions() as s:
        body = asset_body(request, s, scan_id, object_id, None)
    return {"body": body, "etag": asset_etag(body), "edits": ",".join(e.id for e in made)}


def region_fields(body: schemas.AssetAdd | schemas.AssetSplit) -> dict:
    """The request's fields for the library, with its box and mask as plain lists."""
    fields = body.model_dump(exclude={"comment"}, exclude_none=True)
    if "box" in fields:
        fields["box"] = list(fields["box"])
    if "mask" in fields:
        fields["mask"] = {"size": list(fields["mask"]["size"]), "counts": fields["mask"]["counts"]}
    return fields


@router.post("/assets", status_code=status.HTTP_201_CREATED, response_model=schemas.AssetDetail,
             summary="Add an asset the codebook missed, from a box (or mask) drawn on one view",
             description="The box [x, y, w, h] or mask (a COCO RLE; pixels of `view`) is lifted into the splat: "
                         "the Gaussians the view shows there make the new asset's 3D box. Answers 201 with the "
                         "asset (Location).",
             responses=_responses(409))
def add_asset(scan: ScanDep, body: schemas.AssetAdd, org: CurrentOrg, request: Request,
              idempotency_key: KeyHeader = None):
    from splatscan.corrections import parse_add

    fields = region_fields(body)
    if "box" not in fields and "mask" not in fields:
        raise HTTPException(422, "box or mask: one is needed (the region of the view the new asset is in)")
    scan_id = scan.id

    def produce() -> dict:
        made, _, _ = _apply(request, scan_id, org.id, lambda row: [parse_add(fields,
                                                                                     classes=list(row.classes))],
                                    body.comment, needs_scan=True)
        return _made(request, scan_id, _new_asset(made), made)

    return _post(request, scan, org.id, "POST /v1/scans/assets", idempotency_key, body, produce)


@router.post("/assets/merge", response_model=schemas.AssetDetail,
             summary="Merge assets into one (the smallest id is kept; the others answer 410 naming it)",
             responses=_responses(404, 409, 410))
def merge_assets(scan: ScanDep, body: schemas.AssetMerge, org: CurrentOrg, request: Request,
                 idempotency_key: KeyHeader = None):
    from splatscan.corrections import parse_merge

    fields = body.model_dump(exclude={"comment"})
    scan_id = scan.id

    def produce() -> dict:
        made, _, _ = _apply(request, scan_id, org.id, lambda row: [parse_merge(fields)], body.comment)
        return _made(request, scan_id, min(body.asset_ids), made)

    return _post(request, scan, org.id, "POST /v1/scans/assets/merge", idempotency_key, body, produce,
                 status_code=200, location=False)


@router.post("/assets/{object_id}/split", status_code=status.HTTP_201_CREATED, response_model=schemas.AssetDetail,
             summary="Split an asset: the part under a box (or mask) drawn on one view becomes an asset of its own",
             description="`view` and `box` [x, y, w, h] or `mask` (a COCO RLE of the view's size). Answers 201 "
                         "with the new asset (Location); the asset split keeps the rest.",
             responses=_responses(409, 410))
def split_asset(scan: ScanDep, object_id: AssetId, body: schemas.AssetSplit, org: CurrentOrg, request: Request,
                idempotency_key: KeyHeader = None):
    from splatscan.corrections import parse_split

    fields = region_fields(body)
    scan_id = scan.id

    def produce() -> dict:
        made, _, _ = _apply(request, scan_id, org.id, lambda row: [parse_split(object_id, fields)],
                                    body.comment, needs_scan=True)
        return _made(request, scan_id, _new_asset(made), made)

    return _post(request, scan, org.id, f"POST /v1/scans/assets/{object_id}/split", idempotency_key, body, produce)


# -- the edit log -----------------------------------------------------------------------------------

def _state(doc: dict) -> dict:
    return {k: doc.get(k) for k in ("id", "label", "deleted", "bbox_min", "bbox_max", "center")} | {
        "attributes": doc.get("attributes") or {}}


def edit_public(row: AssetEdit) -> dict:
    doc = row.edit
    return {"id": row.edit_id, "kind": row.kind, "asset_ids": list(row.asset_ids or []), "job_id": row.job_id,
            "payload": doc.get("payload") or {}, "before": [_state(s) for s in doc.get("before") or []],
            "after": [_state(s) for s in doc.get("after") or []], "comment": row.comment,
            "author": {"key_id": row.key_id, "key_name": row.key_name, "org": row.org_name},
            "created_at": row.created_at, "reverts": row.reverts, "reverted_by": row.reverted_by}


def _cursor(row_id: int) -> str:
    return base64.urlsafe_b64encode(json.dumps([row_id]).encode()).decode().rstrip("=")


def _after(cursor: str) -> int:
    try:
        (row_id,) = json.loads(base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)))
        if not isinstance(row_id, int) or isinstance(row_id, bool):
            raise ValueError(cursor)
        return row_id
    except Exception:
        raise ProblemError(422, "cursor: not a cursor this API returned",
                           [field_error("query", "cursor", "not a cursor this API returned")]) from None


def _n_conflicts(session, scan) -> int:
    if scan.inventory_job_id is None:
        return 0
    return int(session.scalar(select(func.count()).select_from(EditConflict).where(
        EditConflict.scan_id == scan.id, EditConflict.job_id == scan.inventory_job_id)) or 0)


@router.get("/edits", response_model=schemas.EditsPublic,
            summary="The scan's edit log, newest first (cursor pages): who, when, what, before and after")
def list_edits(scan: ScanDep, session: SessionDep, request: Request,
               asset: Annotated[int | None, Query(ge=0, le=2**31 - 1, description="only the edits naming this asset "
                                                                                  "(ids of the job each was made "
                                                                                  "on)")] = None,
               kind: Annotated[str | None, Query(max_length=16, description="only edits of this kind")] = None,
               limit: Annotated[int, Query(ge=1, le=500)] = 100,
               cursor: Annotated[str | None, Query(description="next_cursor of the previous page")] = None):
    where = [AssetEdit.scan_id == scan.id]
    if asset is not None:  # the asset it names first, or one of the others (merged, split off, reverted)
        also = [i for i, ids in session.execute(select(AssetEdit.id, AssetEdit.asset_ids).where(
            AssetEdit.scan_id == scan.id, AssetEdit.kind.in_(("merge", "split", "add", "revert"))))
            if asset in (ids or [])]
        where.append(or_(AssetEdit.object_id == asset, AssetEdit.id.in_(also)))
    if kind is not None:
        where.append(AssetEdit.kind == kind)
    total = session.scalar(select(func.count()).select_from(AssetEdit).where(*where))
    q = select(AssetEdit).where(*where)
    if cursor:
        q = q.where(AssetEdit.id < _after(cursor))
    rows = session.scalars(q.order_by(AssetEdit.id.desc()).limit(limit + 1)).all()
    more, rows = len(rows) > limit, rows[:limit]
    next_cursor = _cursor(rows[-1].id) if more else None
    next_url = str(request.url.include_query_params(cursor=next_cursor)) if next_cursor else None
    body = {"items": [edit_public(r) for r in rows], "next_cursor": next_cursor, "next": next_url,
            "total": int(total or 0), "conflicts": _n_conflicts(session, scan)}
    return JSONResponse(schemas.EditsPublic.model_validate(body).model_dump(mode="json"),
                        headers={"Link": f'<{next_url}>; rel="next"'} if next_url else None)


@router.get("/edits/conflicts", response_model=schemas.ConflictsPublic,
            summary="The edits that did not apply to an inventory job (default: the current one), with why")
def list_conflicts(scan: ScanDep, session: SessionDep,
                   job: Annotated[str | None, Query(pattern="^[0-9a-f]{32}$",
                                                    description="an inventory job of the scan")] = None):
    job_id = job or scan.inventory_job_id
    rows = session.execute(select(EditConflict, AssetEdit).join(AssetEdit, AssetEdit.edit_id == EditConflict.edit_id)
                           .where(EditConflict.scan_id == scan.id, EditConflict.job_id == job_id)
                           .order_by(AssetEdit.id)).all() if job_id else []
    return {"job_id": job_id, "items": [{"edit": edit_public(e), "job_id": c.job_id, "reason": c.reason,
                                         "detail": c.detail} for c, e in rows]}


def _edit_row(session, scan_id: str, edit_id: str) -> AssetEdit:
    row = session.scalar(select(AssetEdit).where(AssetEdit.scan_id == scan_id, AssetEdit.edit_id == edit_id))
    if row is None:
        raise HTTPException(404, f"edit {edit_id} not found in scan {scan_id} (GET /v1/scans/{scan_id}/edits)")
    return row


@router.get("/edits/{edit_id}", response_model=schemas.EditPublic, summary="One edit of the log")
def get_edit(scan: ScanDep, edit_id: Annotated[str, Path(max_length=32)], session: SessionDep):
    return edit_public(_edit_row(session, scan.id, edit_id))


@router.post("/edits/{edit_id}/revert", status_code=status.HTTP_201_CREATED, response_model=schemas.EditPublic,
             summary="Undo an edit: a new edit (kind revert) that takes it back; reverting it again is a 409",
             responses=_responses(404, 409))
def revert_edit(scan: ScanDep, edit_id: Annotated[str, Path(max_length=32)], org: CurrentOrg, request: Request,
                session: SessionDep, body: schemas.EditRevert | None = None, idempotency_key: KeyHeader = None):
    from splatscan.corrections import parse_revert

    _edit_row(session, scan.id, edit_id)
    session.close()
    scan_id, comment = scan.id, body.comment if body else None

    def produce() -> dict:
        made, _, _ = _apply(request, scan_id, org.id, lambda row: [parse_revert({"edit": edit_id})], comment)
        with request.app.state.sessions() as s:
            return schemas.EditPublic.model_validate(edit_public(_edit_row(s, scan_id, made[-1].id))).model_dump(
                mode="json")

    out = Idempotent(request.app.state.sessions, org.id, f"POST /v1/scans/edits/revert {scan_id}", idempotency_key,
                     {"edit": edit_id, "comment": comment}).respond(201, produce)
    return out if isinstance(out, Response) else JSONResponse(out, status_code=201)
