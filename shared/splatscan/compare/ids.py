"""Stable ids across captures: what a re-scan's exports call each asset (docs/rescans.md, "Ids").

A comparison (``changes.json``) names, for each asset of the re-scan's result, the stable asset id
(the baseline's id for a matched asset, a fresh one above the baseline's largest for an added
one) and the baseline asset it carries forward. The exports of a re-scan use them: an asset
matched to the baseline gets the baseline's IFC GlobalId (read from the baseline's register, which
itself may carry an earlier capture's ids) and the stable id as its tag, so an inspector's
IFC / COBie import sees the same element again; added assets keep their own GlobalId.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from splatscan.errors import InputError

MAX_CHAIN = 8  # a re-scan of a re-scan of ...: how many baselines back the ids are followed


def latest_comparison(result_dir: str | Path) -> Path | None:
    """The newest ``result_dir/comparisons/*/`` holding a changes.json (the compare stage's), or None."""
    found = sorted((Path(result_dir) / "comparisons").glob("*/changes.json"), key=lambda p: p.stat().st_mtime)
    return found[-1].parent if found else None


def stable_ids(comparison: str | Path) -> dict[int, dict]:
    """{new codebook id: {asset_id, base_id, class}} of a comparison's records with a new asset."""
    from splatscan.compare.run import read_changes

    doc = read_changes(comparison)
    out = {}
    for r in doc["changes"]:
        if r.get("new_id") is None:
            continue
        out[int(r["new_id"])] = {"asset_id": int(r["asset_id"]), "base_id": r.get("base_id"), "class": r["class"]}
    return out


def _base_global_ids(doc: dict, depth: int) -> tuple[dict[int, str], str]:
    """{base codebook id: GlobalId} from the baseline's register (its own carried ids), else the
    ids the register would give them (``register.ids.stable_global_id`` of the base scan's name)."""
    from splatscan.register.ids import stable_global_id
    from splatscan.register.model import has_register, read_register

    base_result = Path(doc["base"].get("result") or "")
    if base_result.is_dir() and has_register(base_result):
        reg = carry_forward(read_register(base_result), base_result, depth=depth + 1)
        return {a.id: a.global_id for a in reg.assets}, "baseline register"
    name = doc["base"]["name"]
    return {int(r["base_id"]): stable_global_id(name, "asset", int(r["base_id"]))
            for r in doc["changes"] if r.get("base_id") is not None}, "baseline scan name"


def carry_forward(register, result_dir: str | Path, comparison: str | Path | None = None, *, tags: bool = False,
                  depth: int = 0):
    """``register`` with the baseline's GlobalIds on matched assets (and, with ``tags``, the
    stable asset ids as asset ids). ``comparison``: a ``splatscan compare`` folder of this
    result; default the newest ``result_dir/comparisons/*/``; none: ``register`` unchanged."""
    from splatscan.compare.run import read_changes

    if comparison is None:
        comparison = latest_comparison(result_dir)
        if comparison is None or depth >= MAX_CHAIN:
            return register
    doc = read_changes(comparison)
    new_result = doc["new"].get("result")
    if new_result and Path(new_result).is_dir() and Path(new_result).resolve() != Path(result_dir).resolve():
        raise InputError(f"{comparison} compares the result {new_result}, not {result_dir}")
    ids = stable_ids(comparison)
    base_gids, _ = _base_global_ids(doc, depth)
    assets, seen = [], set()
    # an asset the comparison does not name (a class only this scan lists) gets a tag no stable id uses
    spare = max([v["asset_id"] for v in ids.values()] + [a.id for a in register.assets] + [0]) + 1
    for a in register.assets:
        s = ids.get(a.id)
        gid = a.global_id
        if s is not None and s["base_id"] is not None and int(s["base_id"]) in base_gids:
            cand = base_gids[int(s["base_id"])]
            if cand not in seen:
                gid = cand
        seen.add(gid)
        new_id = a.id
        if tags:
            new_id = s["asset_id"] if s is not None else spare
            spare += s is None
        assets.append(dataclasses.replace(a, global_id=gid, id=new_id))
    return dataclasses.replace(register, assets=tuple(assets) if isinstance(register.assets, tuple) else assets)
