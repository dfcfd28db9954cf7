"""A contact sheet: for a few views, the RGB image, the true instance masks and the noisy
detector masks side by side (labels and scores written on the masks)."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from splatscan.scene import ViewMasks


def _colour(key: int) -> np.ndarray:
    rng = np.random.default_rng(key * 7919 + 13)
    return rng.uniform(60, 255, 3)


def _overlay(img: np.ndarray, masks: list[tuple[int, np.ndarray]]) -> np.ndarray:
    out = img.astype(np.float32) * 0.35
    for key, m in sorted(masks, key=lambda km: -int(km[1].sum())):  # small masks on top
        out[m] = 0.45 * out[m] + 0.55 * _colour(key)
    return out.clip(0, 255).astype(np.uint8)


def write_contact_sheet(path: str | Path, panels: list[tuple[str, np.ndarray, list, ViewMasks]],
                        cell: int = 320) -> None:
    """``panels``: (view, rgb uint8 [H, W, 3], true Instances, noisy ViewMasks) per row."""
    rows = []
    for view, img, insts, noisy in panels:
        gt_img = _overlay(img, [(i.id, i.mask) for i in insts])
        decoded = [(m, m.decode()) for m in noisy.masks]
        nz_img = _overlay(img, [(zlib.crc32(m.label.encode()) % 100003, d) for m, d in decoded])
        tiles = []
        for title, arr, notes in (
            (f"{view} rgb", img, []),
            (f"gt: {len(insts)} instances", gt_img, [(i.label, i.mask) for i in insts]),
            (f"noisy: {len(noisy.masks)} masks", nz_img, [(f"{m.label} {m.score:.2f}", d) for m, d in decoded]),
        ):
            scale = cell / arr.shape[1]
            tile = Image.fromarray(arr).resize((cell, int(round(arr.shape[0] * scale))), Image.Resampling.NEAREST)
            draw = ImageDraw.Draw(tile)
            for text, m in notes:
                ys, xs = np.nonzero(m)
                if len(xs):
                    draw.text((float(xs.mean() * scale) - 10, float(ys.mean() * scale) - 5), text, fill=(255, 255, 255))
            draw.rectangle([0, 0, cell, 14], fill=(0, 0, 0))
            draw.text((3, 1), title, fill=(255, 255, 0))
            tiles.append(np.asarray(tile))
        rows.append(np.concatenate(tiles, axis=1))
    Image.fromarray(np.concatenate(rows, axis=0)).save(path)
