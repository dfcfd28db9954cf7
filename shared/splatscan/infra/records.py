"""Writing pipeline results into the database: views, the asset inventory, the register,
evaluations.
Every write replaces what the same (scan, object) or (scan, job) already had, so a
redelivered task leaves one copy."""

from __future__ import annotations

from dataclasses import asdict

from sqlalchemy import delete, select, update
from sqlalchemy.orm import Session

from splatscan.infra.db import Asset, Evaluation, Observation, Register, RoomRow, Scan, StoreyRow, View
from splatscan.inventory import AssetRecord

_REGISTER_COLUMNS = ("storey", "room", "bx", "by", "bz", "obox", "room_position", "global_id", "evidence",
                     "evidence_key")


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
    _scan(session, scan_id).inventory_job_id = job_id
    return len(assets)


def replace_register(session: Session, scan_id: str, job_id: str, register, crop_keys: dict[int, str], *,
                     register_job_id: str, token: str) -> int:
    """Job ``job_id``'s result gains ``register`` (a ``splatscan.register.model.Register``):
    its storeys and rooms replace those the job had, and its assets' placement columns are
    set (an asset the register does not name is cleared), so a redelivered register stage
    leaves one copy. ``crop_keys``: object id → the evidence crop's object key. The scan's
    ``register_token`` becomes ``token`` (what the API's caches are keyed by). Returns the
    number of assets placed."""
    for table in (RoomRow, StoreyRow, Register):
        session.execute(delete(table).where(table.job_id == job_id))
    session.flush()
    session.add(Register(scan_id=scan_id, job_id=job_id, register_job_id=register_job_id, token=token,
                         frame=_plain(asdict(register.frame))))
    session.add_all(StoreyRow(scan_id=scan_id, job_id=job_id, storey_id=st.id, index=st.index,
                              elevation=st.elevation, height=st.height) for st in register.storeys)
    session.add_all(RoomRow(scan_id=scan_id, job_id=job_id, room_id=r.id, storey=r.storey, name=r.name,
                            polygon=[list(p) for p in r.polygon], area_m2=r.area_m2, height=r.height)
                    for r in register.rooms)
    session.execute(update(Asset).where(Asset.job_id == job_id, Asset.scan_id == scan_id)
                    .values({c: None for c in _REGISTER_COLUMNS}))
    rows = {a.object_id: a for a in session.scalars(select(Asset).where(Asset.job_id == job_id,
                                                                         Asset.scan_id == scan_id))}
    placed = 0
    for a in register.assets:
        row = rows.get(a.id)
        if row is None:  # the register names an object the inventory does not have: nothing to place
            continue
        row.storey, row.room = a.storey, a.room
        row.bx, row.by, row.bz = (float(v) for v in a.center)
        row.obox = _plain(asdict(a.obox))
        row.room_position = list(a.room_position) if a.room_position is not None else None
        row.global_id = a.global_id
        row.evidence = _plain({"best_view": asdict(a.best_view) if a.best_view else None,
                               "sightings": [asdict(x) for x in a.sightings],
                               "source_frame": asdict(a.source_frame) if a.source_frame else None})
        row.evidence_key = crop_keys.get(a.id)
        placed += 1
    _scan(session, scan_id).register_token = token
    return placed


def replace_checks(session: Session, scan_id: str, job_id: str, doc: dict, *, checks_job_id: str):
    """Job ``job_id``'s result gains the checks document ``doc`` (``OUT/checks.json``),
    replacing what an earlier checks stage recorded on it."""
    from splatscan.infra.db import CheckRun

    session.execute(delete(CheckRun).where(CheckRun.job_id == job_id))
    session.flush()
    row = CheckRun(scan_id=scan_id, job_id=job_id, checks_job_id=checks_job_id,
                   summary=_plain(doc.get("summary") or {}), doc=_plain(doc))
    session.add(row)
    return row


def record_comparison(session: Session, comparison_id: str, scan_id: str, result_job_id: str, doc: dict, *,
                      token: str | None = None) -> int:
    """The comparison ``comparison_id`` gets its ``changes.json`` document, and the assets of the
    compared result (job ``result_job_id``) their change class and the baseline's asset id (an
    asset the comparison does not name is cleared), so a redelivered stage leaves one copy.
    The scan's ``register_token`` becomes ``token`` (default: a new one), as a register publish
    does: the API's held inventories and pages carry the change. Returns the number of assets
    marked."""
    from splatscan.infra.db import Comparison, new_id, utcnow

    row = session.get(Comparison, comparison_id)
    if row is None:
        raise ValueError(f"comparison {comparison_id} does not exist")
    row.doc, row.summary, row.finished_at = _plain(doc), _plain(doc.get("summary") or {}), utcnow()
    session.execute(update(Asset).where(Asset.job_id == result_job_id, Asset.scan_id == scan_id)
                    .values(change=None, baseline_asset_id=None))
    rows = {a.object_id: a for a in session.scalars(select(Asset).where(Asset.job_id == result_job_id,
                                                                         Asset.scan_id == scan_id))}
    marked = 0
    for r in doc.get("changes") or []:
        a = rows.get(r.get("new_id")) if r.get("new_id") is not None else None
        if a is None:
            continue
        a.change = r["class"]
        a.baseline_asset_id = r.get("base_id")
        marked += 1
    _scan(session, scan_id).register_token = token or new_id()
    return marked


def _scan(session: Session, scan_id: str) -> Scan:
    scan = session.get(Scan, scan_id)
    if scan is None:
        raise ValueError(f"scan {scan_id} does not exist")
    return scan


def _plain(doc):
    """Tuples to lists, numpy scalars to numbers: what a JSON column stores."""
    import json

    return json.loads(json.dumps(doc, default=float))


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
