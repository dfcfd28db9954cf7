"""Whether an asset has the shape of its class, judged by the design's own elements of it.

The codebook sometimes joins a detection to the surface behind it or to its neighbours: an
"exit sign" 4 m long across a ceiling, a "monitor" the size of the desk row it stands on. Such a
box is not the element moved elsewhere (a displaced exit sign is as large as the designed one),
and not an object the design leaves out either: it is a detection the check cannot rely on. The
design says how large a thing of each class is; a box more than ``shape_ratio`` times the
largest designed element of its class (plus ``shape_margin_m``) in length or height is
``misshapen``. Smaller boxes pass (a thing seen in part), and so do classes the design has no
element of (nothing to judge them by)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from splatscan.design.params import DesignParams


def class_extents(elements: Iterable[Any]) -> dict[str, tuple[float, float]]:
    """{class: (largest length, largest height)} of the designed elements (``size`` = [length,
    width, height])."""
    out: dict[str, tuple[float, float]] = {}
    for e in elements:
        if e.scan_class is None:
            continue
        length, _, height = (float(v) for v in e.size)
        old = out.get(e.scan_class, (0.0, 0.0))
        out[e.scan_class] = (max(old[0], length), max(old[1], height))
    return out


def fits(size: Iterable[float], reference: tuple[float, float], params: DesignParams, scale: float = 1.0) -> bool:
    """Is a box of ``size`` ([length, width, height]) within ``scale`` times the shape limit of
    ``reference``?"""
    length, _, height = (float(v) for v in size)
    ref_length, ref_height = reference
    ratio = scale * params.shape_ratio
    return (length <= ratio * ref_length + params.shape_margin_m
            and height <= ratio * ref_height + params.shape_margin_m)


def shape_problem(label: str, size: Iterable[float], extents: dict[str, tuple[float, float]],
                  params: DesignParams) -> str | None:
    """Why an asset's box is not the shape of its class (None: it is, or nothing to judge by)."""
    ref = extents.get(label)
    size = [float(v) for v in size]
    if ref is None or fits(size, ref, params):
        return None
    return (f"its box ({size[0]:.2f} m long, {size[2]:.2f} m high) is over {params.shape_ratio:g} times the largest "
            f"designed {label} ({ref[0]:.2f} m long, {ref[1]:.2f} m high): joined to something else")
