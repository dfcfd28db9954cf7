"""Writing pipeline results into the database: views, the asset inventory, evaluations.
Every write replaces what the same (scan, object) or (scan, job) already had, so a
redelivered task leaves one copy."""

from __future__ import annotations

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from splatscan.infra.db import Asset, Evaluation, Observation, Scan, View
from splatscan.inventory import AssetRecord


def replace_views(session: Session, scan_id: str, views: list[tuple[str, int, int, str | None]]) -> None:
    """``views``: (name, width, height, image object key)."""
    session.execute(delete(View).where(View.scan_id == scan_id))
    session.add_all(View(scan_id=scan_id, name=n, width=w, height=h, image_key=k) for n, w, h, k in views)


def replace_inventory(session: Session, scan_id: str, job_id: str, assets: list[AssetRecord],
                      thumbnail_keys: dict[int, str]) -> int:
    """Job ``job_id``'s inventory becomes ``assets`` (a redelivered task replaces its own job's
    rows; other jobs' inventories stay: history) and the scan's current inventory."""
    session.execute(delete(Asset).where(Asset.job_id == job_id))
    session.flush()
    for a in assets:
        row = Asset(scan_id=scan_id, job_id=job_id, object_id=a.object_id, label=a.label,
                    confidence=a.confidence, label_scores=a.label_scores, n_masks=a.n_masks,
                    n_gaussians=a.n_gaussians, cx=a.center[0], cy=a.center[1], cz=a.center[2],
                    min_x=a.bbox_min[0], min_y=a.bbox_min[1], min_z=a.bbox_min[2],
                    max_x=a.bbox_max[0], max_y=a.bbox_max[1], max_z=a.bbox_max[2],
                    thumbnail_key=thumbnail_keys.get(a.object_id))
        row.observations = [Observation(view=s.view, x=s.bbox[0], y=s.bbox[1], w=s.bbox[2], h=s.bbox[3],
                                        score=s.score, source=s.source) for s in a.sightings]
        session.add(row)
    scan = session.get(Scan, scan_id)
    scan.inventory_job_id = job_id
    return len(assets)


def record_evaluation(session: Session, scan_id: str, job_id: str, metrics: dict) -> Evaluation:
    row = session.scalar(select(Evaluation).where(Evaluation.scan_id == scan_id, Evaluation.job_id == job_id))
    if row is None:
        row = Evaluation(scan_id=scan_id, job_id=job_id, metrics=metrics)
        session.add(row)
    else:
        row.metrics = metrics
    return row


def asset_record(row: Asset) -> AssetRecord:
    """A database row back as the library's record (for exports)."""
    from splatscan.inventory import Sighting

    return AssetRecord(row.object_id, row.label, row.confidence, dict(row.label_scores or {}), row.n_masks,
                       row.n_gaussians, (row.cx, row.cy, row.cz), (row.min_x, row.min_y, row.min_z),
                       (row.max_x, row.max_y, row.max_z),
                       tuple(Sighting(o.view, (o.x, o.y, o.w, o.h), o.score, o.source) for o in row.observations))
