"""The browser inventory (docs/web.md): the static web app at ``/`` (``/web/…``: its files, no
data in them), and the few read-only routes under ``/v1/scans/{id}/…`` it needs that the rest
of the API does not answer in one request:

- ``overview``: the whole inventory in one compact answer (every asset with its storey, room
  and floor-plan position, whether an inspector edited it — the corrected inventory: no deleted
  or merged-away asset, ``deleted`` counts the deleted; counts per class and room; storeys and
  rooms; the plan's frame;
  ``has_checks``: whether ``GET …/checks`` has the inspection checks of that result, so the
  app asks only then — it answers 409 otherwise); ``has_design_check``: the same for
  ``GET …/design-check`` (the floor plan's design layer);
- ``camera-path``: the capture's camera centres in the plan's frame and in the world;
- ``points``: a subsample of the Gaussian centres with their colours (the 3D fallback);
- ``gaussians.ply``: the splat itself (for the WebGL splat viewer);
- ``views/{view}/image``: a view's image (a sighting drawn with its box).

Each checks the key and the scan's ownership like every other route (404 for another
organisation's scan)."""

from __future__ import annotations

import shutil
import tempfile
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Annotated

import numpy as np
import orjson
from fastapi import APIRouter, FastAPI, HTTPException, Query, Request
from fastapi.responses import FileResponse, HTMLResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy import func, select

from services.api import queries
from services.api.deps import ScanDep, SessionDep, StorageDep
from services.api.downloads import REVALIDATE, cached
from splatscan.design import keys as design_keys
from splatscan.design.output import JSON_NAME as DESIGN_CHECK_JSON
from splatscan.infra import layout, scanstore
from splatscan.infra.db import Asset, CheckRun, RoomRow, View

WEB_DIR = Path(__file__).resolve().parent.parent / "web"
JOB_ID = "^[0-9a-f]{32}$"
JobQuery = Annotated[str | None, Query(description="an inventory job of the scan (GET …/inventories); default: "
                                                   "the current inventory", pattern=JOB_ID)]
router = APIRouter(prefix="/scans/{scan_id}", tags=["web"])

_cache: OrderedDict[tuple, object] = OrderedDict()  # (scan, what, manifest key) → parsed, a few held
_cache_lock = threading.Lock()
_CACHE_SIZE = 8


def _held(key: tuple, build):
    with _cache_lock:
        if key in _cache:
            _cache.move_to_end(key)
            return _cache[key]
    value = build()
    with _cache_lock:
        _cache[key] = value
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return value


def _job(request: Request, scan, session, job: str | None) -> str | None:
    from services.api.routes.assets import job_of

    return job_of(request, scan, session, job)


def _plan_axes(points: np.ndarray) -> list[int]:
    """Without a register, the plan's two world axes: all but the one the capture varies least
    along (a drone flies at about one height; a tilted frame then shows a skewed plan)."""
    if len(points) < 2:
        return [0, 1]
    up = int(np.argmin(np.ptp(points, axis=0)))
    return [i for i in range(3) if i != up]


def _frame_matrix(session, scan_id: str, job_id: str | None) -> np.ndarray | None:
    reg = queries.register_row(session, scan_id=scan_id, job_id=job_id) if job_id else None
    if reg is None:
        return None
    try:
        m = np.asarray(reg.frame["building_from_world"], np.float64)
        return m if m.shape == (4, 4) else None
    except (KeyError, TypeError, ValueError):
        return None


def _cameras(storage, scan_id: str):
    """(view names, camera centres [N, 3] in the world, the mean of the views' image-up axes in
    the world: where an upright capture's up is) of the scan's model, or None."""
    manifest = scanstore.read_manifest(storage, scan_id)
    sparse = sorted(k for k in manifest if k.startswith("sparse/0/"))
    if not sparse or "scan.json" not in manifest:
        return None

    def build():
        from splatscan.scene.scandir import ScanDir

        tmp = Path(tempfile.mkdtemp(prefix="splatscan-web-"))
        try:
            scanstore.fetch(storage, scan_id, tmp, under="scan.json")
            scanstore.fetch(storage, scan_id, tmp, under="sparse/")
            cams = ScanDir(tmp).cameras
            names = list(cams)
            centres = np.array([cams[n].center for n in names], np.float64).reshape(-1, 3)
            ups = np.array([-np.asarray(cams[n].R)[1] for n in names], np.float64).reshape(-1, 3)
            return names, centres, ups.mean(axis=0) if len(ups) else np.zeros(3)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    return _held((scan_id, "cameras", tuple(manifest[k] for k in sparse)), build)


@router.get("/overview", summary="The whole inventory for the web app: assets with room and plan position, "
                                 "counts per class and room, storeys and rooms")
def overview(scan: ScanDep, session: SessionDep, storage: StorageDep, request: Request, job: JobQuery = None):
    job_id = _job(request, scan, session, job)
    body: dict = {"scan_id": scan.id, "job_id": job_id, "classes": list(scan.classes), "register": False,
                  "frame": None, "storeys": [], "rooms": [], "assets": [], "by_label": {}, "by_room": {},
                  "unassigned": 0, "has_checks": False, "has_design_check": False, "deleted": 0}
    if job_id is None:
        return cached(request, orjson.dumps(body), "application/json", immutable=False)
    rows = session.execute(select(
        Asset.object_id, Asset.label, Asset.confidence, Asset.cx, Asset.cy, Asset.cz, Asset.min_x, Asset.min_y,
        Asset.min_z, Asset.max_x, Asset.max_y, Asset.max_z, Asset.storey, Asset.room, Asset.bx, Asset.by,
        Asset.global_id, Asset.edited).where(Asset.scan_id == scan.id, Asset.job_id == job_id,
                                             Asset.merged_into.is_(None), Asset.deleted.is_(False))
        .order_by(Asset.object_id)).all()
    # the inspectors' corrections (docs/corrections.md): deleted and merged-away assets are not shown
    body["deleted"] = session.scalar(select(func.count()).select_from(Asset).where(
        Asset.scan_id == scan.id, Asset.job_id == job_id, Asset.merged_into.is_(None), Asset.deleted.is_(True))) or 0
    # the test routes/checks.py makes: a checks row for the (scan, result job) pair
    body["has_checks"] = session.scalar(select(CheckRun.id).where(
        CheckRun.scan_id == scan.id, CheckRun.job_id == job_id).limit(1)) is not None
    body["has_design_check"] = storage.stat(design_keys.check_key(layout.result_prefix(scan.id, job_id),
                                                                  DESIGN_CHECK_JSON)) is not None
    matrix = _frame_matrix(session, scan.id, job_id)
    if matrix is not None:
        body["register"] = True
        body["frame"] = {"kind": "building"}
        body["storeys"] = [{"id": st.storey_id, "index": st.index, "elevation": st.elevation, "height": st.height}
                           for st in queries.storeys(session, scan_id=scan.id, job_id=job_id)]
        body["rooms"] = [{"id": r.room_id, "storey": r.storey, "name": r.name, "polygon": r.polygon,
                          "area_m2": r.area_m2} for r in session.scalars(
            select(RoomRow).where(RoomRow.scan_id == scan.id, RoomRow.job_id == job_id).order_by(RoomRow.room_id))]
    else:
        cams = _cameras(storage, scan.id)
        ref = cams[1] if cams is not None and len(cams[1]) >= 2 else np.array([r[3:6] for r in rows]).reshape(-1, 3)
        body["frame"] = {"kind": "world", "axes": _plan_axes(ref)}
    axes = (body["frame"] or {}).get("axes", [0, 1])
    by_label: dict[str, int] = {}
    by_room: dict[str, int] = {}
    assets = []
    for (oid, label, conf, cx, cy, cz, x0, y0, z0, x1, y1, z1, storey, room, bx, by, gid, edited) in rows:
        centre = (cx, cy, cz)
        plan = [bx, by] if bx is not None and matrix is not None else [centre[axes[0]], centre[axes[1]]]
        assets.append({"id": oid, "label": label, "confidence": round(conf, 4),
                       "center": [round(v, 4) for v in centre],
                       "box": [round(v, 4) for v in (x0, y0, z0, x1, y1, z1)],
                       "plan": [round(v, 4) for v in plan], "storey": storey, "room": room, "global_id": gid,
                       "edited": bool(edited)})
        by_label[label] = by_label.get(label, 0) + 1
        if room is not None:
            by_room[room] = by_room.get(room, 0) + 1
        else:
            body["unassigned"] += 1
    body.update(assets=assets, by_label=by_label, by_room=by_room)
    return cached(request, orjson.dumps(body), "application/json", immutable=False)


@router.get("/camera-path", summary="The capture's camera centres, in capture order: in the floor plan's frame "
                                    "(the register's building frame, else two world axes) and in the world; "
                                    "up: the mean of the views' image-up axes in the world")
def camera_path(scan: ScanDep, session: SessionDep, storage: StorageDep, request: Request, job: JobQuery = None):
    cams = _cameras(storage, scan.id)
    if cams is None:
        raise HTTPException(404, f"scan {scan.id} has no reconstruction yet, so no camera path")
    names, world, up = cams
    job_id = _job(request, scan, session, job)
    matrix = _frame_matrix(session, scan.id, job_id)
    if matrix is not None:
        plan = (world @ matrix[:3, :3].T + matrix[:3, 3])[:, :2]
        frame = {"kind": "building"}
    else:
        axes = _plan_axes(world)
        plan, frame = world[:, axes], {"kind": "world", "axes": axes}
    body = {"views": names, "frame": frame, "plan": np.round(plan, 4).tolist(), "world": np.round(world, 4).tolist(),
            "up": np.round(up, 4).tolist()}
    return cached(request, orjson.dumps(body), "application/json", immutable=False)


def _gaussians_key(storage, scan_id: str) -> str:
    key = scanstore.read_manifest(storage, scan_id).get("gaussians.ply")
    if key is None:
        raise HTTPException(404, f"scan {scan_id} has no Gaussians yet (reconstruct or import it)")
    return key


@router.get("/points", summary="A subsample of the Gaussian centres (world frame) with their colours: the 3D "
                               "view's point cloud")
def points(scan: ScanDep, storage: StorageDep, request: Request,
           limit: Annotated[int, Query(ge=100, le=200_000)] = 40_000):
    key = _gaussians_key(storage, scan.id)

    def build():
        from splatscan.scene import read_ply

        tmp = Path(tempfile.mkdtemp(prefix="splatscan-web-"))
        try:
            scanstore.fetch(storage, scan.id, tmp, under="gaussians.ply")
            scene = read_ply(tmp / "gaussians.ply")
            means = np.asarray(scene.means, np.float64)
            colors = np.clip(np.asarray(scene.base_colors) * 255, 0, 255).astype(np.uint8)
            keep = np.asarray(scene.opacities) > 0.05
            return means[keep], colors[keep]
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    means, colors = _held((scan.id, "points", key), build)
    total = len(means)
    if total > limit:
        pick = np.random.default_rng(0).choice(total, limit, replace=False)
        pick.sort()
        means, colors = means[pick], colors[pick]
    body = {"total": total, "count": len(means), "positions": np.round(means, 3).ravel().tolist(),
            "colors": colors.ravel().tolist()}
    return cached(request, orjson.dumps(body), "application/json", immutable=False)


@router.get("/gaussians.ply", response_class=Response, responses={200: {"content": {"application/octet-stream": {}}}},
            summary="The scan's Gaussian splat (INRIA PLY): what the web app's splat viewer draws")
def gaussians_ply(scan: ScanDep, storage: StorageDep):
    key = _gaussians_key(storage, scan.id)
    try:
        stream = storage.open(key)
    except KeyError:
        raise HTTPException(404, "the Gaussians are missing from the object store") from None
    headers = {"Cache-Control": REVALIDATE}
    info = storage.stat(key)
    if info is not None:
        headers["Content-Length"] = str(info.size)
    return StreamingResponse(iter(stream), media_type="application/octet-stream", headers=headers)


_IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".webp": "image/webp"}


@router.get("/views/{view}/image", response_class=Response,
            responses={200: {"content": {"image/png": {}, "image/jpeg": {}}}},
            summary="One view's image (a sighting's box is drawn on it by the client)")
def view_image(scan: ScanDep, view: str, session: SessionDep, storage: StorageDep):
    row = session.scalar(select(View).where(View.scan_id == scan.id, View.name == view))
    key = row.image_key if row is not None else None
    if not key:
        manifest = scanstore.read_manifest(storage, scan.id)
        key = next((manifest[f"images/{view}{s}"] for s in _IMAGE_TYPES if f"images/{view}{s}" in manifest), None)
    if not key:
        raise HTTPException(404, f"view {view} has no image in scan {scan.id}")
    try:
        stream = storage.open(key)
    except KeyError:
        raise HTTPException(404, "the view's image is missing from the object store") from None
    media = _IMAGE_TYPES.get(Path(key).suffix.lower(), "application/octet-stream")
    return StreamingResponse(iter(stream), media_type=media, headers={"Cache-Control": REVALIDATE})


# -- the static app ------------------------------------------------------------------------------------------------

def _connect_src(settings) -> str:
    """What the page may fetch from: this server, and on S3 the store's public endpoint (a
    resumable upload PUTs the video's parts to its pre-signed URLs; the bucket's CORS rule
    must allow the page's origin, docs/service.md)."""
    store = settings.storage
    if store.backend != "s3":
        return "'self' blob: data:"
    return f"'self' blob: data: {'https' if store.secure else 'http'}://{store.public_endpoint or store.endpoint}"


def install(app: FastAPI) -> None:
    """``/``: the app's page; ``/web/…``: its scripts, styles and the vendored viewer. Neither
    shadows ``/v1``, ``/health`` or ``/docs`` (exact routes; the mount is under ``/web``)."""
    index = WEB_DIR / "index.html"

    @app.get("/", include_in_schema=False, response_class=HTMLResponse)
    def web_index() -> Response:
        return FileResponse(index, media_type="text/html", headers={
            "Cache-Control": "no-cache",
            # nothing but this server: no CDN, no external fonts, no inline scripts
            "Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; "
                                       "style-src 'self' 'unsafe-inline'; worker-src 'self' blob:; "
                                       "script-src 'self' 'wasm-unsafe-eval' blob:; "
                                       f"connect-src {_connect_src(app.state.settings)}",
            "X-Content-Type-Options": "nosniff"})

    @app.get("/favicon.ico", include_in_schema=False, status_code=204)
    def favicon() -> Response:
        # browsers ask for it on pages without an icon of their own (/health, /docs): no 404 in their console
        return Response(status_code=204, headers={"Cache-Control": "max-age=86400"})

    app.mount("/web", StaticFiles(directory=WEB_DIR), name="web")
