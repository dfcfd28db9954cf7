"""register/floorplan.png: per storey, the rooms (name, area), the walls the partition saw,
the flight path and every asset at its oriented box, coloured by class."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from splatscan.register.model import Register, Storey
    from splatscan.register.rooms import StoreyGrid


def draw_floorplan(register: Register, grids: Mapping[str, StoreyGrid], centres_b: npt.NDArray[np.float64],
                   path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon as Patch

    storeys: list[Storey | None] = [*register.storeys] or [None]
    fig, axes = plt.subplots(1, len(storeys), figsize=(7.5 * len(storeys), 7), squeeze=False)
    labels = sorted({a.label for a in register.assets})
    cmap = plt.get_cmap("tab20")
    colour = {lab: cmap(i % 20) for i, lab in enumerate(labels)}
    room_cmap = plt.get_cmap("Pastel1")
    for ax, s in zip(axes[0], storeys, strict=False):
        sid = s.id if s is not None else None
        grid = grids.get(sid) if sid is not None else None
        if grid is not None and grid.wall.any():
            ij = np.argwhere(grid.wall)
            xy = grid.lo + (ij + 0.5) * grid.cell
            ax.scatter(xy[:, 0], xy[:, 1], s=0.4, c="0.35", marker="s", linewidths=0)
        for k, r in enumerate(x for x in register.rooms if x.storey == sid):
            ax.add_patch(Patch(np.asarray(r.polygon), closed=True, fc=room_cmap(k % 9), ec="0.2", lw=1.2, alpha=0.8))
            c = np.asarray(r.polygon).mean(axis=0)
            ax.text(c[0], c[1], f"{r.name}\n{r.area_m2:.1f} m²", ha="center", va="center", fontsize=9, weight="bold")
        if s is not None:
            on = (centres_b[:, 2] > s.elevation) & (centres_b[:, 2] < s.elevation + s.height)
            ax.plot(centres_b[on, 0], centres_b[on, 1], ".", ms=1.0, c="tab:blue", alpha=0.4)
        for a in (x for x in register.assets if x.storey == sid):
            fp = a.obox.footprint()
            ax.add_patch(Patch(fp, closed=True, fc=colour[a.label], ec="k", lw=0.4))
            ax.text(a.center[0], a.center[1], str(a.id), fontsize=5, ha="center", va="center")
        unassigned = sum(1 for a in register.assets if a.storey == sid and a.room is None)
        title = f"{s.id}: floor at {s.elevation:.2f} m, {s.height:.2f} m high" if s is not None else "no storey"
        ax.set_title(f"{title} — {unassigned} asset(s) in no room", fontsize=10)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    handles = [Line2D([], [], ls="", marker="s", color=colour[lab], label=lab) for lab in labels]
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=min(8, len(handles)), fontsize=7, frameon=False)
    fig.suptitle(f"{register.scan}: {len(register.rooms)} rooms, {len(register.assets)} assets "
                 f"(scale: {register.frame.scale_source})", fontsize=11)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
