"""Check metrics against gt/violations.json (docs/checks.md).

- assets are matched to true objects in 3D: per class, one to one (Hungarian) on the distance
  between the register box's centre (mapped to the world frame) and the true box's, a match
  when it is under max(0.3 m, half the true box's largest side); the checks are about where
  things are, and most objects are seen in no test view of the association evaluation.
- per-asset rules (mounting height, obstruction, exit sign at a door, exit sign visible): a
  true violation is found when the asset matched to its object fails the rule; it is missed when
  that asset passes, has no item of the rule (e.g. detected as another class) or no asset is
  matched to the object; "cannot decide" on it is counted apart (cannot_decide.on_violations),
  neither found nor missed. A failure of an asset whose object complies (or that matches no
  object) is a false failure; "cannot decide" on a compliant object is counted apart
  (cannot_decide.on_compliant). Violations the truth itself leaves ambiguous (gt ``ambiguous``)
  are not scored.
- travel distance: true uncovered regions (world frame) against the failing regions of
  checks.json mapped through the register's frame: a true region is found when failing regions
  cover at least half of it (or it lies at least half inside one); a failing region is a
  false failure when less than half of it lies within 1 m of a true region.
precision = found / (found + false failures), recall = found / (found + missed), pooled over
the rules and per rule; ``planted`` gives the recall of the planted violations alone."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from splatscan.errors import FormatError

RULE = __doc__.split("\n\n", 1)[1].strip()


def _ratio(a: int, b: int):
    return round(a / b, 4) if b else None


def _travel(gt_rule: dict, pred_rule: dict | None, frame) -> dict:
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    def poly(rings):
        ps = [Polygon(r).buffer(0) for r in rings if len(r) >= 3]
        return unary_union(ps) if ps else Polygon()

    true = [(v, poly(v["polygons"])) for v in gt_rule["violations"]]
    preds, undecided = [], 0
    for it in (pred_rule or {}).get("items", []):
        rings = it.get("polygons") or []
        world = []
        for r in rings:
            xyz = np.array([[x, y, 0.0] for x, y in r], np.float64)
            world.append(frame.to_world(xyz)[:, :2].tolist())
        if it["status"] == "fail":
            preds.append(poly(world))
        elif it["status"] == "cannot_decide":
            undecided += 1
    found = missed = planted_found = planted_n = 0
    for v, t in true:
        cover = sum(t.intersection(p).area for p in preds)
        ok = t.area > 0 and (cover >= 0.5 * t.area or any(p.area > 0 and t.intersection(p).area >= 0.5 * p.area
                                                          for p in preds))
        found += ok
        missed += not ok
        if v.get("planted"):
            planted_n += 1
            planted_found += ok
    near = unary_union([t.buffer(1.0) for _, t in true]) if true else Polygon()
    false = sum(1 for p in preds if p.area > 0 and p.intersection(near).area < 0.5 * p.area)
    return {"found": found, "missed": missed, "false_failures": false,
            "cannot_decide": {"on_violations": 0, "on_compliant": 0, "regions": undecided},
            "planted": {"n": planted_n, "found": planted_found}, "n_true": len(true), "n_failing": len(preds)}


def _per_asset(gt_rule: dict, pred_rule: dict | None, match: dict[int, int]) -> dict:
    inv = {p: g for g, p in match.items()}
    status = {}
    unconfirmed = set((pred_rule or {}).get("unconfirmed", []))
    for it in (pred_rule or {}).get("items", []):
        if it["assets"]:
            status[it["assets"][0]] = it["status"]
    viol = {v["object"]: v for v in gt_rule["violations"]}
    ambiguous = {a["object"] for a in gt_rule.get("ambiguous", [])}
    found = missed = cd_v = cd_c = false = 0
    planted_n = planted_found = 0
    missed_objects, false_assets = [], []
    for g, v in viol.items():
        p = match.get(g)
        s = status.get(p) if p is not None else None
        if s == "fail":
            found += 1
        elif s == "cannot_decide":
            cd_v += 1
        else:
            missed += 1
            why = ("not detected" if p is None else "passed" if s == "pass" else
                   "unconfirmed detection (under the confidence threshold)" if p in unconfirmed else
                   "no item of this rule for the asset")
            missed_objects.append({"object": g, "asset": p, "why": why})
        if v.get("planted"):
            planted_n += 1
            planted_found += s == "fail"
    for p, s in status.items():
        g = inv.get(p)
        if g in viol or g in ambiguous:
            continue
        if s == "fail":
            false += 1
            false_assets.append({"asset": p, "object": g})
        elif s == "cannot_decide":
            cd_c += 1
    return {"found": found, "missed": missed, "false_failures": false,
            "cannot_decide": {"on_violations": cd_v, "on_compliant": cd_c},
            "planted": {"n": planted_n, "found": planted_found}, "n_true": len(viol),
            "n_failing": sum(1 for s in status.values() if s == "fail"),
            "missed_objects": missed_objects, "false_failure_assets": false_assets}


def match_3d(scan_root: Path, register) -> dict[int, int]:
    """{true object id: asset id}: per class, Hungarian on the box centres' distance (world)."""
    from scipy.optimize import linear_sum_assignment

    objects = json.loads((scan_root / "gt" / "objects.json").read_text())
    out = {}
    for label in sorted({o["label"] for o in objects}):
        true = [o for o in objects if o["label"] == label and "obox" in o]
        pred = [a for a in register.assets if a.label == label]
        if not true or not pred:
            continue
        tc = np.array([o["obox"]["center"] for o in true], np.float64)
        pc = register.frame.to_world(np.array([a.obox.center for a in pred], np.float64))
        d = np.linalg.norm(tc[:, None, :] - pc[None, :, :], axis=2) / register.frame.scale
        reach = np.array([max(0.3, 0.5 * max(o["obox"]["size"])) for o in true])
        rows, cols = linear_sum_assignment(np.where(d <= reach[:, None], d, 1e6))
        for i, j in zip(rows, cols, strict=False):
            if d[i, j] <= reach[i]:
                out[int(true[i]["id"])] = int(pred[j].id)
    return out


def checks_metrics(scan_root: str | Path, out_root: str | Path, matches: list | None = None) -> dict | None:
    """None when the scan has no gt/violations.json or the result no checks.json."""
    from splatscan.checks.run import CHECKS_FILE, read_checks
    from splatscan.register.model import read_register

    scan_root, out_root = Path(scan_root), Path(out_root)
    path = scan_root / "gt" / "violations.json"
    if not path.is_file() or not (out_root / CHECKS_FILE).is_file():
        return None
    try:
        gt = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise FormatError(path, f"not readable ({exc})") from exc
    if gt.get("format") != "splatscan-violations/1":
        raise FormatError(path, f"format is {gt.get('format')!r}", field="format", expected="'splatscan-violations/1'")
    pred = read_checks(out_root)
    register = read_register(out_root)
    frame = register.frame
    match = match_3d(scan_root, register)
    by_id = {r["id"]: r for r in pred["rules"]}
    per_rule = {}
    for g in gt["rules"]:
        pr = by_id.get(g["rule"])
        per_rule[g["rule"]] = (_travel(g, pr, frame) if g["check"] == "travel_distance" else _per_asset(g, pr, match))
        per_rule[g["rule"]]["in_result"] = pr is not None
    tot = {k: sum(r[k] for r in per_rule.values()) for k in ("found", "missed", "false_failures")}
    for r in per_rule.values():
        r["precision"] = _ratio(r["found"], r["found"] + r["false_failures"])
        r["recall"] = _ratio(r["found"], r["found"] + r["missed"])
    cd = {"on_violations": sum(r["cannot_decide"]["on_violations"] for r in per_rule.values()),
          "on_compliant": sum(r["cannot_decide"]["on_compliant"] for r in per_rule.values()),
          "travel_regions": sum(r["cannot_decide"].get("regions", 0) for r in per_rule.values())}
    planted = {"n": sum(r["planted"]["n"] for r in per_rule.values()),
               "found": sum(r["planted"]["found"] for r in per_rule.values())}
    planted["recall"] = _ratio(planted["found"], planted["n"])
    return {"rule": RULE, "matched_objects": len(match),
            "precision": _ratio(tot["found"], tot["found"] + tot["false_failures"]),
            "recall": _ratio(tot["found"], tot["found"] + tot["missed"]), **tot, "cannot_decide": cd,
            "planted": planted, "per_rule": per_rule}
