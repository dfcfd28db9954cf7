"""The comparison's floor plan: the baseline's structure, base and new asset positions, arrows
for moves (the base register's building frame when there is one, else the base world's two
widest principal axes)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
ToPlan = Callable[[npt.ArrayLike], F64]  # points [N, 3] (base world) -> [N, 2] plan coordinates

COLOURS = {"unchanged": "#888888", "moved": "#1f77b4", "removed": "#d62728", "added": "#2ca02c",
           "relabelled": "#9467bd", "unverified": "#ff7f0e"}


def _plane(base_pts: F64, base_result: Path | None) -> tuple[ToPlan, tuple[str, str]]:
    """points [N, 3] (base world) -> [N, 2] plan coordinates, and the axes' names."""
    from splatscan.register.model import has_register, read_register

    if base_result is not None and has_register(base_result):
        frame = read_register(base_result).frame

        def to_building_plan(p: npt.ArrayLike) -> F64:
            return frame.to_building(np.asarray(p, np.float64))[:, :2]
        return to_building_plan, ("building x", "building y")
    c = base_pts.mean(axis=0)
    _, _, vt = np.linalg.svd(base_pts[:: max(1, len(base_pts) // 20000)] - c, full_matrices=False)
    axes = vt[:2]

    def to_principal_plan(p: npt.ArrayLike) -> F64:
        out: F64 = (np.asarray(p, np.float64) - c) @ axes.T
        return out
    return to_principal_plan, ("principal axis 1", "principal axis 2")


def plot_changes(doc: dict[str, Any], base_pts: F64, base_result: str | Path | None, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    to_plan, names = _plane(base_pts, Path(base_result) if base_result is not None else None)
    sub = base_pts[:: max(1, len(base_pts) // 15000)]
    xy = to_plan(sub)
    span = np.ptp(xy, axis=0) + 1.0
    fig, ax = plt.subplots(figsize=(min(16, 2 + span[0] / span.max() * 12), min(16, 2 + span[1] / span.max() * 12)))
    ax.scatter(xy[:, 0], xy[:, 1], s=0.2, c="#cccccc", linewidths=0, rasterized=True)
    for r in doc["changes"]:
        cls = r["class"]
        col = COLOURS[cls]
        b = to_plan(np.array([r["base_center"]]))[0] if r["base_center"] else None
        n = to_plan(np.array([r["new_center"]]))[0] if r["new_center"] else None
        if b is not None:
            ax.plot(*b, "o", ms=5 if cls == "unchanged" else 7, mfc="none", mec=col)
        if n is not None:
            ax.plot(*n, "x", ms=5 if cls == "unchanged" else 7, color=col)
        if cls in ("moved", "relabelled") and b is not None and n is not None:
            ax.annotate("", xy=n, xytext=b, arrowprops={"arrowstyle": "->", "color": col, "lw": 1.5})
        if cls != "unchanged" and not r.get("part_of"):
            at = n if n is not None else b
            assert at is not None  # every record has a centre on one side at least
            label = r["label"] if cls != "relabelled" else f"{r['base_label']}→{r['label']}"
            text = f"{r['asset_id']} {label}"
            ax.annotate(text, at, fontsize=6, color=col, xytext=(3, 3), textcoords="offset points")
    for cls, col in COLOURS.items():
        ax.plot([], [], "s", color=col, label=f"{cls} ({doc['summary'].get(cls, 0)})")
    ax.plot([], [], "o", mfc="none", mec="k", label="base position")
    ax.plot([], [], "x", color="k", label="new position (aligned)")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    q = doc["transform"]
    ax.set_title(f"{doc['new']['name']} vs {doc['base']['name']} — scale {q['s']:.4f}, "
                 f"fitness {q['fitness']:.2f}, rmse {q['inlier_rmse']:.3f}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
