"""The checks stage: a registered result -> OUT/checks.json and OUT/checks/ (docs/checks.md)."""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress

CHECKS_FORMAT = "splatscan-checks/1"
CHECKS_FILE = "checks.json"
CHECKS_DIR = "checks"


@dataclass(frozen=True)
class CheckParams:
    rules: tuple[str, ...] = ()
    """Rule files (paths) or built-in rule set names; empty: the built-in nfpa10 and
    osha-exit-signs."""
    cell_m: float = 0.1
    """The walkable grid's resolution, metres."""
    min_confidence: float = 0.25
    """Assets the codebook is less sure of (its ``confidence``) are unconfirmed detections: no
    finding rests on them (listed per rule as ``unconfirmed``; an area covered only by an
    unconfirmed extinguisher cannot be decided)."""

    def __post_init__(self) -> None:
        rules = self.rules
        if isinstance(rules, (str, Path)):
            rules = (str(rules),)
        object.__setattr__(self, "rules", tuple(str(r) for r in (rules or ())))

    def check(self) -> None:
        if not 0.02 <= self.cell_m <= 0.5:
            raise InputError(f"cell_m {self.cell_m}: expected 0.02..0.5 metres")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise InputError(f"min_confidence {self.min_confidence}: expected 0..1")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["rules"] = list(self.rules)
        return d


def object_geometry(gaussians, result_dir: Path, register, max_points: int = 4000):
    """Per asset: the one-sided spread of its box's top and bottom (how far the 2nd/98th
    percentile heights of its Gaussians, what the register's box spans, lie from the 5th/95th
    and 0.5th/99.5th, the larger; at least 1 cm) and its Gaussians' centres in the building
    frame (at most ``max_points``, evenly thinned)."""
    from splatscan.register.geometry import read_object_gaussians

    means = gaussians.means
    sets = read_object_gaussians(result_dir, len(means))
    spreads, points = {}, {}
    for a in register.assets:
        rows = sets.get(a.id)
        if rows is None or len(rows) == 0:
            spreads[a.id] = (0.05, 0.05)
            continue
        pts = register.frame.to_building(means[rows].astype(np.float64))
        points[a.id] = pts[:: max(1, len(pts) // max_points)]
        if len(rows) < 10:
            spreads[a.id] = (0.05, 0.05)  # a handful of Gaussians: a coarse box
            continue
        p = np.percentile(pts[:, 2], [0.5, 2, 5, 95, 98, 99.5])
        spreads[a.id] = (float(max(p[5] - p[4], p[4] - p[3], 0.01)), float(max(p[1] - p[0], p[2] - p[1], 0.01)))
    return spreads, points


def register_site(scan_root: Path, result_dir: Path, register, cell: float, min_confidence: float = 0.0):
    from splatscan.checks.engine import Site, Subject
    from splatscan.checks.walkable import register_grids
    from splatscan.scene import ScanDir

    scan = ScanDir(scan_root)
    gaussians = scan.gaussians()
    spreads, points = object_geometry(gaussians, result_dir, register)
    seen = sighting_cameras(scan, register)
    subjects = []
    for a in register.assets:
        top_sigma, bottom_sigma = spreads.get(a.id, (0.05, 0.05))
        subjects.append(Subject(a.id, a.label, a.storey, a.room, a.obox, top_sigma, bottom_sigma,
                                evidence=f"register/{a.best_view.crop}" if a.best_view and a.best_view.crop else None,
                                confidence=float(a.confidence), points=points.get(a.id, np.zeros((0, 3))),
                                seen_from=seen.get(a.id)))
    grids = register_grids(gaussians, register, subjects, cell)
    rooms = [(r.id, r.storey, [list(p) for p in r.polygon]) for r in register.rooms]
    return Site(list(register.storeys), rooms, subjects, grids, float(register.frame.floor_rms_m), min_confidence,
                walls=wall_samples(gaussians, register))


def sighting_cameras(scan, register) -> dict[int, np.ndarray]:
    """{asset id: [K, 3] the building-frame centres of the cameras of its sightings}."""
    cams = scan.cameras
    centre = {v: c.center for v, c in cams.items()}
    out = {}
    for a in register.assets:
        views = [s.view for s in a.sightings if s.view in centre]
        if views:
            out[a.id] = register.frame.to_building(np.array([centre[v] for v in views], np.float64))
    return out


def wall_samples(gaussians, register):
    """The splat's vertical surface Gaussians in the building frame (the walls a unit hangs on)."""
    from splatscan.checks.front import WallSamples
    from splatscan.register.frame import SurfaceSamples, surface_samples

    samples = surface_samples(gaussians)
    frame = register.frame
    samples_b = SurfaceSamples(samples.rows, frame.to_building(samples.means),
                               samples.normals @ (frame.matrix[:3, :3] / frame.scale).T,
                               samples.areas * frame.scale ** 2)
    return WallSamples.from_samples(samples_b)


def strays_json(site) -> list[dict]:
    """Each stray piece once: what it is said to be and why it is not judged as one."""
    by_id = {s.id: s for s in site.subjects}
    return [{"asset": k, "label": by_id[k].label, "size_m": [round(float(v), 3) for v in by_id[k].obox.size],
             "where": [round(float(v), 3) for v in by_id[k].obox.center], "reason": why}
            for k, why in sorted(site.strays().items())]


def results_json(results, site, ruleset) -> list[dict]:
    docs = []
    for res in results:
        d = res.rule.to_json()
        d.update({"status": res.status, "counts": res.counts(), "items": [i.to_json() for i in res.items],
                  "unconfirmed": sorted(res.unconfirmed), "strays": sorted(res.strays)})
        if res.storeys:
            d["storeys"] = res.storeys
        docs.append(d)
    return docs


def run_checks(scan_root: str | Path, out_root: str | Path, params: CheckParams = CheckParams(),
               progress: ProgressFn = no_progress, *, write_to: str | Path | None = None) -> dict:
    """Evaluate the rule set on the register of the result ``out_root``; writes
    ``checks.json`` and ``checks/`` into ``write_to`` (default: the result directory)."""
    from splatscan.checks.engine import evaluate_rules
    from splatscan.checks.plots import draw_failures, draw_heatmaps
    from splatscan.checks.rules import load_rules
    from splatscan.register.model import has_register, read_register

    params.check()
    scan_root, result = Path(scan_root), Path(out_root)
    dest = Path(write_to) if write_to is not None else result
    if not has_register(result):
        raise InputError(f"{result}: has no register (register/register.json); the checks need the storeys, rooms and "
                         f"asset boxes of `splatscan register {scan_root} {result}` (the register stage) first")
    t0 = time.perf_counter()
    ruleset = load_rules(list(params.rules))
    progress(0.05, "reading the register")
    register = read_register(result)
    progress(0.1, "walkable floor")
    site = register_site(scan_root, result, register, params.cell_m, params.min_confidence)
    timings = {"site": time.perf_counter() - t0}
    t1 = time.perf_counter()
    progress(0.5, "rules")
    results = evaluate_rules(ruleset.rules, site)
    timings["rules"] = time.perf_counter() - t1
    out_dir = dest / CHECKS_DIR
    if out_dir.exists():
        shutil.rmtree(out_dir)
    (out_dir / "evidence").mkdir(parents=True, exist_ok=True)
    progress(0.8, "pictures")
    heatmaps = draw_heatmaps(results, site, out_dir)
    plan = draw_failures(results, site, register.scan, out_dir / "floorplan.png")
    rules_doc = results_json(results, site, ruleset)
    by_id = {s.id: s for s in site.subjects}
    for d in rules_doc:
        for st in d.get("storeys", []):
            if st["storey"] in heatmaps.get(d["id"], {}):
                st["heatmap"] = heatmaps[d["id"]][st["storey"]]
        for item in d["items"]:
            crops = []
            for aid in item["assets"][:6]:
                src = by_id[aid].evidence if aid in by_id else None
                if src and (result / src).is_file():
                    target = out_dir / "evidence" / f"{aid}.jpg"
                    if not target.is_file():
                        shutil.copyfile(result / src, target)
                    crops.append(f"{CHECKS_DIR}/evidence/{aid}.jpg")
            item["evidence"] = crops
    counts = {s: sum(d["counts"][s] for d in rules_doc) for s in ("pass", "fail", "cannot_decide")}
    doc: dict[str, Any] = {"format": CHECKS_FORMAT, "scan": register.scan, "result": str(result),
           "ruleset": ruleset.to_json(), "params": params.to_dict(),
           "summary": {"rules": len(rules_doc), "failed_rules": [d["id"] for d in rules_doc if d["status"] == "fail"],
                       "undecided_rules": [d["id"] for d in rules_doc if d["status"] == "cannot_decide"],
                       "items": counts,
                       **({"assets_corrected": register.corrections["assets_corrected"]}
                          if register.corrections else {})},
           "rules": rules_doc, "strays": strays_json(site),
           "floorplan": f"{CHECKS_DIR}/{plan.name}",
           "timings_s": {k: round(v, 3) for k, v in timings.items()}}
    path = dest / CHECKS_FILE
    dest.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)
    progress(1.0, "done")
    return {"checks": str(path), "rules": len(rules_doc), "failed_rules": doc["summary"]["failed_rules"],
            "items": counts, "timings_s": doc["timings_s"]}


def read_checks(result_dir: str | Path) -> dict:
    """``OUT/checks.json``, its format checked."""
    from splatscan.errors import FormatError, read_format_json

    path = Path(result_dir) / CHECKS_FILE
    doc = read_format_json(path, CHECKS_FORMAT, missing_hint="run `splatscan check SCAN RESULT` first")
    for i, r in enumerate(doc.get("rules") or []):
        for k in ("id", "status", "items"):
            if k not in r:
                raise FormatError(path, f"missing {k!r}", field=f"rules[{i}].{k}")
    return doc
