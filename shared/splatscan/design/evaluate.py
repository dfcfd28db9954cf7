"""The design check scored against the synthetic truth (gt/design_deviations.json).

Per status (installed, displaced, other_type, missing, not_seen, not_in_design): precision =
right / reported, recall = right / true. An element is right when its reported status is its
true status (elements by GlobalId). An asset reported ``not_in_design`` is right when it is of
the class of a true object the design left out (``extra_objects``) and its centre lies within
``EXTRA_MATCH_M`` of that object's (building frame; one asset per object), or, without the
register, when the association evaluation matched it to such an object; recall counts every
left-out object. Assets reported ``unconfirmed``, ``duplicate`` or ``misshapen`` and elements reported
``unverified`` or ``not_checked`` count for no status (``unverified`` gives their number).
``precision`` and ``recall`` pool the four deviations (displaced, other_type, missing,
not_in_design). ``not_seen_reported_missing`` counts true not_seen elements reported missing
(the check must never claim an unseen place is empty), ``planted_not_seen_reported_missing``
those of the planted ``unseen`` elements (a true object the capture barely saw, in fewer than 3
views, is not_seen in the truth yet may be judged seen). ``held`` gives the recall of
``displaced`` and ``not_in_design`` again over the true ones whose object the register holds
as an asset of its class: what the check gets right of what detection gave it."""

from __future__ import annotations

import json
from pathlib import Path

from splatscan.design.output import JSON_NAME, read_design_check
from splatscan.design.truth import TRUTH_FORMAT
from splatscan.errors import FormatError

RULE = __doc__.split("\n\n", 1)[1].strip()
STATUSES = ("installed", "displaced", "other_type", "missing", "not_seen", "not_in_design")
DEVIATIONS = ("displaced", "other_type", "missing", "not_in_design")
EXTRA_MATCH_M = 0.75


def find_design_check(out_root: Path) -> Path | None:
    for p in (out_root / JSON_NAME, out_root / "design" / JSON_NAME):
        if p.is_file():
            return p
    return None


def _ratio(a: int, b: int) -> float | None:
    return round(a / b, 4) if b else None


def _extra_right(check: dict, extra_centers: dict[int, tuple[str, list]]) -> set[int]:
    """The left-out objects that a reported not_in_design asset is (class and place), one each."""
    import numpy as np

    pairs = sorted((float(np.linalg.norm(np.subtract(a["center"], c))), a["asset_id"], oid)
                   for a in check["assets"] if a["status"] == "not_in_design"
                   for oid, (label, c) in extra_centers.items() if label == a["class"])
    used_a, used_o = set(), set()
    for d, aid, oid in pairs:
        if d <= EXTRA_MATCH_M and aid not in used_a and oid not in used_o:
            used_a.add(aid)
            used_o.add(oid)
    return used_o


def held_recall(found: set[int], truth: dict, check: dict, held: set[int] | None) -> dict | None:
    """Recall of ``displaced`` and ``not_in_design`` over the true ones whose object the
    inventory holds as an asset (``held``: true object ids with an asset of their class): what
    the design check gets right of what detection gave it, beside the recall over all of them."""
    if held is None:
        return None
    status_of = {e["global_id"]: e["status"] for e in check["elements"]}
    displaced = [e for e in truth["elements"] if e["status"] == "displaced" and e.get("object_id") in held]
    extra = [o for o in truth["extra_objects"] if o["object_id"] in held]
    right_d = sum(status_of.get(e["global_id"]) == "displaced" for e in displaced)
    right_x = sum(o["object_id"] in found for o in extra)
    return {"displaced": {"right": right_d, "true_held": len(displaced), "recall": _ratio(right_d, len(displaced))},
            "not_in_design": {"right": right_x, "true_held": len(extra), "recall": _ratio(right_x, len(extra))}}


def score(check: dict, truth: dict, matches: list, extra_centers: dict | None = None,
          held: set[int] | None = None) -> dict:
    true_of = {e["global_id"]: e["status"] for e in truth["elements"]}
    extra = {o["object_id"] for o in truth["extra_objects"]}
    object_of = {int(p): int(g) for g, p, _ in matches}  # asset id -> gt object id
    counts = {s: {"right": 0, "reported": 0, "true": 0} for s in STATUSES}
    for status in true_of.values():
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
    reported = [a for a in check["assets"] if a["status"] == "not_in_design"]
    counts["not_in_design"]["reported"] = len(reported)
    if extra_centers is not None:
        found = _extra_right(check, extra_centers)
    else:
        found = {object_of[int(a["asset_id"])] for a in reported if object_of.get(int(a["asset_id"])) in extra}
    counts["not_in_design"]["right"] = len(found)
    per = {s: {**c, "precision": _ratio(c["right"], c["reported"]), "recall": _ratio(c["right"], c["true"])}
           for s, c in counts.items()}
    pooled = {k: sum(counts[s][k] for s in DEVIATIONS) for k in ("right", "reported", "true")}
    return {"alignment": check["alignment"]["status"], "alignment_rms_m": check["alignment"].get("rms_m"),
            "precision": _ratio(pooled["right"], pooled["reported"]), "recall": _ratio(pooled["right"], pooled["true"]),
            "per_status": per, "held": held_recall(found, truth, check, held),
            "unverified": sum(e["status"] == "unverified" for e in check["elements"]),
            "not_seen_reported_missing": unseen_as_missing,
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
        raise FormatError(truth_path, f"format is {truth.get('format')!r}", field="format",
                          expected=f"'{TRUTH_FORMAT}'")
    return score(read_design_check(check_path), truth, matches, _extra_centers(scan_root, out_root, truth),
                 _held_objects(scan_root, out_root))


def _held_objects(scan_root: Path, out_root: Path) -> set[int] | None:
    """True object ids the register holds as an asset of their class (None without a register)."""
    from splatscan.evaluate.checks import match_3d
    from splatscan.register.model import has_register, read_register

    if not has_register(out_root):
        return None
    return set(match_3d(scan_root, read_register(out_root)))


def _extra_centers(scan_root: Path, out_root: Path, truth: dict) -> dict | None:
    """{object id: (class, building-frame centre)} of the left-out objects; None without a register."""
    from splatscan.register.model import has_register, read_register

    if not has_register(out_root):
        return None
    frame = read_register(out_root).frame
    objects = {o["id"]: o for o in json.loads((scan_root / "gt" / "objects.json").read_text())}
    out = {}
    for o in truth["extra_objects"]:
        obj = objects.get(o["object_id"])
        if obj is not None:
            out[o["object_id"]] = (obj["label"], frame.to_building([obj["obox"]["center"]])[0].tolist())
    return out
