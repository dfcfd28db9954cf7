"""The report's pictures: a top-down floor plan with assets by class, views with boxes."""

from __future__ import annotations

import base64
import io

import numpy as np

from splatscan.inventory import AssetRecord

PALETTE = ["#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#bfef45",
           "#fabed4", "#469990", "#dcbeff", "#9a6324", "#800000", "#aaffc3", "#808000", "#000075"]


def class_colors(classes: list[str]) -> dict[str, str]:
    return {c: PALETTE[i % len(PALETTE)] for i, c in enumerate(classes)}


def png_data_uri(data: bytes, mime: str = "image/png") -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode()}"


def up_axis(means: np.ndarray) -> int:  # means: [N, 3]
    """The vertical axis of an indoor scene: the one with the smallest extent (rooms are wider
    than they are tall)."""
    lo, hi = np.percentile(means, [1, 99], axis=0)
    return int(np.argmin(hi - lo))


def floor_plan(means: np.ndarray, centers: np.ndarray, assets: list[AssetRecord], colors: dict[str, str],
               max_points: int = 30000, seed: int = 0) -> bytes:
    """PNG: Gaussians seen from above (grey), the camera path, assets' 3D boxes drawn by class.
    means: [N, 3] Gaussian centres; centers: [V, 3] camera centres."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    up = up_axis(means)
    ax0, ax1 = [a for a in range(3) if a != up]
    rng = np.random.default_rng(seed)
    pts = means[rng.choice(len(means), min(len(means), max_points), replace=False)] if len(means) else means
    lo, hi = np.percentile(means[:, up], [2, 98]) if len(means) else (0, 1)
    # drop floor and ceiling so walls and furniture stand out
    keep = (pts[:, up] > lo + 0.1 * (hi - lo)) & (pts[:, up] < hi - 0.1 * (hi - lo))
    fig, ax = plt.subplots(figsize=(9, 7), dpi=110)
    ax.scatter(pts[keep, ax0], pts[keep, ax1], s=0.8, c="#9a9a9a", linewidths=0)
    if len(centers):
        ax.plot(centers[:, ax0], centers[:, ax1], "-", color="#555", lw=1, alpha=0.7, label="camera path")
    for a in assets:
        c = colors.get(a.label, "#000")
        ax.add_patch(Rectangle((a.bbox_min[ax0], a.bbox_min[ax1]), a.bbox_max[ax0] - a.bbox_min[ax0],
                               a.bbox_max[ax1] - a.bbox_min[ax1], fill=False, ec=c, lw=1.6))
        ax.text(a.center[ax0], a.center[ax1], str(a.object_id), color=c, fontsize=6, ha="center", va="center")
    ax.set_aspect("equal")
    ax.set_xlabel("xyz"[ax0] + " (m)")
    ax.set_ylabel("xyz"[ax1] + " (m)")
    ax.set_title("Floor plan (top-down): assets by class")
    used = sorted({a.label for a in assets})
    ax.legend(handles=[Patch(ec=colors[c], fill=False, label=c) for c in used], loc="upper left",
              bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def view_with_boxes(image: np.ndarray, boxes: list[tuple[list[float], str, int]], colors: dict[str, str],
                    min_width: int = 320) -> bytes:
    """JPEG of ``image`` (uint8 [H, W, 3]) with (bbox [x, y, w, h], label, object id) drawn."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(image)
    scale = max(1.0, min_width / img.width)
    if scale > 1:
        img = img.resize((round(img.width * scale), round(img.height * scale)), Image.Resampling.NEAREST)
    draw = ImageDraw.Draw(img)
    for (x, y, w, h), label, oid in boxes:
        c = colors.get(label, "#ffffff")
        draw.rectangle([x * scale, y * scale, (x + w) * scale, (y + h) * scale], outline=c, width=2)
        draw.text((x * scale + 2, y * scale + 1), f"{oid} {label}", fill=c)
    buf = io.BytesIO()
    img.save(buf, format="JPEG", quality=85)
    return buf.getvalue()


def cleaning_plan(means: np.ndarray, keep: np.ndarray, isolated: np.ndarray, centers: np.ndarray,
                  max_points: int = 40000, seed: int = 0) -> bytes:
    """PNG: what the splat cleaning left out, seen from above: kept Gaussians grey, faint ones
    (haze, fringes) blue, isolated ones (floaters) red, and the camera path.
    means: [N, 3]; keep, isolated: [N] bool; centers: [V, 3] camera centres."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(seed)
    up = up_axis(means[keep]) if keep.any() else 2
    ax0, ax1 = [a for a in range(3) if a != up]
    fig, ax = plt.subplots(figsize=(9, 7), dpi=110)
    faint = ~keep & ~isolated
    lo, hi = np.percentile(means[keep, up], [2, 98]) if keep.any() else (0.0, 1.0)
    between = (means[:, up] > lo + 0.1 * (hi - lo)) & (means[:, up] < hi - 0.1 * (hi - lo))  # no floor, ceiling
    for sel, colour, size, alpha, label in ((keep, "#303030", 0.8, 1.0, "kept"),
                                            (faint, "#1f5fd1", 1.2, 0.45, "faint (haze, fringes)"),
                                            (isolated, "#d62728", 1.2, 0.45, "isolated (floaters)")):
        idx = np.flatnonzero(sel & between)
        if idx.size > max_points:
            idx = rng.choice(idx, max_points, replace=False)
        ax.scatter(means[idx, ax0], means[idx, ax1], s=size, c=colour, alpha=alpha, linewidths=0,
                   label=f"{label}: {int(sel.sum()):,}")
    if len(centers):
        ax.plot(centers[:, ax0], centers[:, ax1], "-", color="#222", lw=0.8, alpha=0.8, label="camera path")
    ax.set_aspect("equal")
    ax.set_xlabel("xyz"[ax0] + " (m)")
    ax.set_ylabel("xyz"[ax1] + " (m)")
    ax.set_title("Splat cleaning before the codebook (top-down)")
    ax.legend(loc="upper right", fontsize=7, markerscale=6)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()
