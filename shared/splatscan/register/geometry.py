"""Per-asset geometry: the gravity-aligned oriented box of an object's Gaussians, and one
label per Gaussian of the scene."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError
from splatscan.register.model import OrientedBox

Rows = npt.NDArray[np.int64]
TRIM = (2.0, 98.0)  # percentiles: a few stray Gaussians do not stretch the box


def oriented_box(points_b: npt.NDArray[np.float64]) -> OrientedBox:
    """Minimum-area rectangle of the footprint (x, y) with the trimmed height span."""
    import shapely

    lo, hi = np.percentile(points_b, TRIM, axis=0) if len(points_b) >= 10 else (points_b.min(0), points_b.max(0))
    keep = ((points_b >= lo) & (points_b <= hi)).all(axis=1)
    pts = points_b[keep] if keep.sum() >= 3 else points_b
    z0, z1 = float(pts[:, 2].min()), float(pts[:, 2].max())
    rect = shapely.minimum_rotated_rectangle(shapely.MultiPoint(pts[:, :2]))
    if rect.geom_type != "Polygon":  # one point or a line of points
        x0, y0 = pts[:, :2].min(axis=0)
        x1, y1 = pts[:, :2].max(axis=0)
        length, width, yaw = (x1 - x0, y1 - y0, 0.0) if x1 - x0 >= y1 - y0 else (y1 - y0, x1 - x0, 90.0)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    else:
        c = np.asarray(rect.exterior.coords)[:4]
        e1, e2 = c[1] - c[0], c[2] - c[1]
        if np.linalg.norm(e1) < np.linalg.norm(e2):
            e1, e2 = e2, e1
        length, width = float(np.linalg.norm(e1)), float(np.linalg.norm(e2))
        yaw = float(np.degrees(np.arctan2(e1[1], e1[0])) % 180.0)
        if yaw >= 179.95:
            yaw = 0.0
        cx, cy = c.mean(axis=0)
    return OrientedBox((round(float(cx), 4), round(float(cy), 4), round((z0 + z1) / 2, 4)),
                       (round(length, 4), round(width, 4), round(z1 - z0, 4)), round(yaw, 3))


def read_object_gaussians(result_dir: Path, n_gaussians: int | None = None) -> dict[int, Rows]:
    """OUT/object_gaussians.npz (docs/formats.md): {object id: int64 rows of gaussians.ply}; each
    entry must be a 1-D integer array, within ``n_gaussians`` rows when that is given."""
    path = Path(result_dir) / "object_gaussians.npz"
    try:
        with np.load(path) as z:
            raw = {k: np.asarray(z[k]) for k in z.files}
    except FileNotFoundError as exc:
        raise FormatError(path, "file not found", hint="run the codebook stage first") from exc
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:  # truncated or damaged archives too
        raise FormatError(path, f"not a readable .npz ({exc})") from exc
    sets: dict[int, Rows] = {}
    for key, rows in raw.items():
        if not key.isdigit():
            raise FormatError(path, f"entry {key!r} is not an object id", expected="str(object id) keys")
        if rows.ndim != 1 or not (np.issubdtype(rows.dtype, np.integer) or rows.size == 0):
            raise FormatError(path, f"entry of dtype {rows.dtype}, shape {rows.shape}", field=key,
                              expected="a 1-D integer array of row indices")
        if n_gaussians is not None and rows.size and (rows.min() < 0 or rows.max() >= n_gaussians):
            raise FormatError(path, f"object {key} refers to Gaussian rows outside 0..{n_gaussians - 1}",
                              hint="the result was built from another gaussians.ply")
        sets[int(key)] = rows.astype(np.int64)
    return sets


def gaussian_labels(sets: dict[int, Rows], n_gaussians: int) -> npt.NDArray[np.int32]:
    """int32 [N]: each Gaussian's object id, 0 for none; the smallest object wins a Gaussian
    that several hold (a window inside its door)."""
    labels = np.zeros(n_gaussians, np.int32)
    for oid, rows in sorted(sets.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        labels[rows] = oid
    return labels
