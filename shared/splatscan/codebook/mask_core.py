"""The part of a 2D mask that 2A trusts (ours; the paper selects from the whole mask).

A detector's mask is right in its middle and wrong at its edges, in two ways that both put
Gaussians of other things into the object:

- **Spill across a depth edge.** SAM's masks run over an object's silhouette onto what lies
  behind it (a wall behind a lamp, the floor behind a chair leg). 2A's depth test cannot see
  this: at a spilled pixel the rendered depth *is* the background's, so the background's
  Gaussians there pass. The mask is cut at depth jumps (neighbouring pixels whose depths differ
  by more than ``jump`` of the nearer one) into depth-continuous pieces, and a piece lying
  behind the mask's largest piece (its median depth more than ``jump`` farther) is dropped
  unless it is itself large (``keep_share`` of the largest: a door seen on both sides of a
  lamp in front of it stays whole). Relative thresholds: the scan's units do not matter.
  Where the caller gives ``support`` (the Gaussian centres at each pixel's rendered depth),
  the largest piece is taken among the pieces that are surfaces: a translucent floater close
  to the camera renders as a wide patch of near depth over the mask with a single Gaussian
  behind it, and taken by its area it made the object itself "spill" (office medium s0 with
  `heavy` artifacts: true masks left with a median of 27 inliers, 60 % their object's;
  docs/artifacts.md). A piece is a surface when its Gaussians per square metre (centres over
  the sum of depth² over its pixels, the area the pixels cover up to the focal length) reach
  ``min_density`` of the densest piece's: a splat tiles its surfaces about evenly, a floater's
  patch holds one Gaussian for hundreds of pixels. Counting supported pixels instead favoured
  far pieces at 768 px, where a near surface has one centre per tens of pixels.
- **An uncertain boundary.** Masks grow or shrink by a few pixels around the true outline;
  where an object touches another (a keyboard on a desk, two cupboards side by side) a grown
  mask takes the neighbour's surface at the same depth. The core is the mask eroded by
  ``erode`` times the image width (rounded, at least 1 pixel when ``erode > 0``), unless that
  would leave under ``min_core`` of the mask (thin objects keep their mask). The core decides
  which object a mask belongs to (2B-2E); the band's inliers (``MaskEntry.rim``) are given back
  to the object afterwards where its masks agree on them (``rims.restore_rims``), so that its
  extent and boxes are not shrunk by the erosion.

Measured on office medium seed 1 (paper noise): the share of a mask's core inliers that belong
to its true object is 0.88 against 0.80 for the whole mask (median 0.98 against 0.87);
docs/artifacts.md has the codebook figures.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy import ndimage

from splatscan.codebook.inliers import Mask, bbox
from splatscan.codebook.projection import F32, I32, I64, ViewProjection

_NEIGHBOURS = ((np.s_[1:, :], np.s_[:-1, :]), (np.s_[:-1, :], np.s_[1:, :]),
               (np.s_[:, 1:], np.s_[:, :-1]), (np.s_[:, :-1], np.s_[:, 1:]))


def _far_side_of_jumps(depth: np.ndarray, valid: np.ndarray, jump: float) -> np.ndarray:
    """Pixels with a 4-neighbour nearer than themselves by more than ``jump`` of its depth."""
    far = np.zeros(depth.shape, bool)
    for here, there in _NEIGHBOURS:
        d, n = depth[here], depth[there]
        far[here] |= valid[here] & valid[there] & (d - n > jump * n)
    return far


def _depth_pieces(depth: np.ndarray, valid: np.ndarray, jump: float) -> tuple[np.ndarray, int]:
    """Labels of the depth-continuous pieces of ``valid``: cut at the far side of every jump,
    the far-side pixels then given to a neighbour's piece they are continuous with."""
    pieces, n = ndimage.label(valid & ~_far_side_of_jumps(depth, valid, jump))
    for _ in range(3):  # a far-side band is rarely wider than a pixel or two
        open_ = valid & (pieces == 0)
        if not open_.any():
            break
        for here, there in _NEIGHBOURS:
            d, dn, ln = depth[here], depth[there], pieces[there]
            take = open_[here] & (ln > 0) & (np.abs(d - dn) <= jump * np.minimum(d, dn))
            pieces[here][take] = ln[take]
            open_[here] &= ~take
    return pieces, n


def _without_background_spill(mask: Mask, depth: np.ndarray, jump: float, keep_share: float,
                              support: np.ndarray | None = None, min_density: float = 0.25) -> Mask:
    valid = mask & np.isfinite(depth) & (depth > 0)
    pieces, n = _depth_pieces(depth, valid, jump)
    if n < 2:
        return mask
    index = np.arange(1, n + 1)
    areas = ndimage.sum_labels(np.ones(mask.shape), pieces, index)
    medians = np.asarray(ndimage.median(depth, pieces, index))
    candidates = areas
    if support is not None:
        centres = ndimage.sum_labels(support, pieces, index)
        density = centres / np.maximum(ndimage.sum_labels(np.where(valid, depth, 0.0) ** 2, pieces, index), 1e-12)
        if density.max() > 0:
            candidates = np.where(density >= min_density * density.max(), areas, -1.0)
    main = int(np.argmax(candidates))
    keep = (medians <= medians[main] * (1.0 + jump)) | (areas >= keep_share * areas[main])
    if keep.all():
        return mask
    return mask & ~np.isin(pieces, index[~keep])


def mask_core(mask: np.ndarray, depth: np.ndarray, *, jump: float = 0.05, keep_share: float = 0.5,
              erode: float = 0.005, min_core: float = 0.25,
              support: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(whole, core): the mask without its spill behind depth edges, and that without its
    boundary band (see the module docstring); ``core is whole`` when nothing is eroded.
    mask: [H, W] bool; depth: [H, W] median depth (NaN/<= 0: unknown, kept as they are).
    support: [H, W] int or None, the Gaussian centres at each pixel's depth (``depth_support``):
    the main piece is then the widest of the pieces dense in them (see the module docstring).
    ``jump`` 0 / ``erode`` 0 switch either part off."""
    y0, y1, x0, x1 = bbox(mask)
    if y1 == y0:
        return mask, mask
    m = mask[y0:y1, x0:x1]
    if jump > 0:
        m = _without_background_spill(m, np.asarray(depth[y0:y1, x0:x1], np.float64), jump, keep_share,
                                      None if support is None else support[y0:y1, x0:x1])
    whole = np.zeros_like(mask, dtype=bool)
    whole[y0:y1, x0:x1] = m
    radius = max(1, int(round(erode * mask.shape[1]))) if erode > 0 else 0
    if radius:
        eroded = ndimage.binary_erosion(m, iterations=radius)
        if eroded.sum() >= min_core * m.sum():
            core = np.zeros_like(whole)
            core[y0:y1, x0:x1] = eroded
            return whole, core
    return whole, whole


@numba.njit(cache=True, nogil=True)
def _support(depth: F32, start: I64, z_sorted: F32, jump: np.float32,  # pragma: no cover - jit
             y0: int, y1: int, x0: int, x1: int) -> I32:
    h, w = depth.shape
    out = np.zeros((h, w), np.int32)
    for y in range(y0, y1):
        for x in range(x0, x1):
            d = depth[y, x]
            if not (d > 0.0 and math.isfinite(d)):
                continue
            p = y * w + x
            for k in range(start[p], start[p + 1]):
                if abs(z_sorted[k] - d) <= jump * d:
                    out[y, x] += 1
    return out


def depth_support(proj: ViewProjection, depth: np.ndarray, jump: float, region: tuple[int, int, int, int]) -> I32:
    """[H, W] int32: per pixel of ``region`` (y0, y1, x0, x1), the Gaussian centres (``proj``:
    ``projection.ViewProjection``) within ``jump`` times the rendered depth of it."""
    y0, y1, x0, x1 = region
    return _support(np.ascontiguousarray(depth, np.float32), proj.start, proj.z_sorted, np.float32(jump),
                    y0, y1, x0, x1)
