"""Step 2A: the 3D Gaussians of one 2D mask.

``depth_adaptive_inliers`` is the paper's depth processing (§3.2, eqs. 1-4);
``front_percentage_inliers`` is GAGA's per-patch front-percentage selection
(reference/gaga.md §1), used by the GAGA baseline and by the ``--without depth`` ablation
(the paper's ablation replaces its depth processing by GAGA's).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from splatscan.codebook.projection import F32, I32, I64, ViewProjection

Mask = npt.NDArray[np.bool_]


@numba.njit(cache=True, nogil=True)
def _depth_inliers(mask: Mask, depth: F32, start: I64, order: I32, z_sorted: F32,  # pragma: no cover
                   half: int, cap: float, floor: float, y0: int, y1: int, x0: int, x1: int) -> tuple[I32, float]:
    h, w = mask.shape
    out = np.empty(order.shape[0], np.int32)
    n = 0
    dsum = 0.0
    dcount = 0
    for y in range(y0, y1):
        for x in range(x0, x1):
            if not mask[y, x]:
                continue
            d0 = depth[y, x]
            valid = d0 > 0.0 and math.isfinite(d0)
            if valid:
                dsum += d0
                dcount += 1
            p = y * w + x
            s, e = start[p], start[p + 1]
            if e == s or not valid:
                continue
            # only Gaussians with floor < |z - D| <= cap depend on delta; delta is needed only
            # up to their largest difference (early exit; the result is exact)
            need = 0.0
            for k in range(s, e):
                diff = abs(z_sorted[k] - d0)
                if diff > floor and diff <= cap and diff > need:
                    need = diff
            delta = 0.0
            if need > 0.0:
                # delta: the largest |D(x,y) - D(n)| <= cap over the in-mask neighbours of the window
                for ny in range(max(0, y - half), min(h, y + half + 1)):
                    if delta >= need:
                        break
                    for nx in range(max(0, x - half), min(w, x + half + 1)):
                        if (ny == y and nx == x) or not mask[ny, nx]:
                            continue
                        dn = depth[ny, nx]
                        if not (dn > 0.0 and math.isfinite(dn)):
                            continue
                        diff = abs(d0 - dn)
                        if diff <= cap and diff > delta:
                            delta = diff
            tol = max(delta, floor)
            for k in range(s, e):
                if abs(z_sorted[k] - d0) <= tol:
                    out[n] = order[k]
                    n += 1
    mean = dsum / dcount if dcount > 0 else np.nan
    # a copy: the slice would keep the whole view-sized buffer alive with every mask's entry
    return out[:n].copy(), mean


def bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    """(y0, y1, x0, x1), half-open, of the mask's pixels; empty ranges for an empty mask."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return 0, 0, 0, 0
    cols = np.flatnonzero(mask.any(axis=0))
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


def depth_adaptive_inliers(proj: ViewProjection, mask: np.ndarray, depth: np.ndarray, *,
                           window: int = 7, cap: float = 0.5, floor: float = 0.0,
                           ) -> tuple[I32, float]:
    """The paper's step 2A for one mask.

    A Gaussian whose centre projects to pixel (x, y) inside ``mask`` (and lies in front of the
    camera) is an inlier when ``|d_mu - D(x, y)| <= delta(x, y)``, where ``delta`` is the
    largest ``|D(x, y) - D(n)|`` over the neighbours n of the ``window`` x ``window`` window
    (centre excluded) that lie inside the mask, ignoring differences above ``cap`` (T = 0.5 m).
    Reading of eq. 2: the neighbourhood is the window minus its centre pixel (the centre
    contributes 0 to the maximum anyway). ``floor`` is an optional lower bound on delta; the
    paper has none (0). Pixels with non-positive or non-finite depth yield no inliers.

    mask: [H, W] bool; depth: [H, W] float32 median depth.
    Returns (sorted unique int32 Gaussian indices, mean depth of the mask's valid depth pixels
    (NaN when it has none)).
    """
    if window < 1 or window % 2 == 0:
        raise ValueError(f"depth window must be an odd positive size, got {window}")
    mask = np.ascontiguousarray(mask, dtype=np.bool_)
    y0, y1, x0, x1 = bbox(mask)
    ids, mean = _depth_inliers(mask, np.ascontiguousarray(depth, dtype=np.float32), proj.start, proj.order,
                               proj.z_sorted, window // 2, float(cap), float(floor), y0, y1, x0, x1)
    ids.sort()
    return ids, float(mean)


@numba.njit(cache=True, nogil=True)
def _front_percentage(mask: Mask, start: I64, order: I32, z_sorted: F32, n_patch: int,  # pragma: no cover
                      fraction: float, y0: int, y1: int, x0: int, x1: int) -> I32:
    h, w = mask.shape
    ph = (h + n_patch - 1) // n_patch
    pw = (w + n_patch - 1) // n_patch
    out = np.empty(order.shape[0], np.int32)
    buf_id = np.empty(order.shape[0], np.int32)
    buf_z = np.empty(order.shape[0], np.float32)
    n = 0
    for py0 in range((y0 // ph) * ph, y1, ph):
        for px0 in range((x0 // pw) * pw, x1, pw):
            m = 0
            for y in range(py0, min(h, py0 + ph)):
                for x in range(px0, min(w, px0 + pw)):
                    if not mask[y, x]:
                        continue
                    p = y * w + x
                    for k in range(start[p], start[p + 1]):
                        buf_id[m] = order[k]
                        buf_z[m] = z_sorted[k]
                        m += 1
            if m == 0:
                continue
            keep = max(int(math.floor(fraction * m)), 1)
            idx = np.argsort(buf_z[:m], kind="mergesort")
            for j in range(keep):
                out[n] = buf_id[idx[j]]
                n += 1
    return out[:n].copy()  # not a view of the view-sized buffer (see _depth_inliers)


def front_percentage_inliers(proj: ViewProjection, mask: np.ndarray, *, n_patch: int = 32,
                             fraction: float = 0.2) -> I32:
    """GAGA's selection (reference/gaga.md §1): split the image into ``n_patch`` x ``n_patch``
    patches of ``ceil(W/n) x ceil(H/n)`` pixels; in each patch keep the
    ``max(floor(fraction * n), 1)`` nearest of the n centres that fall in mask ∩ patch.
    Returns sorted unique int32 Gaussian indices."""
    if n_patch < 1 or not (0.0 < fraction <= 1.0):
        raise ValueError(f"need n_patch >= 1 and fraction in (0, 1], got {n_patch}, {fraction}")
    mask = np.ascontiguousarray(mask, dtype=np.bool_)
    y0, y1, x0, x1 = bbox(mask)
    ids = _front_percentage(mask, proj.start, proj.order, proj.z_sorted, int(n_patch), float(fraction),
                            y0, y1, x0, x1)
    ids.sort()
    return ids


def mask_mean_depth(mask: np.ndarray, depth: np.ndarray) -> float:
    """Mean of the mask's valid (finite, positive) depth pixels; NaN when there are none."""
    d = depth[mask]
    d = d[np.isfinite(d) & (d > 0)]
    return float(d.mean()) if d.size else float("nan")
