"""Stable ids across captures: what a re-scan's exports call each asset (docs/rescans.md, "Ids").

A comparison (``changes.json``) names, for each asset of the re-scan's result, the stable asset id
(the baseline's id for a matched asset, a fresh one above the baseline's largest for an added
one) and the baseline asset it carries forward. The exports of a re-scan use them: an asset
matched to the baseline gets the baseline's IFC GlobalId (read from the baseline's register, which
itself may carry an earlier capture's ids) and the stable id as its tag, so an inspector's
IFC / COBie import sees the same element again; added assets keep their own GlobalId.

What changed, per asset (``AssetChange``: the change class, the baseline's asset id and a move's
displacement), comes with it: ``carry_forward_changes`` returns it beside the register, keyed
by the id each asset has in that register (the stable id with ``tags``), and the exports write
it in each format's own way (docs/rescans.md, "Ids"; docs/register.md, "Exports").
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

from splatscan.errors import InputError
from splatscan.register.exports.changes import ASSET_CHANGE_CLASSES

if TYPE_CHECKING:
    import numpy.typing as npt

    from splatscan.register.model import Frame, Register, RegisteredAsset

MAX_CHAIN = 8  # a re-scan of a re-scan of ...: how many baselines back the ids are followed


@dataclasses.dataclass(frozen=True)
class AssetChange:
    """What the comparison says about one asset of the re-scan. ``change``: its class in
    changes.json (unchanged, moved, added, relabelled, unverified), None when the comparison
    does not name the asset (a class only this scan lists); ``baseline_asset_id``: the
    baseline's asset id it carries forward (None for added); ``displacement_m``: a moved asset's
    displacement, changes.json's vector (the baseline's world frame) turned into the exported
    register's building frame (metres, ``building_displacement``), None for every other class."""

    change: str | None
    baseline_asset_id: int | None
    displacement_m: tuple[float, float, float] | None = None

    @property
    def distance_m(self) -> float | None:
        """The displacement's length (None when there is none)."""
        if self.displacement_m is None:
            return None
        return round(math.sqrt(sum(v * v for v in self.displacement_m)), 4)


NOT_COMPARED = AssetChange(None, None)
# the classes an asset of the re-scan can have (a removed asset is the baseline's: no export lists it)
ASSET_CLASSES = ASSET_CHANGE_CLASSES  # what the exports write: the classes but "removed" (test_layering)


StableId = TypedDict("StableId", {"asset_id": int, "base_id": int | None, "class": str,
                                   "displacement_m": list[float] | None})
"""A ``stable_ids`` entry: the stable asset id, the baseline's asset id (changes.json's value: an
int, or None for an added asset), the change class and a move's displacement (base world)."""


def latest_comparison(result_dir: str | Path) -> Path | None:
    """The newest ``result_dir/comparisons/*/`` holding a changes.json (the compare stage's), or None."""
    found = sorted((Path(result_dir) / "comparisons").glob("*/changes.json"), key=lambda p: p.stat().st_mtime)
    return found[-1].parent if found else None


def stable_ids(comparison: str | Path) -> dict[int, StableId]:
    """{new codebook id: {asset_id, base_id, class, displacement_m}} of a comparison's records with
    a new asset (``displacement_m``: the record's vector, or None)."""
    from splatscan.compare.run import read_changes

    return _stable_ids(read_changes(comparison))


def _stable_ids(doc: Mapping[str, Any]) -> dict[int, StableId]:
    out: dict[int, StableId] = {}
    for r in doc["changes"]:
        if r.get("new_id") is None:
            continue
        disp = r.get("displacement_m")
        out[int(r["new_id"])] = {"asset_id": int(r["asset_id"]), "base_id": r.get("base_id"), "class": r["class"],
                                 "displacement_m": [float(v) for v in disp] if disp is not None else None}
    return out


def building_displacement(disp_base: npt.ArrayLike, transform: Mapping[str, Any],
                          frame: Frame) -> tuple[float, float, float]:
    """A displacement of changes.json (the baseline's world frame, ``x_base = s·R·x_new + t``)
    in the re-scan's building frame (``frame``: its register's ``Frame``; metres): ``M[:3, :3] @
    Rᵀ·d / s``. A transform without ``R`` and ``s`` (a hand-made changes.json) is taken as the
    identity."""
    import numpy as np

    d = np.asarray(disp_base, np.float64)
    if transform.get("R") is not None and transform.get("s"):
        d = np.asarray(transform["R"], np.float64).T @ d / float(transform["s"])
    d = frame.matrix[:3, :3] @ d
    x, y, z = (round(float(v), 4) + 0.0 for v in d)  # + 0.0: no -0.0
    return x, y, z


def _change_of(s: StableId | None, transform: Mapping[str, Any], frame: Frame) -> AssetChange:
    """The ``AssetChange`` of a ``stable_ids`` entry (None: the comparison does not name the asset)."""
    if s is None:
        return NOT_COMPARED
    disp = s["displacement_m"] if s["class"] == "moved" else None
    return AssetChange(s["class"], int(s["base_id"]) if s["base_id"] is not None else None,
                       building_displacement(disp, transform, frame) if disp is not None and len(disp) == 3 else None)


def _base_global_ids(doc: Mapping[str, Any], depth: int) -> tuple[dict[int, str], str]:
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


def carry_forward(register: Register, result_dir: str | Path, comparison: str | Path | None = None, *,
                  tags: bool = False, depth: int = 0) -> Register:
    """``register`` with the baseline's GlobalIds on matched assets (and, with ``tags``, the
    stable asset ids as asset ids). ``comparison``: a ``splatscan compare`` folder of this
    result; default the newest ``result_dir/comparisons/*/``; none: ``register`` unchanged."""
    return carry_forward_changes(register, result_dir, comparison, tags=tags, depth=depth)[0]


def carry_forward_changes(register: Register, result_dir: str | Path, comparison: str | Path | None = None, *,
                          tags: bool = False, depth: int = 0) -> tuple[Register, dict[int, AssetChange] | None]:
    """``(carry_forward(register, ...), changes)``: ``changes`` is {asset id in the returned
    register: ``AssetChange``} for every asset (``NOT_COMPARED`` for one the comparison does not
    name), or None when no comparison applies (``register`` unchanged)."""
    from splatscan.compare.run import read_changes

    if comparison is None:
        comparison = latest_comparison(result_dir)
        if comparison is None or depth >= MAX_CHAIN:
            return register, None
    doc = read_changes(comparison)
    new_result = doc["new"].get("result")
    if new_result and Path(new_result).is_dir() and Path(new_result).resolve() != Path(result_dir).resolve():
        raise InputError(f"{comparison} compares the result {new_result}, not {result_dir}")
    ids = _stable_ids(doc)
    base_gids, _ = _base_global_ids(doc, depth)
    assets: list[RegisteredAsset] = []
    seen: set[str] = set()
    changes: dict[int, AssetChange] = {}
    # an asset the comparison does not name (a class only this scan lists) gets a tag no stable id uses
    spare = max([v["asset_id"] for v in ids.values()] + [a.id for a in register.assets] + [0]) + 1
    for a in register.assets:
        s = ids.get(a.id)  # looked up by the codebook id, before ``tags`` renames the asset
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
        changes[new_id] = _change_of(s, doc.get("transform") or {}, register.frame)
    register = dataclasses.replace(register, assets=tuple(assets) if isinstance(register.assets, tuple) else assets)
    return register, changes
