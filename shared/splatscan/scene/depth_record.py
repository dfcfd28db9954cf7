"""How SCAN/depth/ was made: depth/render.json, written by our depth pass next to the .npy files.

Depth rendered with one ``min_opacity`` must not be mixed with depth of another, nor taken for
it: the codebook checks the record before it reads or completes depth/. A depth/ folder
without a record holds supplied depth (docs/formats.md) or depth from Luiten's rule as is, i.e.
``min_opacity`` 0.

``min_opacity = "auto"`` decides from the scene: translucent Gaussians (opacity below
``HAZE_OPACITY``) are left out of the depth when they are a small minority
(at most ``HAZE_MAX_SHARE``) among opaque surfaces, which is what haze and floaters are;
when more of the scene is translucent its surfaces are too, and the depth is Luiten's as is.
Under "auto", supplied depth is used as it is.

``clean`` (``splatscan.scene.cleaning.CleanParams`` as a dict, or None) says the depth was
rendered from the splat's surface Gaussians only (haze and floaters left out); the record keeps
it under "clean", and depth cleaned one way is never completed or read as depth made another.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, SupportsFloat, SupportsIndex

import numpy as np
import numpy.typing as npt

from splatscan.errors import FormatError, InputError
from splatscan.scene.scandir import ScanDir

RECORD_NAME = "render.json"
RECORD_FORMAT = "splatscan-depth/1"
AUTO = "auto"
HAZE_OPACITY = 0.3
HAZE_MAX_SHARE = 0.1


def parse_min_opacity(value: object) -> float | str:
    """"auto" or a float in [0, 1); anything else is refused."""
    if isinstance(value, str) and value.strip().lower() == AUTO:
        return AUTO
    try:
        if not isinstance(value, (str, SupportsFloat, SupportsIndex)):
            raise TypeError(type(value).__name__)
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"min_opacity = {value!r}: expected 'auto' or a number in [0, 1)") from None
    if not 0.0 <= v < 1.0:
        raise InputError(f"min_opacity = {v}: must be 'auto' or in [0, 1)")
    return v


def haze_threshold(opacities: npt.ArrayLike) -> float:
    """The "auto" min_opacity for a scene with these Gaussian opacities."""
    values = np.asarray(opacities)
    share = float(np.mean(values < HAZE_OPACITY)) if values.size else 0.0
    return HAZE_OPACITY if 0.0 < share <= HAZE_MAX_SHARE else 0.0


def record_path(scan: ScanDir) -> Path:
    return scan.root / "depth" / RECORD_NAME


def read_depth_record(scan: ScanDir) -> dict[str, Any] | None:
    path = record_path(scan)
    if not path.is_file():
        return None
    try:
        doc: object = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(path, f"not readable JSON ({exc})", hint="delete it and render depth again") from exc
    if not isinstance(doc, dict) or doc.get("format") != RECORD_FORMAT or \
            not isinstance(doc.get("min_opacity"), (int, float)):
        raise FormatError(path, "not a depth render record", field="format",
                          expected=f'{{"format": "{RECORD_FORMAT}", "min_opacity": <number>}}')
    return doc


def write_depth_record(scan: ScanDir, min_opacity: float, backend: str, clean: dict[str, Any] | None = None,
                       clean_report: dict[str, Any] | None = None) -> None:
    path = record_path(scan)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.part")
    doc: dict[str, Any] = {"format": RECORD_FORMAT, "depth": "median (transmittance crosses 0.5)",
           "min_opacity": float(min_opacity), "backend": backend, "clean": clean}
    if clean_report is not None:
        doc["clean_report"] = {k: v for k, v in clean_report.items() if k != "params"}
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)


def _clean_of(record: dict[str, Any] | None) -> dict[str, Any] | None:
    clean = None if record is None else record.get("clean")
    return clean if isinstance(clean, dict) else None


def depth_opacity_to_render(scan: ScanDir, min_opacity: object, views: list[str],
                            opacities: npt.ArrayLike | None = None, clean: dict[str, Any] | None = None) -> float:
    """The min_opacity to render the missing depth of ``views`` with: "auto" resolved from the
    scene's Gaussian ``opacities`` (read from gaussians.ply when not given; supplied depth
    without a record counts as Luiten's), after checking that the depth already there was made
    the same way."""
    requested = parse_min_opacity(min_opacity)
    if not isinstance(requested, str):  # a number; the one string parse_min_opacity returns is AUTO
        check_depth_record(scan, requested, views, clean)
        return requested
    present = any(scan.depth_path(v).is_file() for v in views)
    if present and read_depth_record(scan) is None:
        check_depth_record(scan, 0.0, views, clean)
        return 0.0
    value = haze_threshold(scan.gaussians().opacities if opacities is None else opacities)
    check_depth_record(scan, value, views, clean)
    return value


def check_depth_record(scan: ScanDir, min_opacity: float, views: list[str],
                       clean: dict[str, Any] | None = None) -> None:
    """Refuse when depth/ already holds depth for ``views`` made with another min_opacity or
    another cleaning of the splat."""
    present = [v for v in views if scan.depth_path(v).is_file()]
    if not present:
        return
    record = read_depth_record(scan)
    have = 0.0 if record is None else float(record["min_opacity"])
    have_clean = _clean_of(record)
    if record is not None and have_clean != clean:  # supplied depth (no record) is used as it is
        made = "from the whole splat" if have_clean is None else f"from the splat cleaned with {have_clean}"
        want = "from the whole splat (clean=off)" if clean is None else f"from the splat cleaned with {clean}"
        raise InputError(f"{scan.root / 'depth'}: its depth for {len(present)} view(s) was rendered {made} "
                         f"(depth/render.json), but depth {want} was asked for. Delete depth/ (or render it "
                         f"again with `splatscan render {scan.root} --depth --no-resume`, with the same clean "
                         f"setting), or run the codebook with the setting the depth was made with.")
    if abs(have - float(min_opacity)) <= 1e-9:
        return
    made = ("has no depth/render.json (supplied depth, or rendered with min_opacity 0)" if record is None
            else f"was rendered with min_opacity {have:g} (depth/render.json)")
    raise InputError(f"{scan.root / 'depth'}: its depth for {len(present)} view(s) {made}, but min_opacity "
                     f"{min_opacity:g} was asked for. Render it again with `splatscan render {scan.root} --depth "
                     f"--no-resume --min-opacity {min_opacity:g}`, or ask for min_opacity {have:g}.")
