"""OUT/association_errors.png: where the association goes wrong, on the worst test views.

Each row is one view: the ground truth coloured by object, then the prediction coloured by
what its id is (``association_errors``): a correct match, an id holding two or more objects,
a fragment, an id inside an object of another label, an object of false-positive masks.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from splatscan.evaluate.association import ViewOverlap
from splatscan.evaluate.plots import colour_masks, save_panels
from splatscan.scene import ScanDir, ViewMasks

KIND_COLOURS = {
    "matched": (60, 200, 90),
    "holds 2+ objects": (230, 40, 40),
    "merge": (230, 40, 40),
    "fragment": (255, 150, 0),
    "wrong_label": (200, 60, 220),
    "off_gt": (90, 140, 230),
    "mixed": (240, 230, 60),
}
LEGEND = "green matched · red holds 2+ objects · orange fragment · purple wrong label · blue false-positive object"


def pred_kinds(errors: dict, pred_ids) -> dict[int, str]:
    """Predicted id -> the colour key of ``KIND_COLOURS``."""
    rows = {r["id"]: r for r in errors.get("unmatched_predicted", [])}
    out = {}
    for p in pred_ids:
        r = rows.get(int(p))
        if r is None:
            out[int(p)] = "matched"
        elif r.get("holds_gt") and len(r["holds_gt"]) >= 2:
            out[int(p)] = "holds 2+ objects"
        else:
            out[int(p)] = r["kind"]
    return out


def colour_by_kind(vm: ViewMasks, kinds: dict[int, str], base: np.ndarray | None) -> np.ndarray:
    return colour_masks(vm, base, alpha=0.65, colour_of=lambda i: np.array(KIND_COLOURS[kinds.get(i, "mixed")]))


def plot_association_errors(scan: ScanDir, overlaps: list[ViewOverlap], errors: dict,
                            read_view: Callable[[str], tuple[ViewMasks, ViewMasks]], path: str | Path, *,
                            n_views: int = 4) -> Path | None:
    """The ``n_views`` evaluated views with the most pixels under wrong predicted ids
    (``read_view(v)`` gives its ground truth and prediction); None when no predicted pixel is
    wrong."""
    kinds = pred_kinds(errors, {int(p) for o in overlaps for p in o.pred_ids})
    wrong = {o.view: int(sum(a for p, a in zip(o.pred_ids, o.pred_area, strict=False) if kinds[int(p)] != "matched"))
             for o in overlaps if len(o.pred_ids)}
    views = [v for v in sorted(wrong, key=lambda v: -wrong[v])[:n_views] if wrong[v] > 0]
    if not views:
        return None  # nothing predicted, or nothing wrong
    order = {o.view: k for k, o in enumerate(overlaps)}
    panels = []
    for v in sorted(views, key=order.__getitem__):
        gt, pred = read_view(v)
        base = scan.image_rgb(v)
        panels.append((f"ground truth {v}", colour_masks(gt, base)))
        panels.append((f"prediction {v}: {wrong[v]} px wrong", colour_by_kind(pred, kinds, base)))
    out = save_panels(panels, path, ncols=2)
    _caption(out, LEGEND)
    return out


def _caption(path: Path, text: str) -> None:
    """Append the legend under the figure."""
    from PIL import Image, ImageDraw

    im = Image.open(path).convert("RGB")
    canvas = Image.new("RGB", (im.width, im.height + 22), "white")
    canvas.paste(im, (0, 0))
    ImageDraw.Draw(canvas).text((8, im.height + 5), text, fill=(0, 0, 0))
    canvas.save(path)
