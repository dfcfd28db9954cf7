"""The design check scored against the synthetic truth (gt/design_deviations.json).

Per status (installed, displaced, other_type, missing, not_seen, not_in_design): precision =
right / reported, recall = right / true. An element is right when its reported status is its
true status (elements by GlobalId). An asset reported ``not_in_design`` is right when the
association evaluation matched it to a true object the design left out (``extra_objects``);
recall counts every left-out object. ``precision`` and ``recall`` pool the four deviations
(displaced, other_type, missing, not_in_design). ``not_seen_reported_missing`` counts true
not_seen elements reported missing (the check must never claim an unseen place is empty),
``planted_not_seen_reported_missing`` those of the planted ``unseen`` elements (a true object
the capture barely saw, in fewer than 3 views, is not_seen in the truth yet may be judged seen)."""

from __future__ import annotations

import json
from pathlib import Path

from splatscan.design.output import JSON_NAME, read_design_check
from splatscan.design.truth import TRUTH_FORMAT
from splatscan.errors import FormatError

RULE = __doc__.split("\n\n", 1)[1].strip()
STATUSES = ("installed", "displaced", "other_type", "missing", "not_seen", "not_in_design")
DEVIATIONS = ("displaced", "other_type", "missing", "not_in_design")


def find_design_check(out_root: Path) -> Path | None:
    for p in (out_root / JSON_NAME, out_root / "design" / JSON_NAME):
        if p.is_file():
            return p
    return None


def _ratio(a: int, b: int) -> float | None:
    return round(a / b, 4) if b else None


def score(check: dict, truth: dict, matches: list) -> dict:
    true_of = {e["global_id"]: e["status"] for e in truth["elements"]}
    extra = {o["object_id"] for o in truth["extra_objects"]}
    object_of = {int(p): int(g) for g, p, _ in matches}  # asset id -> gt object id
    counts = {s: {"right": 0, "reported": 0, "true": 0} for s in STATUSES}
    for gid, status in true_of.items():
        counts[status]["true"] += 1
    counts["not_in_design"]["true"] = len(extra)
    planted = {e["global_id"] for e in truth["elements"] if e.get("planted")}
    unseen_as_missing = planted_unseen_as_missing = 0
    for e in check["elements"]:
        if e["status"] not in counts:
            continue
        counts[e["status"]]["reported"] += 1
        truth_status = true_of.get(e["global_id"])
        counts[e["status"]]["right"] += truth_status == e["status"]
        wrong_missing = truth_status == "not_seen" and e["status"] == "missing"
        unseen_as_missing += wrong_missing
        planted_unseen_as_missing += wrong_missing and e["global_id"] in planted
    for a in check["assets"]:
        counts["not_in_design"]["reported"] += 1
        counts["not_in_design"]["right"] += object_of.get(int(a["asset_id"])) in extra
    per = {s: {**c, "precision": _ratio(c["right"], c["reported"]), "recall": _ratio(c["right"], c["true"])}
           for s, c in counts.items()}
    pooled = {k: sum(per[s][k] for s in DEVIATIONS) for k in ("right", "reported", "true")}
    return {"alignment": check["alignment"]["status"], "alignment_rms_m": check["alignment"].get("rms_m"),
            "precision": _ratio(pooled["right"], pooled["reported"]), "recall": _ratio(pooled["right"], pooled["true"]),
            "per_status": per, "not_seen_reported_missing": unseen_as_missing,
            "planted_not_seen_reported_missing": planted_unseen_as_missing, "conventions": RULE}


def design_metrics(scan_root: str | Path, out_root: str | Path, matches: list) -> dict | None:
    """None unless the result has a design_check.json and the scan gt/design_deviations.json."""
    scan_root, out_root = Path(scan_root), Path(out_root)
    truth_path = scan_root / "gt" / "design_deviations.json"
    check_path = find_design_check(out_root)
    if check_path is None or not truth_path.is_file():
        return None
    try:
        truth = json.loads(truth_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise FormatError(truth_path, f"not readable ({exc})") from exc
    if truth.get("format") != TRUTH_FORMAT:
        raise FormatError(truth_path, f"format is {truth.get('format')!r}", field="format", expected=f"'{TRUTH_FORMAT}'")
    return score(read_design_check(check_path), truth, matches)
