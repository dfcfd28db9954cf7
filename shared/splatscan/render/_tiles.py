"""What the numba compositors share (the CPU backend's ``_composite`` and the differentiable
``numba_autograd`` kernels): the packed record of one visible Gaussian, a tile's bounds, the
pixel span of one row, and the per-pixel alpha of the 3DGS compositing step. One home, so the
forward, the median-depth pass and the backward pass cannot drift apart. Internal to
``splatscan.render``.

These helpers are inlined into the kernels; numba's on-disk cache keys a kernel on its own
file only, so after editing this file remove the ``__pycache__/*.nbi|*.nbc`` of
``cpu_backend`` and ``numba_autograd`` (or touch those files) before measuring anything."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# one visible Gaussian's record, packed in depth order so that every tile walks its list
# through one 64-byte cache line per Gaussian: 2D mean, conic (a, b, c), opacity, view depth,
# pixel bbox (x0, x1, y0, y1 inclusive), the power below which alpha < alpha_min, 1 / a,
# and the conic's determinant term used by ``row_span``
MX, MY, CA, CB, CC, OP, Z, X0, X1, Y0, Y1, LIM, INVCA, CDET = range(14)
REC = 16


@nb.njit(cache=True, inline="always")
def tile_bounds(ti, ntx, tile, width, height):
    """(x0, y0, x1, y1, width) of tile ``ti`` in a grid ``ntx`` tiles wide, clipped to the image
    (x1, y1 inclusive)."""
    tx0 = (ti % ntx) * tile
    ty0 = (ti // ntx) * tile
    tx1 = min(tx0 + tile, width) - 1
    ty1 = min(ty0 + tile, height) - 1
    return tx0, ty0, tx1, ty1, tx1 - tx0 + 1


@nb.njit(cache=True, inline="always")
def row_span(py, mx, my, ca, cb, cdet, lim, inv_ca):
    """(dy, lo, hi): the pixels of row ``py`` where a Gaussian's power can reach ``lim`` form an
    interval in x (the roots of a quadratic), widened by 1 px; the other pixels fail the
    alpha_min test anyway. ``lo > hi`` when the row has none."""
    dy = my - (np.float32(py) + np.float32(0.5))
    disc = -cdet * dy * dy - np.float32(2.0) * ca * lim
    if disc < 0:
        return dy, 1, 0
    sq = math.sqrt(disc)
    lo = int(math.floor(mx - (sq - cb * dy) * inv_ca - np.float32(0.5))) - 1
    hi = int(math.ceil(mx + (sq + cb * dy) * inv_ca - np.float32(0.5))) + 1
    return dy, lo, hi


@nb.njit(cache=True, inline="always")
def row_pixels(py, mx, my, ca, cb, cdet, lim, inv_ca, x0, x1, tx0, ty0, tw):
    """The pixels a Gaussian may reach in row ``py`` of a tile: (dy, first px, last px + 1, the
    row's offset in the tile's pixel arrays); an empty range where it reaches none."""
    dy, lo, hi = row_span(py, mx, my, ca, cb, cdet, lim, inv_ca)
    return dy, max(x0, lo), min(x1, hi) + 1, (py - ty0) * tw - tx0


@nb.njit(cache=True, inline="always")
def pixel_alpha(mx, ca, cb, cc, o, lim, px, dy, alpha_min, alpha_max):
    """The compositing step's alpha of one Gaussian at pixel column ``px`` of a row ``dy`` below
    its mean: (alpha, exp(power), dx); alpha is -1 where the Gaussian does not count there
    (power > 0, or alpha under ``alpha_min``). alpha = min(alpha_max, o * exp(power)) with
    power = -(a dx^2 + c dy^2) / 2 - b dx dy, dx and dy from the pixel centre."""
    dx = mx - (np.float32(px) + np.float32(0.5))
    power = np.float32(-0.5) * (ca * dx * dx + cc * dy * dy) - cb * dx * dy
    if power > 0 or power < lim:  # power < lim: alpha < alpha_min, no exp needed
        return np.float32(-1.0), np.float32(0.0), dx
    gexp = math.exp(power)
    alpha = min(alpha_max, o * gexp)
    if alpha < alpha_min:
        return np.float32(-1.0), np.float32(0.0), dx
    return alpha, gexp, dx


@nb.njit(cache=True, inline="always")
def unpack(rec, r, tx0, ty0, tx1, ty1):
    """Record ``r`` of ``rec`` [M, REC] float32: its pixel box clipped to the tile (x0, x1, y0,
    y1 inclusive) and (mx, my, a, b, c, opacity, lim, 1/a, cdet) for ``row_span``/``pixel_alpha``."""
    return (max(int(rec[r, X0]), tx0), min(int(rec[r, X1]), tx1), max(int(rec[r, Y0]), ty0),
            min(int(rec[r, Y1]), ty1), rec[r, MX], rec[r, MY], rec[r, CA], rec[r, CB], rec[r, CC], rec[r, OP],
            rec[r, LIM], rec[r, INVCA], rec[r, CDET])


@nb.njit(cache=True, inline="always")
def transmit(tp, alpha, t_min):
    """One front-to-back step at a pixel of transmittance ``tp``: (weight alpha * tp, the new
    transmittance); the new transmittance is -1 when it would fall below ``t_min`` (the
    pixel is done and this Gaussian does not count)."""
    test_t = tp * (np.float32(1.0) - alpha)
    if test_t < t_min:
        return np.float32(0.0), np.float32(-1.0)
    return alpha * tp, test_t
