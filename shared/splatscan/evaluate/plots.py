"""Figures: the temporal F1 plot (paper Fig. 7) and qualitative views (masks coloured by id,
boxes drawn on views)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from splatscan.scene.masks import ViewMasks

_COLOURS = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown"]
_STYLES = {10: ":", 20: "--", 50: "-"}


def plot_temporal(series: dict[str, dict], full_f1: dict[str, float], path: str | Path, *, title: str = "") -> Path:
    """One line per (method, window size): F1 of each window drawn over the test views it
    covers; the full-test-set F1 of each method as a horizontal line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    for k, (name, temporal) in enumerate(series.items()):
        colour = _COLOURS[k % len(_COLOURS)]
        for size, data in temporal.items():
            # each window as a flat segment over the test views it covers
            xs, ys = [], []
            for w in data["windows"]:
                if w["f1"] is not None:
                    xs += [w["start"], w["stop"]]
                    ys += [w["f1"], w["f1"]]
            if xs:
                ax.plot(xs, ys, _STYLES.get(int(size), "-."), color=colour, marker="|", ms=6,
                        label=f"{name}, batch {size}")
        if name in full_f1 and full_f1[name] is not None:
            ax.axhline(full_f1[name], color=colour, lw=1, alpha=0.6, label=f"{name}, full test set")
    ax.set_xlabel("test view index (capture order)")
    ax.set_ylabel("F1 @ IoU 0.5")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=2, loc="lower left")
    ax.grid(alpha=0.3)
    return _save(fig, path, dpi=110)


def _save(fig, path: str | Path, *, dpi: int) -> Path:
    """Lay out ``fig``, write it to ``path`` (creating its folder) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def id_colour(i: int) -> np.ndarray:
    """A stable, well-spread RGB uint8 colour for an id (golden-ratio hue walk)."""
    import colorsys

    h = (int(i) * 0.618033988749895) % 1.0
    s = 0.55 + 0.4 * ((int(i) * 7) % 5) / 4
    return (np.array(colorsys.hsv_to_rgb(h, s, 0.95)) * 255).astype(np.uint8)


def colour_masks(vm: ViewMasks, base: np.ndarray | None = None, *, id_map: dict[int, int] | None = None,
                 alpha: float = 0.6, colour_of=None) -> np.ndarray:
    """[H, W, 3] uint8: each mask filled with its id's colour (larger masks first, so a window
    inside a door stays visible). ``id_map`` recolours ids (e.g. predicted -> matched GT id);
    ``colour_of(id)`` (an RGB array) replaces the per-id colours altogether."""
    img = np.full((vm.height, vm.width, 3), 40, np.uint8) if base is None else np.array(base[..., :3], np.uint8)
    out = img.astype(np.float32)
    for m in sorted(vm.masks, key=lambda m: -m.area):
        if colour_of is not None:
            colour = colour_of(m.id)
        else:
            colour = id_colour(id_map.get(m.id, 100000 + m.id) if id_map is not None else m.id)
        mask = m.decode()
        out[mask] = (1 - alpha) * out[mask] + alpha * colour
    return out.clip(0, 255).astype(np.uint8)


def draw_boxes(image: np.ndarray, boxes: list, colour: tuple[int, int, int], *, with_score: bool = True) -> np.ndarray:
    """[H, W, 3] uint8 with xywh boxes (objects with .bbox, .label, .score) drawn on it."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(np.asarray(image, np.uint8))
    d = ImageDraw.Draw(im)
    for b in boxes:
        x, y, w, h = b.bbox
        d.rectangle([x, y, x + w, y + h], outline=colour, width=2)
        text = f"{b.label} {b.score:.2f}" if with_score else b.label
        d.text((x + 2, y + 1), text, fill=colour)
    return np.asarray(im)


def save_panels(panels: list[tuple[str, np.ndarray]], path: str | Path, *, ncols: int | None = None) -> Path:
    """Save titled images side by side (rows of ``ncols``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(panels)
    ncols = ncols or n
    nrows = (n + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 3.2 * nrows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, img) in zip(axes.ravel(), panels, strict=False):
        ax.imshow(img)
        ax.set_title(title, fontsize=8)
    return _save(fig, path, dpi=100)
