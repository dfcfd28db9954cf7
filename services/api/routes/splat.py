"""The splat for the web app's WebGL viewer in a compact binary, in two passes:
``GET /v1/scans/{id}/splat?part=preview`` (a decimated first pass: one Gaussian per cell of a
grid sized for about ``PREVIEW_COUNT`` of them, each grown to cover its cell) and ``part=full``
(every visible Gaussian). Rows of 32 bytes, little endian (the ``.splat`` layout the vendored
gsplat.js reads): position 3 × float32, scale 3 × float32, colour RGBA 4 × uint8 (alpha: the
opacity), rotation w x y z 4 × uint8 (q × 128 + 128). A 65 MB INRIA PLY of 263 000 Gaussians is
8 MB in full and under 1 MB as a preview, with no parsing left to the browser.

Both are built once per Gaussians object (held in memory, a few scans at a time) and carry an
ETag, so a second visit is a 304."""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import Response

from services.api.deps import ScanDep, StorageDep
from services.api.downloads import cached
from splatscan.infra import scanstore

router = APIRouter(prefix="/scans/{scan_id}", tags=["web"])

PREVIEW_COUNT = 30_000  # Gaussians in the first pass: a picture in a fraction of a second, even in software WebGL
MIN_OPACITY = 1.0 / 255  # below one step of the colour's alpha a Gaussian draws nothing
ROW = np.dtype([("pos", "<f4", 3), ("scale", "<f4", 3), ("rgba", "u1", 4), ("rot", "u1", 4)])
assert ROW.itemsize == 32

_held: OrderedDict[str, dict] = OrderedDict()  # Gaussians object key → {"preview": …, "full": …}
_lock = threading.Lock()
_building: dict[str, threading.Lock] = {}
_HELD = 4


def _rows(means, scales, colors, opacities, rotations) -> bytes:
    out = np.empty(len(means), ROW)
    out["pos"], out["scale"] = means, scales
    out["rgba"][:, :3] = np.clip(np.rint(colors * 255), 0, 255)
    out["rgba"][:, 3] = np.clip(np.rint(opacities * 255), 0, 255)
    out["rot"] = np.clip(np.rint(rotations * 128 + 128), 0, 255)
    return out.tobytes()


def decimate(means: np.ndarray, weight: np.ndarray, count: int) -> np.ndarray:
    """Indices of about ``count`` Gaussians, one per cell of a regular grid (the heaviest of each
    cell): an even cover of the scene, not the densest parts of it."""
    if len(means) <= count:
        return np.arange(len(means))
    lo, span = means.min(axis=0), float(np.ptp(means, axis=0).max()) or 1.0

    def cells(size: float) -> np.ndarray:
        return np.floor((means - lo) / size).astype(np.int64) @ np.array([1, 1 << 21, 1 << 42])

    a, b = span / 2000, span  # cell sizes giving more than ``count`` cells, and at most ``count``
    for _ in range(20):
        size = (a * b) ** 0.5
        n = len(np.unique(cells(size)))
        a, b = (size, b) if n > count else (a, size)
        if count * 0.95 <= n <= count:
            break
    keys = cells(b)
    order = np.lexsort((-weight, keys))  # per cell, the heaviest first
    first = np.ones(len(order), bool)
    first[1:] = keys[order][1:] != keys[order][:-1]
    return np.sort(order[first])


def _build(storage, scan_id: str, key: str) -> dict:
    from splatscan.scene import read_ply

    tmp = Path(tempfile.mkdtemp(prefix="splatscan-splat-"))
    try:
        scanstore.fetch(storage, scan_id, tmp, under="gaussians.ply")
        scene = read_ply(tmp / "gaussians.ply")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    alpha = scene.opacities
    keep = alpha >= MIN_OPACITY
    means, scales, alpha = scene.means[keep], scene.scales[keep], alpha[keep]
    colors, rot = scene.base_colors[keep], scene.rotations[keep]
    area = np.sort(scales, axis=1)[:, 1:].prod(axis=1)  # a surfel's footprint: its two largest axes
    pick = decimate(means, alpha * area, PREVIEW_COUNT)
    # each kept Gaussian stands in for the ones of its cell: grown so that the first pass has no holes
    grow = float(np.clip(np.sqrt(len(means) / max(len(pick), 1)), 1.0, 3.0))
    return {"full": _rows(means, scales, colors, alpha, rot),
            "preview": _rows(means[pick], scales[pick] * grow, colors[pick], alpha[pick], rot[pick]),
            "total": len(means), "grow": grow, "etag": hashlib.sha256(key.encode()).hexdigest()[:20]}


def splat_parts(storage, scan_id: str) -> dict:
    """The scan's preview and full splat rows (built once per Gaussians object)."""
    key = scanstore.read_manifest(storage, scan_id).get("gaussians.ply")
    if key is None:
        raise HTTPException(404, f"scan {scan_id} has no Gaussians yet (reconstruct or import it)")
    with _lock:
        if key in _held:
            _held.move_to_end(key)
            return _held[key]
        building = _building.setdefault(key, threading.Lock())
    with building:  # the two parts are asked for at once: one build
        with _lock:
            if key in _held:
                return _held[key]
        try:
            parts = _build(storage, scan_id, key)
        except KeyError:
            raise HTTPException(404, "the Gaussians are missing from the object store") from None
        with _lock:
            _held[key] = parts
            _building.pop(key, None)
            while len(_held) > _HELD:
                _held.popitem(last=False)
    return parts


@router.get("/splat", response_class=Response, responses={200: {"content": {"application/octet-stream": {}}}},
            summary="The splat for the web viewer: 32-byte rows (position, scale, RGBA, rotation); part=preview "
                    "is a decimated first pass, part=full every visible Gaussian")
def splat(scan: ScanDep, storage: StorageDep, request: Request,
          part: Annotated[Literal["preview", "full"], Query(description="preview: a decimated first pass (about "
                                                                        f"{PREVIEW_COUNT} Gaussians, grown to "
                                                                        "cover); full: every visible Gaussian")]
          = "full"):
    parts = splat_parts(storage, scan.id)
    body = parts[part]
    headers = {"X-Splat-Count": str(len(body) // ROW.itemsize), "X-Splat-Total": str(parts["total"]),
               "X-Splat-Grow": f"{parts['grow'] if part == 'preview' else 1.0:.3f}",
               "Access-Control-Expose-Headers": "X-Splat-Count, X-Splat-Total, X-Splat-Grow"}
    return cached(request, body, "application/octet-stream", immutable=False, headers=headers,
                  etag=f'"{parts["etag"]}-{part}"')
