"""/v1/scans/{id}/video/uploads: resumable multipart uploads of the 360° video.

On S3/MinIO every part goes straight to the store through a pre-signed PUT URL (the video's
bytes never pass through the API); on the local folder store (``splatscan serve``) the part
URLs point at this router's part route, authorised by a signature in the URL as a
pre-signed URL is, so one client serves both. The GET says which parts the store holds, so a
client resumes from the store's own state. Uploads past ``upload_expiry_s`` are aborted by
``multipart.sweep_expired`` whenever any upload starts; on S3 the bucket's lifecycle rule
(docs/service.md) frees the parts of any left behind."""

from __future__ import annotations

import hashlib
import hmac
import time
from pathlib import PurePosixPath
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request, Response, status
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.requests import ClientDisconnect

from services.api.deps import ScanDep, SessionDep, SettingsDep, StorageDep
from services.api.routes.scans import end_transaction, no_active_job, probe_video, replace_video, video_name
from splatscan.errors import InputError
from splatscan.infra import layout, multipart
from splatscan.infra.db import Organisation
from splatscan.infra.ranged import StoreVideo
from splatscan.infra.storage import LocalStorage

router = APIRouter(prefix="/scans", tags=["scans"])
URLS_PER_RESPONSE = 1000  # the rest come from the next GET
PROBE_BLOCK = 1024 * 1024  # the completion's probe reads the stored video in ranges this long


class UploadCreate(BaseModel):
    filename: str = Field(max_length=255, description="original name; its suffix is kept (.mp4, .mov, …)")
    size: int = Field(ge=1, description="the file's exact size in bytes")
    sha256: str | None = Field(None, pattern="^[0-9a-fA-F]{64}$",
                               description="the whole file's SHA-256, checked by the ingestion stage")
    part_size: int | None = Field(None, description=f"bytes per part ({multipart.MIN_PART}–{multipart.MAX_PART}; "
                                                    "default: the server's choice)")


class PartUrl(BaseModel):
    number: int
    url: str
    method: str = "PUT"
    size: int


class PartDone(BaseModel):
    number: int
    size: int
    etag: str


class UploadState(BaseModel):
    upload_id: str
    key: str
    size: int
    part_size: int
    part_count: int
    expires_at: float
    parts_done: list[PartDone] = []
    parts: list[PartUrl] = Field([], description=f"missing parts with fresh URLs (at most {URLS_PER_RESPONSE}; "
                                                 "GET the upload again for the rest)")


class UploadDone(BaseModel):
    key: str
    bytes: int
    sha256: str | None
    verified: bool


def _part_signature(secret: str, scan_id: str, upload_id: str, number: int, expires: int) -> str:
    msg = f"{scan_id}:{upload_id}:{number}:{expires}".encode()
    return hmac.new(secret.encode(), msg, hashlib.sha256).hexdigest()


def _part_urls(request: Request, storage, settings, record: multipart.UploadRecord,
               numbers: list[int]) -> list[dict]:
    urls = []
    expires = int(time.time()) + settings.presign_expiry_s
    for n in numbers[:URLS_PER_RESPONSE]:
        url = multipart.presigned_part_url(storage, record, n, settings.presign_expiry_s)
        if url is None:  # the local store: this API receives the part
            sig = _part_signature(settings.api_key_pepper, record.scan_id, record.upload_id, n, expires)
            path = request.app.url_path_for("put_upload_part", scan_id=record.scan_id,
                                            upload_id=record.upload_id, number=str(n))
            url = f"{str(request.base_url).rstrip('/')}{path}?expires={expires}&signature={sig}"
        urls.append({"number": n, "url": url, "method": "PUT", "size": record.part_length(n)})
    return urls


def _state(request: Request, storage, settings, record: multipart.UploadRecord) -> dict:
    done = multipart.parts_done(storage, record)
    have = {p.number for p in done}
    missing = [n for n in range(1, record.part_count + 1) if n not in have]
    return {"upload_id": record.upload_id, "key": record.key, "size": record.size, "part_size": record.part_size,
            "part_count": record.part_count, "expires_at": record.expires_at,
            "parts_done": [{"number": p.number, "size": p.size, "etag": p.etag} for p in done],
            "parts": _part_urls(request, storage, settings, record, missing)}


def _record_or_404(storage, scan_id: str, upload_id: str) -> multipart.UploadRecord:
    record = multipart.read_record(storage, scan_id, upload_id)
    if record is None or record.expires_at <= time.time():
        raise HTTPException(404, f"upload {upload_id} of scan {scan_id} not found (completed, aborted or "
                                 "expired): start a new one with POST /v1/scans/{id}/video/uploads")
    return record


@router.post("/{scan_id}/video/uploads", status_code=status.HTTP_201_CREATED, response_model=UploadState,
             summary="Start a resumable upload of the video: PUT each part's bytes to its URL, then POST "
                     "…/complete (GET the upload for what the store holds and fresh URLs)")
def create_upload(scan: ScanDep, body: UploadCreate, request: Request, session: SessionDep, storage: StorageDep,
                  settings: SettingsDep):
    _check_org_limit(session, settings, scan, body.size)
    suffix = PurePosixPath(video_name(body.filename)).suffix
    upload_id = multipart.new_upload_id()
    # a key of its own: the scan's current video stays until this one is complete and probed
    key = layout.source_key(scan.id, f"video-{upload_id[:8]}{suffix}")
    try:
        part_size = multipart.choose_part_size(body.size, body.part_size, settings.upload_part_bytes)
    except InputError as exc:
        raise HTTPException(422, str(exc)) from None
    multipart.sweep_expired(storage)  # every scan's, deleted ones' too (uploads are rare; the records few)
    record = multipart.create(storage, scan.id, key, body.filename, body.size, part_size,
                              body.sha256.lower() if body.sha256 else None, settings.upload_expiry_s, upload_id)
    return _state(request, storage, settings, record)


def _gib(n: int) -> str:
    return f"{n / 1024**3:.1f} GiB"


def _check_org_limit(session, settings, scan, size: int) -> None:
    """413 before any byte is sent when ``size`` is over the organisation's video limit
    (``org_max_upload_bytes`` by organisation name, else ``max_upload_bytes``)."""
    org = session.get(Organisation, scan.org_id)
    name = org.name if org is not None else str(scan.org_id)
    own = settings.org_max_upload_bytes.get(name)
    limit = own if own is not None else settings.max_upload_bytes
    if size > limit:
        setting = "its entry in SPLATSCAN_ORG_MAX_UPLOAD_BYTES" if own is not None else \
            f"SPLATSCAN_ORG_MAX_UPLOAD_BYTES='{{\"{name}\": BYTES}}' (or SPLATSCAN_MAX_UPLOAD_BYTES for everyone)"
        raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE,
                            f"size: {size} bytes ({_gib(size)}) is over organisation '{name}''s upload limit of "
                            f"{limit} bytes ({_gib(limit)}); the server's administrator raises it with {setting}")


@router.get("/{scan_id}/video/uploads/{upload_id}", response_model=UploadState,
            summary="What the store holds of the upload (parts_done) and the missing parts with fresh URLs")
def get_upload(scan: ScanDep, upload_id: str, request: Request, storage: StorageDep, settings: SettingsDep):
    return _state(request, storage, settings, _record_or_404(storage, scan.id, upload_id))


@router.post("/{scan_id}/video/uploads/{upload_id}/complete", response_model=UploadDone,
             summary="Assemble the video from its parts and make it the scan's video (its SHA-256 is "
                     "checked by the ingestion stage, which reads it anyway)")
def complete_upload(scan: ScanDep, upload_id: str, session: SessionDep, storage: StorageDep):
    record = _record_or_404(storage, scan.id, upload_id)
    no_active_job(session, scan)
    end_transaction(session)
    try:
        size = multipart.complete(storage, record)
    except multipart.MissingParts as exc:
        raise HTTPException(409, str(exc)) from None
    _probe_or_delete(storage, record, size)
    replace_video(session, storage, scan.id, record.key, size, record.sha256, verified=False)
    return {"key": record.key, "bytes": size, "sha256": record.sha256, "verified": False}


def _probe_or_delete(storage, record: multipart.UploadRecord, size: int) -> None:
    """422 unless the assembled file opens as a 2:1 360° video whose first frame decodes (the
    ingestion stage's reader, over ranges of the stored object); a refused file is deleted,
    so its parts are freed and the scan keeps the video it had."""
    try:
        probe_video(StoreVideo(storage, record.key, size, block=PROBE_BLOCK), record.filename)
    except HTTPException as exc:
        storage.delete(record.key)
        raise HTTPException(422, f"{exc.detail}; the uploaded file was deleted: upload the stitched 360° "
                                 "video (2:1 equirectangular, e.g. .mp4) instead") from None


@router.delete("/{scan_id}/video/uploads/{upload_id}", status_code=status.HTTP_204_NO_CONTENT,
               response_class=Response, summary="Abort the upload and free its parts")
def abort_upload(scan: ScanDep, upload_id: str, storage: StorageDep) -> Response:
    multipart.abort(storage, _record_or_404(storage, scan.id, upload_id))
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.put("/{scan_id}/video/uploads/{upload_id}/parts/{number}", response_model=PartDone,
            summary="One part's bytes (the local folder store only; the URL comes signed from the upload's "
                    "POST or GET, as S3's pre-signed URLs do)")
async def put_upload_part(scan_id: str, upload_id: str, number: int, request: Request, storage: StorageDep,
                          settings: SettingsDep, expires: Annotated[int, Query()],
                          signature: Annotated[str, Query(max_length=64)]):
    expected = _part_signature(settings.api_key_pepper, scan_id, upload_id, number, expires)
    # as bytes: a signature with non-ASCII characters is simply wrong (compare_digest refuses such str)
    if not hmac.compare_digest(expected.encode(), signature.encode()) or expires < time.time():
        raise HTTPException(403, "the part URL's signature is wrong or expired: GET the upload for a fresh URL")
    if not isinstance(storage, LocalStorage):
        raise HTTPException(409, "this server's store takes parts directly: PUT to the URL the upload gave")
    record = await run_in_threadpool(_record_or_404, storage, scan_id, upload_id)
    if not 1 <= number <= record.part_count:
        raise HTTPException(422, f"part {number}: the upload has parts 1–{record.part_count}")
    try:
        part = await multipart.receive_local_part(storage, record, number, request.stream(),
                                                  request.headers.get("content-md5"))
    except InputError as exc:
        raise HTTPException(422, str(exc)) from None
    except ClientDisconnect:  # the client went away mid-part: nothing was stored, it sends the part again
        raise HTTPException(400, f"part {number}: the connection closed before the part's end") from None
    return JSONResponse({"number": part.number, "size": part.size, "etag": part.etag},
                        headers={"ETag": f'"{part.etag}"'})  # as S3 answers a part
