"""The pictures of the checks: a travel-distance heat map per storey and a floor plan of the
failures (every subject of a rule, red where it fails, orange where it cannot be decided)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

COLOURS = {"fail": "#d62728", "cannot_decide": "#ff9f1c", "pass": "#2ca02c"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _extent(grid):
    nx, ny = grid.walkable.shape
    return (grid.lo[0], grid.lo[0] + nx * grid.cell, grid.lo[1], grid.lo[1] + ny * grid.cell)


def draw_heatmaps(results, site, out_dir: Path) -> dict[str, dict[str, str]]:
    plt = _plt()
    out: dict[str, dict[str, str]] = {}
    for res in results:
        if res.rule.check != "travel_distance":
            continue
        limit = res.rule.value("max_travel")
        for sid, dist in res.grids.items():
            grid = site.grids[sid]
            fig, ax = plt.subplots(figsize=(8, 6.5))
            ax.imshow(grid.solid.T & ~grid.walkable.T, origin="lower", extent=_extent(grid), cmap="Greys", alpha=0.5)
            d = np.where(grid.walkable & np.isfinite(dist), dist, np.nan)
            im = ax.imshow(d.T, origin="lower", extent=_extent(grid), cmap="viridis", vmin=0, vmax=limit)
            over = grid.walkable & ~(dist <= limit)
            ax.imshow(np.where(over, 1.0, np.nan).T, origin="lower", extent=_extent(grid), cmap="autumn", alpha=0.9)
            for s in site.subjects:
                if s.storey == sid and s.label in res.rule.applies_to:
                    ax.plot(*s.obox.center[:2], marker="^", c="w", mec="k", ms=9)
            fig.colorbar(im, ax=ax, label="walking distance to the nearest extinguisher (m)")
            st = next(x for x in res.storeys if x["storey"] == sid)
            ax.set_title(f"{res.rule.id} — {sid}: {st['uncovered_m2']:.1f} m² beyond {limit:.2f} m "
                         f"({100 * (st['uncovered_share'] or 0):.1f}% of {st['walkable_m2']:.0f} m² walkable; red)",
                         fontsize=9)
            ax.set_aspect("equal")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            fig.tight_layout()
            name = f"travel_{res.rule.id}_{sid}.png"
            fig.savefig(out_dir / name, dpi=100)
            plt.close(fig)
            out.setdefault(res.rule.id, {})[sid] = f"checks/{name}"
    return out


def draw_failures(results, site, scan_name: str, path: Path) -> Path:
    plt = _plt()
    from matplotlib.patches import Polygon as Patch

    storeys = list(site.storeys) or [None]
    fig, axes = plt.subplots(1, len(storeys), figsize=(8 * len(storeys), 7), squeeze=False)
    by_id = {s.id: s for s in site.subjects}
    for ax, st in zip(axes[0], storeys, strict=False):
        sid = st.id if st is not None else None
        grid = site.grids.get(sid)
        if grid is not None:
            ax.imshow(np.where(grid.walkable, 0.92, np.where(grid.solid, 0.55, 1.0)).T, origin="lower",
                      extent=_extent(grid), cmap="gray", vmin=0, vmax=1)
        for rid, rs, poly in site.rooms:
            if rs == sid and len(poly) >= 3:
                ax.add_patch(Patch(np.asarray(poly), closed=True, fc="none", ec="0.3", lw=0.8))
                c = np.asarray(poly).mean(axis=0)
                ax.text(c[0], c[1], rid, fontsize=7, color="0.3", ha="center")
        n_fail = 0
        for res in results:
            for item in res.items:
                if item.storey != sid:
                    continue
                colour = COLOURS[item.status]
                if res.rule.check == "travel_distance":
                    if item.status != "pass" and hasattr(item, "cells") and grid is not None:
                        xy = grid.centres(item.cells)
                        ax.scatter(xy[:, 0], xy[:, 1], s=1.5, c=colour, marker="s", linewidths=0, alpha=0.6)
                    n_fail += item.status == "fail"
                    continue
                a = by_id.get(item.assets[0]) if item.assets else None
                if a is None:
                    continue
                ax.add_patch(Patch(a.obox.footprint(), closed=True, fc=colour, ec="k", lw=0.4, alpha=0.9))
                if item.status != "pass":
                    n_fail += item.status == "fail"
                    ax.annotate(f"{res.rule.id}\n#{a.id}", a.obox.center[:2], fontsize=5.5, color=colour,
                                xytext=(4, 4), textcoords="offset points")
        ax.set_title(f"{sid or 'no storey'}: {n_fail} failure(s)", fontsize=10)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    handles = [plt.Line2D([], [], ls="", marker="s", color=c, label=k.replace("_", " ")) for k, c in COLOURS.items()]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(f"{scan_name}: inspection checks", fontsize=11)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
