"""The design check: a design model (IFC) against a result's register -> OUT/design_check.*.

``run_design_check(scan_root, result_dir, design, params, progress, *, map_path, out_dir)``
reads the design (``reader``), aligns its frame to the register's (``align``), compares each
element (``compare``, with ``visibility`` for the places no asset explains) and writes
design_check.json, design_check.csv, design_plan_<storey>.png and design_check.bcf (BCF 3.0)
in ``out_dir`` (default RESULT/design). docs/design-check.md."""

from __future__ import annotations

import time
from collections import Counter
from datetime import UTC, datetime
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from splatscan.design.align import align
from splatscan.design.bcf import DEVIATIONS, write_bcf
from splatscan.design.compare import ASSET_STATUSES, STATUSES, Placed, compare
from splatscan.design.likeness import Likeness
from splatscan.design.mapping import check_rule_classes, load_rules
from splatscan.design.output import BCF_NAME, FORMAT, write_csv, write_json
from splatscan.design.params import DesignParams
from splatscan.design.plan import write_plans
from splatscan.design.reader import read_design
from splatscan.design.visibility import (
    THIN_M,
    MaskEvidence,
    Occupancy,
    Visibility,
    box_exit,
    place_reach,
    sample_points,
)
from splatscan.errors import InputError
from splatscan.hashing import file_sha256
from splatscan.progress import ProgressFn, no_progress

DESIGN_DIR = "design"
MASK_CLEAR_M = 0.15  # a mask counts when nothing stands this far or more in front of the element's box


def _placed(elements, alignment) -> list[Placed]:
    centers = alignment.to_building(np.array([e.center for e in elements])) if elements else []
    return [Placed(e, c, (e.yaw_deg + alignment.rotation_deg) % 180.0) for e, c in zip(elements, centers, strict=False)]


def _unchecked_record(e, reason: str) -> dict:
    return {"global_id": e.global_id, "ifc_class": e.ifc_class, "name": e.name, "type": e.type_name,
            "class": e.scan_class, "status": "not_checked", "reason": reason,
            "center": [round(float(v), 3) for v in e.center], "size": [round(float(v), 3) for v in e.size],
            "yaw_deg": round(e.yaw_deg, 2), "box_source": e.box_source, "storey": e.storey, "space": e.space,
            "matched_by": e.matched_by, "rule": e.rule}


def _eye(center, cameras_b: np.ndarray) -> np.ndarray:
    """A viewpoint 2.5 m from a place towards the nearest capture camera (horizontally; the
    capture flew there, so it is inside the building) and 0.5 m above it, building frame."""
    c = np.asarray(center, float)
    toward = np.array([-1.0, -0.6, 0.0])
    if len(cameras_b):
        d = cameras_b[np.argmin(np.linalg.norm(cameras_b - c, axis=1))] - c
        if np.hypot(d[0], d[1]) > 1e-6:
            toward = np.array([d[0], d[1], 0.0])
    return c + 2.5 * toward / np.linalg.norm(toward) + [0.0, 0.0, 0.5]


def _topics(doc: dict, register, alignment, cameras_b: np.ndarray) -> list[dict]:
    inverse = np.linalg.inv(alignment.building_from_design)
    design_xyz = lambda c: inverse[:3, :3] @ np.asarray(c) + inverse[:3, 3]  # noqa: E731
    gids = {a.id: a.global_id for a in register.assets}
    topics = []
    for e in doc["elements"]:
        if e["status"] not in DEVIATIONS:
            continue
        what = f"{e['class']} ({e['ifc_class']} {e['global_id']})"
        detail = {"missing": "designed here, not found although the capture saw the place",
                  "displaced": f"found {e.get('distance_m')} m from the designed place (asset {e.get('asset_id')})",
                  "other_type": f"a {e.get('asset_class')} (asset {e.get('asset_id')}) stands at the designed place"}
        topics.append({"key": f"element/{e['global_id']}", "status": e["status"],
                       "title": f"{e['status'].replace('_', ' ')}: {what}", "description": detail[e["status"]],
                       "component": e["global_id"], "target": design_xyz(e["center"]),
                       "eye": design_xyz(_eye(e["center"], cameras_b))})
    for a in doc["assets"]:
        if a["status"] != "not_in_design":
            continue
        topics.append({"key": f"asset/{a['asset_id']}", "status": "not_in_design",
                       "title": f"not in design: {a['class']} (asset {a['asset_id']})",
                       "description": f"a {a['class']} was found in {a.get('room') or 'no room'} that the design "
                                      f"does not show; its GlobalId is the scan's register export's",
                       "component": gids[a["asset_id"]], "target": design_xyz(a["center"]),
                       "eye": design_xyz(_eye(a["center"], cameras_b))})
    return topics


def _check(scan, register, design, params: DesignParams, progress: ProgressFn, result_dir: Path):
    classes = set(scan.classes)
    checkable = [e for e in design.elements if e.scan_class in classes]
    unchecked = [_unchecked_record(e, f"class {e.scan_class!r} is not one the scan's detector looks for")
                 for e in design.elements if e.scan_class not in classes]
    alignment = align(SimpleNamespace(storeys=design.storeys, elements=checkable), register, params)
    progress(0.4, f"alignment {alignment.status}")
    if not alignment.trusted:
        reason = "the alignment is not trustworthy: " + "; ".join(alignment.reasons)
        return alignment, [_unchecked_record(e, reason) for e in checkable] + unchecked, [], None
    vis = Visibility(scan, params.max_view_range_m, params.seen_views)
    evidence = MaskEvidence(scan, params.max_view_range_m, [s for a in register.assets for s in a.sightings])

    def normal_of(p: Placed) -> np.ndarray | None:
        if p.element.size[1] >= THIN_M:
            return None
        a = np.radians(p.yaw_deg)
        ends = register.frame.to_world(np.array([p.center, p.center + [-np.sin(a), np.cos(a), 0.0]]))
        return (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])

    def seen(p: Placed, need: int | None = None) -> list[str]:
        pts = register.frame.to_world(sample_points(p.center, p.element.size, p.yaw_deg))
        return vis.seen_views(pts, float(p.element.size[1]), normal_of(p), need)

    def masks(p: Placed, views: list[str]) -> int:
        # only views whose line of sight to the centre is clear up to the element's box (plus
        # 0.15 m): a mask over the centre from a view that saw another point of the place may be
        # of a thing in front of it
        # (and at least as far as the place's own reach: the wall a thin element hangs on, at a slant)
        center = register.frame.to_world(np.asarray(p.center)[None])[0]
        normal = normal_of(p)
        clear = []
        for v in views:
            cam = scan.cameras[v]
            eye = register.frame.to_building(cam.center[None])[0]
            exit_b = box_exit(p.center, p.element.size, p.yaw_deg, eye) + MASK_CLEAR_M
            toward = p.center + exit_b * (eye - p.center) / max(float(np.linalg.norm(eye - p.center)), 1e-9)
            reach = float(np.linalg.norm(register.frame.to_world(toward[None])[0] - center))
            reach = max(reach, place_reach(cam.center, center, float(p.element.size[1]), normal) or 0.0)
            if vis.clear_to(v, center, reach):
                clear.append(v)
        return evidence.views(p.element.scan_class, center, clear)

    occupancy = Occupancy(scan, register.frame, register.rooms, register.storeys)

    def occupied(p: Placed) -> float | None:
        return occupancy.spread(p.center, p.element.size, p.yaw_deg)

    likeness = Likeness(scan, register.frame, result_dir, register.assets, [s.elevation for s in register.storeys],
                        params.occupied_std_m)
    elements, assets = compare(_placed(checkable, alignment), list(register.assets), params, seen, masks, occupied,
                               likeness.alike)
    return alignment, elements + unchecked, assets, vis.method


def run_design_check(scan_root: str | Path, result_dir: str | Path, design: str | Path,
                     params: DesignParams | None = None, progress: ProgressFn = no_progress, *,
                     map_path: str | Path | None = None, out_dir: str | Path | None = None) -> dict:
    """Check ``design`` against the register of ``result_dir``; returns a summary dict."""
    from splatscan.register.model import read_register
    from splatscan.scene import ScanDir

    t0 = time.perf_counter()
    params = params or DesignParams()
    if params.frame not in ("auto", "building"):
        raise InputError(f"frame {params.frame!r}: expected auto or building")
    scan, result_dir = ScanDir(scan_root), Path(result_dir)
    out = Path(out_dir) if out_dir is not None else result_dir / DESIGN_DIR
    register = read_register(result_dir)
    rules = load_rules(map_path)
    check_rule_classes(rules, scan.classes, map_path)
    progress(0.05, "reading the design")
    model = read_design(design, rules, scan.classes, max_bytes=params.max_ifc_bytes)
    t_read = time.perf_counter() - t0
    alignment, elements, assets, method = _check(scan, register, model, params, lambda f, m="": progress(f, m),
                                                 result_dir)
    progress(0.85, "writing")
    counts = Counter(e["status"] for e in elements)
    doc = {"format": FORMAT, "scan": scan.name, "register_scan": register.scan,
           "design": {"file": Path(design).name, "sha256": file_sha256(Path(design)), "schema": model.schema,
                      "elements_read": len(model.elements),
                      "storeys": [{"global_id": s.global_id, "name": s.name, "elevation": round(s.elevation, 4)}
                                  for s in model.storeys],
                      "ignored_by_ifc_class": dict(sorted(model.ignored.items())),
                      "map": Path(map_path).name if map_path else "default"},
           "params": params.to_dict(), "alignment": alignment.to_json(), "visibility": method,
           "summary": {**{s: counts.get(s, 0) for s in (*STATUSES, "not_checked")},
                       **{s: sum(a["status"] == s for a in assets) for s in ASSET_STATUSES}},
           "elements": elements, "assets": assets}
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_json(out, doc), write_csv(out, doc), *write_plans(out, register, doc)]
    if alignment.trusted:
        date = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        cameras_b = register.frame.to_building(np.array([c.center for c in scan.cameras.values()]))
        paths.append(write_bcf(out / BCF_NAME, _topics(doc, register, alignment, cameras_b), project=scan.name,
                               design_name=Path(design).name, date=date))
    progress(1.0, "done")
    return {"out": str(out), "alignment": alignment.status, "summary": doc["summary"],
            "files": [p.name for p in paths],
            "timings_s": {"read": round(t_read, 3), "total": round(time.perf_counter() - t0, 3)}}

