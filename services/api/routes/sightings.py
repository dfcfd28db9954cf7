"""``GET /v1/scans/{id}/assets/{oid}/sightings``: an asset's sightings as small crops, a page at a
time, for the web app's asset page (docs/web.md). One request draws a screenful: each crop is
the sighting's view image cut around its box (with a margin) and scaled down, sent inline as a
JPEG data URL, with the box in the crop's pixels so the client draws it. The full view image
stays at ``GET …/views/{view}/image``."""

from __future__ import annotations

import base64
import io
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request
from PIL import Image
from sqlalchemy import select

from services.api import queries
from services.api.deps import AssetId, ScanDep, SessionDep, StorageDep
from services.api.routes.assets import JobQuery, job_of
from splatscan.infra import scanstore
from splatscan.infra.db import View

router = APIRouter(prefix="/scans/{scan_id}", tags=["web"])
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp")  # a view's image in the scan (as GET …/views/{view}/image)
MARGIN = 0.5  # of the box's larger side, on every side: enough surroundings to tell where it is


def _crop_window(bbox, width: int, height: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1): the box grown by MARGIN of its larger side, kept inside the image."""
    x, y, w, h = bbox
    pad = MARGIN * max(w, h, 8.0)
    x0, y0 = max(0, int(x - pad)), max(0, int(y - pad))
    x1, y1 = min(width, int(x + w + pad + 0.999)), min(height, int(y + h + pad + 0.999))
    return x0, y0, max(x1, x0 + 1), max(y1, y0 + 1)


def _crop(image: Image.Image, bbox, size: int) -> dict:
    x0, y0, x1, y1 = _crop_window(bbox, *image.size)
    part = image.crop((x0, y0, x1, y1))
    scale = min(1.0, size / max(part.size))
    if scale < 1.0:
        part = part.resize((max(1, round(part.width * scale)), max(1, round(part.height * scale))), Image.BILINEAR)
    buf = io.BytesIO()
    part.convert("RGB").save(buf, "JPEG", quality=82)
    x, y, w, h = bbox
    return {"image": "data:image/jpeg;base64," + base64.b64encode(buf.getvalue()).decode("ascii"),
            "width": part.width, "height": part.height,
            "box": [round((x - x0) * scale, 1), round((y - y0) * scale, 1), round(w * scale, 1), round(h * scale, 1)]}


def _image_keys(session, storage, scan_id: str, views: set[str]) -> dict[str, str | None]:
    """Each view's image key: one query for the views' rows, the manifest read at most once."""
    rows = dict(session.execute(select(View.name, View.image_key).where(
        View.scan_id == scan_id, View.name.in_(sorted(views)))).all())
    keys: dict[str, str | None] = {v: rows.get(v) or None for v in views}
    missing = [v for v, k in keys.items() if k is None]
    if missing:
        manifest = scanstore.read_manifest(storage, scan_id)
        for v in missing:
            keys[v] = next((manifest[f"images/{v}{s}"] for s in IMAGE_SUFFIXES if f"images/{v}{s}" in manifest), None)
    return keys


def _open_image(storage, key: str | None) -> Image.Image | None:
    if key is None:
        return None
    try:
        stream = storage.open(key)
    except KeyError:
        return None
    try:
        image = Image.open(io.BytesIO(stream.read()))
        image.load()
        return image
    except OSError:  # not an image Pillow reads: the sighting is listed without a crop
        return None
    finally:
        stream.close()


def _sightings_of(session, scan_id: str, job_id: str, object_id: int) -> list[tuple]:
    """(view, x, y, w, h, score, source) rows: the register's evidence sightings where it has
    them (what the asset page lists), else the asset's own."""
    found = queries.asset_evidence(session, scan_id=scan_id, job_id=job_id, object_id=object_id)
    if found is None:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan_id}")
    listed = (found[1] or {}).get("sightings") or []
    if listed:
        return [(s["view"], *s["bbox"], s.get("score"), s.get("source", "mask")) for s in listed]
    (_, params), (sightings, _) = queries.asset_detail(scan_id=scan_id, object_id=object_id, job_id=job_id)
    return session.execute(sightings, params).all()


@router.get("/assets/{object_id}/sightings",
            summary="An asset's sightings, a page at a time, each as a small crop of its view with the box "
                    "in the crop's pixels (the web app's asset page)")
def asset_sightings(scan: ScanDep, object_id: AssetId, session: SessionDep, storage: StorageDep, request: Request,
                    job: JobQuery = None, offset: Annotated[int, Query(ge=0)] = 0,
                    limit: Annotated[int, Query(ge=1, le=48)] = 12,
                    size: Annotated[int, Query(ge=64, le=640, description="the crops' longer side, px")] = 320):
    job_id = job_of(request, scan, session, job)
    if job_id is None:
        raise HTTPException(404, f"scan {scan.id} has no inventory yet: run a job through the codebook stage")
    rows = _sightings_of(session, scan.id, job_id, object_id)
    page = rows[offset:offset + limit]
    keys = _image_keys(session, storage, scan.id, {r[0] for r in page})
    images: dict[str, Image.Image | None] = {}
    items = []
    for i, (view, x, y, w, h, score, source) in enumerate(page, start=offset):
        if view not in images:
            images[view] = _open_image(storage, keys[view])
        item = {"index": i, "view": view, "bbox": [x, y, w, h], "score": score, "source": source}
        if images[view] is not None:
            item.update(_crop(images[view], (x, y, w, h), size))
        items.append(item)
    end = offset + len(items)
    return {"job_id": job_id, "total": len(rows), "offset": offset, "items": items,
            "next_offset": end if end < len(rows) else None}
