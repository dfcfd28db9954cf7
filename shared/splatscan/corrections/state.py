"""A job's inventory as the corrections see it: the base (what the codebook found) and the
corrected assets, conflicts and redirects that applying a scan's edits gives."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.corrections.edits import AssetState, AttrValue, Vec3
from splatscan.errors import InputError
from splatscan.inventory import AssetRecord, Sighting, read_inventory

Rows = npt.NDArray[np.int64]
EMPTY_ROWS: Rows = np.zeros(0, np.int64)


def vec(x: npt.ArrayLike) -> Vec3:
    a = np.asarray(x, np.float64)
    return (float(a[0]), float(a[1]), float(a[2]))


def fit_box(points: npt.NDArray[np.floating[Any]]) -> tuple[Vec3, Vec3, Vec3]:
    """(bbox_min, bbox_max, centre) of points: the codebook's box of an object's Gaussians."""
    return vec(points.min(axis=0)), vec(points.max(axis=0)), vec(points.mean(axis=0))


class AssetNotFound(InputError):
    """No asset of that id in the corrected inventory (404)."""

    def __init__(self, asset_id: int, job: str | None = None) -> None:
        self.asset_id = asset_id
        super().__init__(f"asset {asset_id}: not found" + (f" in job {job}" if job else ""))


class AssetRedirected(InputError):
    """The asset was merged into another (410 naming ``into``)."""

    def __init__(self, asset_id: int, into: int) -> None:
        self.asset_id, self.into = asset_id, into
        super().__init__(f"asset {asset_id}: merged into asset {into}; edit that one")


class EditRejected(InputError):
    """The request does not apply to the current state (already true, nothing to split, ...)."""


@dataclass(frozen=True)
class Base:
    """What a job's codebook found: its assets, their Gaussian rows, and (when the scan was
    given) the Gaussians' centres, used to refit boxes."""

    job: str
    assets: tuple[AssetRecord, ...]
    groups: dict[int, Rows]
    means: npt.NDArray[np.float64] | None = None
    result_dir: Path | None = None

    @property
    def max_id(self) -> int:
        return max((a.object_id for a in self.assets), default=0)

    @cached_property
    def initial(self) -> dict[int, CorrectedAsset]:
        """The assets as corrected assets before any edit (made once per base: they are immutable)."""
        return {a.object_id: CorrectedAsset.of(a) for a in self.assets}


def load_base(result_dir: str | Path, *, job: str | None = None, means: npt.ArrayLike | None = None) -> Base:
    """A result directory's inventory and object_gaussians.npz (absent: no rows). ``job``
    defaults to the directory's name; ``means`` [N, 3] are the scene's Gaussian centres."""
    from splatscan.register.geometry import read_object_gaussians

    result_dir = Path(result_dir)
    assets = tuple(read_inventory(result_dir))
    has_rows = (result_dir / "object_gaussians.npz").is_file()
    groups = read_object_gaussians(result_dir) if has_rows else {}
    pts = None if means is None else np.asarray(means, np.float64)
    return Base(job or result_dir.name, assets, groups, pts, result_dir)


@dataclass(frozen=True)
class CorrectedAsset:
    """An asset of the corrected inventory: the inventory record's fields and what the edits did."""

    object_id: int
    label: str
    confidence: float
    label_scores: dict[str, float]
    n_masks: int
    n_gaussians: int
    center: Vec3
    bbox_min: Vec3
    bbox_max: Vec3
    sightings: tuple[Sighting, ...] = ()
    deleted: bool = False
    edited: bool = False
    attributes: dict[str, AttrValue] = field(default_factory=dict)
    edits: tuple[str, ...] = ()
    merged_from: tuple[int, ...] = ()
    split_from: int | None = None
    added: bool = False

    @classmethod
    def of(cls, a: AssetRecord) -> CorrectedAsset:
        return cls(
            a.object_id,
            a.label,
            a.confidence,
            dict(a.label_scores),
            a.n_masks,
            a.n_gaussians,
            a.center,
            a.bbox_min,
            a.bbox_max,
            a.sightings,
        )

    def record(self) -> AssetRecord:
        """As an inventory record (what the exports write)."""
        return AssetRecord(
            self.object_id,
            self.label,
            self.confidence,
            dict(self.label_scores),
            self.n_masks,
            self.n_gaussians,
            self.center,
            self.bbox_min,
            self.bbox_max,
            self.sightings,
        )

    def touched(self, edit_id: str, **changes: Any) -> CorrectedAsset:
        edits = self.edits if edit_id in self.edits else (*self.edits, edit_id)
        return replace(self, edited=True, edits=edits, **changes)

    @property
    def mask_views(self) -> tuple[str, ...]:
        return tuple(sorted({s.view for s in self.sightings if s.source == "mask"}))

    def state(self, rows: Rows) -> AssetState:
        return AssetState(
            self.object_id,
            self.label,
            self.bbox_min,
            self.bbox_max,
            self.center,
            self.deleted,
            dict(self.attributes),
            tuple(int(r) for r in rows),
            self.mask_views,
        )

    def to_json(self) -> dict[str, Any]:
        out = asdict(self.record())
        out["score_aggregate"] = self.record().score_aggregate
        out.update(
            deleted=self.deleted,
            edited=self.edited,
            attributes=dict(self.attributes),
            edits=list(self.edits),
            merged_from=list(self.merged_from),
            split_from=self.split_from,
            added=self.added,
        )
        return out


@dataclass(frozen=True)
class Conflict:
    """An edit that did not apply to this job, and why: ``not_found`` (no asset matches what it
    was made on), ``ambiguous`` (several do), ``already`` (the inventory already says so),
    ``redirected`` (its asset was merged away), ``invalid`` (it no longer makes sense here)."""

    edit_id: str
    kind: str
    asset_ids: tuple[int, ...]
    reason: str
    detail: str

    def to_json(self) -> dict[str, Any]:
        return {
            "edit": self.edit_id,
            "kind": self.kind,
            "asset_ids": list(self.asset_ids),
            "reason": self.reason,
            "detail": self.detail,
        }


@dataclass(frozen=True)
class Corrected:
    """A job's assets with the edits applied. ``assets``: base order, then new ones; deleted
    assets are kept (``deleted``), merged-away ones are in ``redirects`` (id → the id it went
    into). ``anchors``: per applied edit, its ids → this job's ids. ``groups``: Gaussian rows."""

    job: str
    assets: tuple[CorrectedAsset, ...]
    conflicts: tuple[Conflict, ...]
    redirects: dict[int, int]
    anchors: dict[str, dict[int, int]]
    applied: tuple[str, ...]
    reverted: tuple[str, ...]
    groups: dict[int, Rows]
    n_edits: int
    max_id: int

    def visible(self) -> list[CorrectedAsset]:
        return [a for a in self.assets if not a.deleted]

    @property
    def assets_corrected(self) -> int:
        return sum(1 for a in self.assets if a.edited)

    @cached_property
    def by_id(self) -> dict[int, CorrectedAsset]:
        return {a.object_id: a for a in self.assets}

    def get(self, asset_id: int) -> CorrectedAsset:
        found = self.by_id.get(asset_id)
        if found is not None:
            return found
        if asset_id in self.redirects:
            raise AssetRedirected(asset_id, self.redirects[asset_id])
        raise AssetNotFound(asset_id, self.job)

    def rows(self, asset_id: int) -> Rows:
        return self.groups.get(asset_id, EMPTY_ROWS)

    def state(self, asset_id: int) -> AssetState:
        return self.get(asset_id).state(self.rows(asset_id))

    def summary(self) -> dict[str, Any]:
        """The ``corrections`` block of a corrected codebook.json."""
        return {
            "job": self.job,
            "n_edits": self.n_edits,
            "applied": len(self.applied),
            "reverted": len(self.reverted),
            "assets_corrected": self.assets_corrected,
            "deleted": sum(1 for a in self.assets if a.deleted),
            "redirects": {str(k): v for k, v in sorted(self.redirects.items())},
            "conflicts": [c.to_json() for c in self.conflicts],
        }
