"""/v1/scans: create and list scans, upload the video (streamed or pre-signed), import a
reconstruction or ground truth as an archive."""

from __future__ import annotations

import json
import shutil
import tempfile
from functools import partial
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Query, Request, Response, status
from fastapi.concurrency import run_in_threadpool
from sqlalchemy import func, select

from services.api import pages, schemas
from services.api.deps import CurrentOrg, ScanDep, SessionDep, SettingsDep, StorageDep
from services.api.idempotency import Idempotent, KeyHeader
from services.api.routes.edits import forget_scan
from services.api.uploads import check_checksum, extract_archive, receive_to_file, remove
from splatscan.errors import SplatScanError
from splatscan.infra import layout, scanstore
from splatscan.infra.db import Job, Scan
from splatscan.infra.jobs import active_job, lock_scan
from splatscan.infra.keys import announce_inventory_change
from splatscan.infra.layout import local_scan_dir
from splatscan.scene.gaussians import validate_ply
from splatscan.scene.scandir import SCAN_FORMAT, ScanDir

router = APIRouter(prefix="/scans", tags=["scans"])
VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".avi", ".insv", ".360")
Sha256Header = Annotated[str | None, Header(alias="X-Content-SHA256", pattern="^[0-9a-fA-F]{64}$",
                                            description="optional: the body's SHA-256; a mismatch is refused")]


@router.post("", status_code=status.HTTP_201_CREATED, response_model=schemas.ScanPublic)
def create_scan(body: schemas.ScanCreate, session: SessionDep, org: CurrentOrg, request: Request,
                idempotency_key: KeyHeader = None):
    def create() -> dict:
        scan = Scan(org_id=org.id, name=body.name, classes=body.classes)
        session.add(scan)
        session.commit()
        return schemas.ScanPublic.model_validate(scan).model_dump(mode="json")

    return Idempotent(request.app.state.sessions, org.id, "POST /v1/scans", idempotency_key, body).respond(201, create)


@router.get("", response_model=schemas.ScansPublic, summary="The organisation's scans, newest first (cursor pages)")
def list_scans(request: Request, response: Response, session: SessionDep, org: CurrentOrg,
               limit: Annotated[int, Query(ge=1, le=500)] = 100,
               cursor: Annotated[str | None, Query(description="next_cursor of the previous page")] = None):
    q = select(Scan).where(Scan.org_id == org.id)
    if (after := pages.after_cursor(Scan.created_at, Scan.id, cursor)) is not None:
        q = q.where(after)
    rows = session.scalars(q.order_by(Scan.created_at.desc(), Scan.id.desc()).limit(limit + 1)).all()
    total = session.scalar(select(func.count()).select_from(Scan).where(Scan.org_id == org.id))  # ix_scans_org_created
    return pages.page(rows, limit, total, request, response)


@router.get("/{scan_id}", response_model=schemas.ScanPublic)
def get_scan(scan: ScanDep) -> Scan:
    return scan


@router.delete("/{scan_id}", status_code=status.HTTP_204_NO_CONTENT, response_class=Response,
               summary="Delete the scan: its files, results and inventories in the store, then its rows "
                       "(refused while a job runs on it)")
async def delete_scan(scan: ScanDep, session: SessionDep, storage: StorageDep, request: Request) -> Response:
    scan_id = scan.id
    await run_in_threadpool(_delete_scan, session, storage, scan, Path(request.app.state.settings.work_dir))
    request.app.state.scan_cache.clear()  # its ownership entry
    request.app.state.inventory_cache.drop_scan(scan_id)
    await run_in_threadpool(announce_inventory_change, request.app.state.settings.broker_url,
                            request.app.state.settings.queue_prefix, scan_id)  # the other API processes
    return Response(status_code=status.HTTP_204_NO_CONTENT)


def _delete_scan(session, storage, scan: Scan, work_dir: Path) -> None:
    """Under the scan's row lock, held to the end (a job started meanwhile waits and then finds
    no scan, instead of being deleted under its worker): no active job, then the objects (a
    failure half-way leaves the scan listed, and DELETE can be sent again), then the rows;
    then the local copy a worker sharing this server's work folder (``splatscan serve``) made."""
    if not lock_scan(session, scan.id):
        raise HTTPException(404, f"scan {scan.id} not found")
    no_active_job(session, scan)
    storage.delete_prefix(layout.scan_root(scan.id))
    _delete_rows(session, scan.id)
    shutil.rmtree(local_scan_dir(work_dir, scan.id), ignore_errors=True)
    forget_scan(work_dir, scan.id)  # the corrections' mirror of its result and splat


def _delete_rows(session, scan_id: str) -> None:
    from sqlalchemy import delete

    from splatscan.infra.db import Asset, AssetEdit, EditConflict, Evaluation, StageRun, View

    # explicit, so that SQLite (embedded mode) needs no ON DELETE CASCADE support to be complete
    jobs = select(Job.id).where(Job.scan_id == scan_id)
    session.execute(delete(StageRun).where(StageRun.job_id.in_(jobs)))
    for model in (Asset, View, Evaluation, EditConflict, AssetEdit):
        session.execute(delete(model).where(model.scan_id == scan_id))
    session.execute(delete(Job).where(Job.scan_id == scan_id))
    session.execute(delete(Scan).where(Scan.id == scan_id))
    session.commit()


def no_active_job(session, scan: Scan) -> None:
    """409 while a job runs on the scan: its stages read and replace the same files."""
    active = active_job(session, scan.id)
    if active is not None:
        raise HTTPException(409, f"job {active.id} is {active.status} on this scan; cancel it or wait before "
                                 "replacing its files")


def end_transaction(session) -> None:
    """Release the request's database transaction before a long transfer (a transaction open
    through an upload holds its locks and a connection for minutes); the row stays loaded."""
    session.commit()


def replace_video(session, storage, scan_id: str, key: str, n: int, digest: str | None, *,
                   verified: bool = True) -> None:
    """Point the scan at its new video (a fresh transaction) and delete a previous video
    stored under another name. ``verified``: ``digest`` was computed from the bytes (else it
    is what the client claims, or None, and ingestion checks it)."""
    scan = session.get(Scan, scan_id)
    old = scan.video_key
    scan.video_key, scan.video_bytes, scan.video_sha256 = key, n, digest
    scan.video_verified = verified
    session.commit()
    if old and old != key:
        storage.delete(old)


def video_name(filename: str) -> str:
    suffix = Path(filename).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise HTTPException(422, f"filename '{filename}': expected a video ({', '.join(VIDEO_SUFFIXES)})")
    return f"video{suffix}"


def probe_video(path: Path, filename: str) -> None:
    """422 unless the file opens as a 2:1 equirectangular video whose first frame decodes
    (the ingestion stage's own reader, so what passes here ingests)."""
    from splatscan.capture.sources import VideoSource

    try:
        source = VideoSource(path, fps=1.0)
        try:
            next(iter(source))
        finally:
            source._container.close()
    except StopIteration:
        raise HTTPException(422, f"video '{filename}': no decodable frame") from None
    except SplatScanError as exc:
        problem = str(exc).replace(f"{path}: ", "").replace(str(path), filename)
        raise HTTPException(422, f"video '{filename}': {problem}") from None


@router.put("/{scan_id}/video", response_model=schemas.UploadPublic,
            summary="Upload the 360° video as the raw request body (streamed to the object store)")
async def upload_video(scan: ScanDep, request: Request, session: SessionDep, storage: StorageDep,
                       settings: SettingsDep, sha256: Sha256Header = None,
                       filename: Annotated[str, Query(description="original name; its suffix is kept",
                                                      max_length=255)] = "video.mp4"):
    key = layout.source_key(scan.id, video_name(filename))
    no_active_job(session, scan)
    end_transaction(session)
    path, n, digest = await receive_to_file(request, settings.max_upload_bytes, settings.work_dir / "uploads")
    try:
        check_checksum(sha256, digest)
        await run_in_threadpool(probe_video, path, filename)  # refuse a broken video before storing it
        await run_in_threadpool(storage.put_file, key, path)
    finally:
        remove(path)
    await run_in_threadpool(replace_video, session, storage, scan.id, key, n, digest)
    return {"key": key, "bytes": n, "sha256": digest, "verified": True}


@router.post("/{scan_id}/video/upload-url", response_model=schemas.UploadUrlPublic,
             summary="A pre-signed upload straight to the object store: POST `fields` and then the file "
                     "(multipart/form-data, the file last) to `url`; the store refuses more than `max_bytes`")
def video_upload_url(scan: ScanDep, storage: StorageDep, settings: SettingsDep,
                     filename: Annotated[str, Query(max_length=255)] = "video.mp4"):
    key = layout.source_key(scan.id, video_name(filename))
    post = storage.presigned_post(key, settings.presign_expiry_s, settings.max_upload_bytes)
    if post is None:
        raise HTTPException(status.HTTP_501_NOT_IMPLEMENTED,
                            "this server stores objects in a local folder: use PUT /v1/scans/{id}/video")
    return {"url": post["url"], "fields": post["fields"], "method": "POST", "key": key,
            "expires_s": settings.presign_expiry_s, "max_bytes": settings.max_upload_bytes}


@router.post("/{scan_id}/video/complete", response_model=schemas.UploadPublic,
             summary="Register a video uploaded through a pre-signed URL (its checksum is verified by the "
                     "ingestion stage, which reads it anyway)")
def video_upload_complete(scan: ScanDep, body: schemas.UploadComplete, session: SessionDep, storage: StorageDep,
                          settings: SettingsDep, filename: Annotated[str, Query(max_length=255)] = "video.mp4"):
    key = layout.source_key(scan.id, video_name(filename))
    no_active_job(session, scan)
    end_transaction(session)
    info = storage.stat(key)
    if info is None:
        raise HTTPException(409, f"no object at {key}: upload to the pre-signed URL first")
    if info.size > settings.max_upload_bytes:  # a pre-signed PUT cannot cap the size itself: refuse it here
        storage.delete(key)
        raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE, f"the uploaded video has {info.size} bytes; the limit "
                                                               f"is {settings.max_upload_bytes}; it was deleted")
    # hashing a multi-gigabyte object here would hold the request for minutes: the claimed
    # checksum is kept and the ingestion stage checks it while it reads the video
    replace_video(session, storage, scan.id, key, info.size, body.sha256, verified=False)
    return {"key": key, "bytes": info.size, "sha256": body.sha256, "verified": False}


def _import_tree(scan: Scan, root: Path, storage, *, want: str) -> dict:
    """Validate an unpacked archive with the library's readers and upload it."""
    (root / "scan.json").write_text(json.dumps(
        {"format": SCAN_FORMAT, "name": scan.name, "classes": list(scan.classes)}))
    try:
        sd = ScanDir(root)
        views = sd.view_names
        n_gauss = validate_ply(sd.path_gaussians) if want == "reconstruction" else 0  # never loaded whole
        n_masks = sum(len(sd.read_masks(v).masks) for v in views if sd.has_masks(v))
        sd.validate(gaussians=False)  # every file, e.g. masks of a view the model does not have
        if sd.has_gt:
            _ = sd.gt.objects, sd.gt.test_views
    except SplatScanError as exc:
        # name files by their path inside the archive, not the server's temporary folder
        raise HTTPException(422, f"archive rejected: {str(exc).replace(f'{root}/', '').replace(str(root), '.')}") \
            from None
    files = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}
    if want == "ground-truth":  # the new gt/ replaces the old one; everything else stays
        old_gt = {k for k in scanstore.read_manifest(storage, scan.id) if k.startswith("gt/")}
        staged = scanstore.stage_files(storage, scan.id, root, {k for k in files if k.startswith("gt/")},
                                       removed=old_gt)
    else:  # a new reconstruction replaces the scan's files (ground truth kept unless it brings its own)
        staged = scanstore.stage_files(storage, scan.id, root, files, replace=True,
                                       keep_prefixes=() if sd.has_gt else ("gt/",))
    scanstore.switch(storage, staged)
    return {"views": len(views), "gaussians": n_gauss, "masks": n_masks, "has_gt": sd.has_gt}


@router.put("/{scan_id}/reconstruction", response_model=schemas.ImportPublic,
            summary="Import a reconstruction: an archive with sparse/0 (COLMAP) and gaussians.ply, "
                    "optionally images/, masks/ and gt/")
async def import_reconstruction(scan: ScanDep, request: Request, session: SessionDep, storage: StorageDep,
                                settings: SettingsDep, sha256: Sha256Header = None):
    no_active_job(session, scan)
    end_transaction(session)
    path, _, digest = await receive_to_file(request, settings.max_upload_bytes, settings.work_dir / "uploads")
    tmp = Path(tempfile.mkdtemp(prefix="import-", dir=path.parent))
    try:
        check_checksum(sha256, digest)
        root = await run_in_threadpool(partial(extract_archive, max_bytes=settings.max_archive_bytes,
                                               max_members=settings.max_archive_members), path, tmp)
        if not (root / "sparse" / "0").is_dir() or not (root / "gaussians.ply").is_file():
            raise HTTPException(422, "archive rejected: it needs sparse/0/ (COLMAP model) and gaussians.ply")
        out = await run_in_threadpool(_import_tree, scan, root, storage, want="reconstruction")
    finally:
        remove(path)
        remove(tmp)
    scan.has_reconstruction, scan.has_masks = True, out["masks"] > 0
    scan.has_gt = scan.has_gt or out["has_gt"]
    session.commit()
    return out


@router.put("/{scan_id}/ground-truth", response_model=schemas.ImportPublic,
            summary="Upload ground truth: an archive holding gt/ (objects.json, test_views.txt, …)")
async def upload_ground_truth(scan: ScanDep, request: Request, session: SessionDep, storage: StorageDep,
                              settings: SettingsDep):
    if not scan.has_reconstruction:
        raise HTTPException(409, "import or reconstruct the scan before uploading ground truth")
    no_active_job(session, scan)
    end_transaction(session)
    path, _, _ = await receive_to_file(request, settings.max_upload_bytes, settings.work_dir / "uploads")
    tmp = Path(tempfile.mkdtemp(prefix="gt-", dir=path.parent))
    try:
        root = await run_in_threadpool(partial(extract_archive, max_bytes=settings.max_archive_bytes,
                                               max_members=settings.max_archive_members), path, tmp / "archive")
        gt_dir = root / "gt" if (root / "gt" / "objects.json").is_file() else root
        if not (gt_dir / "objects.json").is_file():
            raise HTTPException(422, "archive rejected: no gt/objects.json in it")
        staging = tmp / "scan"
        await run_in_threadpool(shutil.copytree, gt_dir, staging / "gt")
        await run_in_threadpool(scanstore.fetch, storage, scan.id, staging, under="sparse/")
        out = await run_in_threadpool(_import_tree, scan, staging, storage, want="ground-truth")
    finally:
        remove(path)
        remove(tmp)
    scan.has_gt = True
    session.commit()
    return out

