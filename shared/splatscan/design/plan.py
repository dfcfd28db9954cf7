"""A floor plan per storey: the register's rooms, each design element at its designed place
coloured by status (a line to the asset it was matched to), and the assets not in the design."""

from __future__ import annotations

from pathlib import Path

STYLE = {"installed": ("tab:green", "o"), "displaced": ("tab:orange", "s"), "other_type": ("tab:purple", "D"),
         "missing": ("tab:red", "X"), "not_seen": ("tab:gray", "o"), "unverified": ("gold", "P"),
         "not_checked": ("black", "."),
         "not_in_design": ("tab:blue", "^")}


def _storey_of(z: float, storeys) -> str | None:
    below = [s for s in storeys if s.elevation <= z + 0.3]
    return (below[-1] if below else storeys[0]).id if storeys else None


def write_plans(out: Path, register, doc: dict) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    assets = {a.id: a for a in register.assets}
    paths = []
    for storey in register.storeys or [None]:
        sid = storey.id if storey else None
        fig, ax = plt.subplots(figsize=(9, 7))
        for r in register.rooms:
            if r.storey == sid:
                xs, ys = zip(*(list(r.polygon) + [r.polygon[0]]), strict=False)
                ax.plot(xs, ys, color="0.6", lw=1)
                ax.text(sum(xs[:-1]) / len(r.polygon), sum(ys[:-1]) / len(r.polygon), r.name, color="0.5",
                        fontsize=7, ha="center")
        shown = set()
        for e in doc["elements"]:
            if _storey_of(e["center"][2], register.storeys) != sid:
                continue
            colour, marker = STYLE.get(e["status"], STYLE["not_checked"])
            label = e["status"] if e["status"] not in shown else None
            shown.add(e["status"])
            ax.scatter(e["center"][0], e["center"][1], c=colour, marker=marker, s=40, label=label, zorder=3)
            asset = assets.get(e.get("asset_id"))
            if asset is not None and e["status"] != "installed":
                ax.plot([e["center"][0], asset.center[0]], [e["center"][1], asset.center[1]], color=colour, lw=1)
        for a in doc["assets"]:
            if a.get("storey") == sid and a["status"] == "not_in_design":
                label = "not_in_design" if "not_in_design" not in shown else None
                shown.add("not_in_design")
                ax.scatter(a["center"][0], a["center"][1], c=STYLE["not_in_design"][0], marker="^", s=40,
                           label=label, zorder=3)
        ax.set_aspect("equal")
        ax.set_xlabel("building x (m)")
        ax.set_ylabel("building y (m)")
        ax.set_title(f"design check, storey {sid or '-'} (alignment {doc['alignment']['status']})")
        if shown:
            ax.legend(fontsize=7, loc="best")
        path = Path(out) / f"design_plan_{sid or 'building'}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    return paths
