"""The SQL of the asset routes, as keyword-only functions (one home for the statements, the
routes only shape responses). The hot paths are Core statements on the column tuples below,
built once per query shape; rows come back as tuples in those columns' order."""

from __future__ import annotations

import functools

from fastapi import HTTPException
from sqlalchemy import and_, bindparam, func, or_, select
from sqlalchemy.orm import selectinload

from splatscan import inventory
from splatscan.infra.db import Asset, Job, Observation, Scan
from splatscan.infra.records import asset_record

_A = Asset.__table__
_O = Observation.__table__
_S = Scan.__table__


def _of_job(explicit: bool):
    """The inventory an asset statement reads: job ``:job_id`` of scan ``:scan_id``, or (by
    default) the scan's current inventory job, resolved in the same statement."""
    job = (bindparam("job_id") if explicit else
           select(_S.c.inventory_job_id).where(_S.c.id == bindparam("scan_id")).scalar_subquery())
    return and_(_A.c.job_id == job, _A.c.scan_id == bindparam("scan_id"))


def job_params(scan_id: str, job_id: str | None) -> dict:
    return {"scan_id": scan_id, **({"job_id": job_id} if job_id else {})}
# Core columns (not ORM attributes): the hot path runs plain statements on a connection
_LIST_COLUMNS = (_A.c.object_id, _A.c.label, _A.c.confidence, _A.c.cx, _A.c.cy, _A.c.cz, _A.c.min_x,
                 _A.c.min_y, _A.c.min_z, _A.c.max_x, _A.c.max_y, _A.c.max_z, _A.c.n_gaussians)
_SORT_KEYS = {"confidence": _A.c.confidence, "id": _A.c.object_id, "label": _A.c.label}
# the latest comparison's columns, then the inspectors' corrections, at the end of a listed row (SQL and
# held alike)
CHANGE_COLUMNS = (_A.c.change, _A.c.baseline_asset_id)
CORRECTION_COLUMNS = (_A.c.edited, _A.c.deleted, _A.c.attributes)
LISTED_TAIL = (*CHANGE_COLUMNS, *CORRECTION_COLUMNS)


def visible(include_deleted: bool = False):
    """The WHERE clause of the corrected inventory's assets: never one merged into another (it
    answers 410), a deleted one only with ``include_deleted``."""
    if include_deleted:
        return _A.c.merged_into.is_(None)
    return and_(_A.c.merged_into.is_(None), _A.c.deleted.is_(False))


def asset_public(row) -> dict:
    """A row starting with _LIST_COLUMNS as AssetPublic's dict. (Rows are unpacked as tuples,
    in _LIST_COLUMNS' order just above: attribute access on a Row costs more than the rest of
    building the page.)"""
    oid, label, conf, cx, cy, cz, x0, y0, z0, x1, y1, z1, n_gaussians = row[:len(_LIST_COLUMNS)]
    return {"id": oid, "label": label, "confidence": conf, "center": (cx, cy, cz),
            "box": {"min": (x0, y0, z0), "max": (x1, y1, z1)}, "n_gaussians": n_gaussians}


def asset_listed(row) -> dict:
    """A row starting with _LIST_COLUMNS and ending with LISTED_TAIL as AssetListed's dict."""
    change, baseline_asset_id, edited, deleted, attributes = row[-len(LISTED_TAIL):]
    return {**asset_public(row), "change": change, "baseline_asset_id": baseline_asset_id, "edited": bool(edited),
            "deleted": bool(deleted), "attributes": attributes or {}}


UNASSIGNED = "unassigned"  # ?room= / ?storey= of the assets the register placed in none


def place_filter(column, value_param: str, unassigned: bool):
    """The WHERE clause of ?storey= / ?room=: the named one, or (``unassigned``) the assets the
    register placed but in none (a result without a register has no unassigned assets)."""
    if unassigned:
        return and_(column.is_(None), _A.c.global_id.is_not(None))
    return column == bindparam(value_param)


@functools.lru_cache(maxsize=256)
def _inventory_statement(n_labels: int, min_confidence: bool, box: bool, sort: str, cursor: bool, job: bool,
                         storey: str | None = None, room: str | None = None, n_changes: int = 0,
                         include_deleted: bool = False):
    """The keyset-paginated statement of one query shape, built once (values are bound
    parameters: scan_id, job_id, labels, min_confidence, box_*, storey, room, changes,
    cursor_value, cursor_id, limit). It is served by the indexes ix_assets_job_*.
    ``storey``/``room``: None (no filter), "named" or "unassigned"."""
    key = sort.lstrip("-")
    col, desc = _SORT_KEYS[key], sort.startswith("-")
    q = select(*_LIST_COLUMNS, *LISTED_TAIL).where(_of_job(job), visible(include_deleted))
    if storey:
        q = q.where(place_filter(_A.c.storey, "storey", storey == UNASSIGNED))
    if room:
        q = q.where(place_filter(_A.c.room, "room", room == UNASSIGNED))
    if n_labels:
        q = q.where(_A.c.label.in_(bindparam("labels", expanding=True)))
    if n_changes:
        q = q.where(_A.c.change.in_(bindparam("changes", expanding=True)))
    if min_confidence:
        q = q.where(_A.c.confidence >= bindparam("min_confidence"))
    if box:
        q = q.where(*(c.between(bindparam(f"box_lo{i}"), bindparam(f"box_hi{i}"))
                      for i, c in enumerate((_A.c.cx, _A.c.cy, _A.c.cz))))
    if cursor:
        value, oid = bindparam("cursor_value", type_=col.type), bindparam("cursor_id")
        if key == "id":
            q = q.where(_A.c.object_id < oid if desc else _A.c.object_id > oid)
        else:
            beyond = col < value if desc else col > value
            # the first bound is implied by the second; it lets the index range-scan from the cursor
            q = q.where(col <= value if desc else col >= value,
                        or_(beyond, and_(col == value, _A.c.object_id > oid)))
    order = [col.desc() if desc else col.asc()]
    if key != "id":
        order.append(_A.c.object_id.asc())
    return q.order_by(*order).limit(bindparam("limit"))


def check_cursor(sort: str, cursor) -> None:
    """422 for a cursor whose value does not fit the sort order (a forged or mixed-up one)."""
    value = cursor[0]
    kind = {"confidence": (int, float), "label": (str,), "id": (int,)}[sort.lstrip("-")]
    if not isinstance(value, kind) or isinstance(value, bool):
        raise HTTPException(422, "cursor: not a cursor this API returned for this sort order")


def _place_kind(value: str | None) -> str | None:
    return None if value is None else UNASSIGNED if value == UNASSIGNED else "named"


def inventory_page(*, scan_id: str, job_id: str | None = None, labels, min_confidence, box, sort: str, limit: int,
                   cursor, storey: str | None = None, room: str | None = None, changes=None,
                   include_deleted: bool = False):
    """(statement, parameters) of one inventory page (``limit + 1`` rows: one tells whether
    there is a next page) of job ``job_id`` (default: the scan's current inventory)."""
    params = {**job_params(scan_id, job_id), "limit": limit + 1}
    if labels:
        params["labels"] = list(labels)
    if changes:
        params["changes"] = list(changes)
    if min_confidence is not None:
        params["min_confidence"] = min_confidence
    if box is not None:
        params.update({f"box_lo{i}": box[i] for i in range(3)} | {f"box_hi{i}": box[i + 3] for i in range(3)})
    if cursor is not None:
        check_cursor(sort, cursor)
        value, params["cursor_id"] = cursor
        params["cursor_value"] = value
    if storey is not None and storey != UNASSIGNED:
        params["storey"] = storey
    if room is not None and room != UNASSIGNED:
        params["room"] = room
    stmt = _inventory_statement(len(labels or ()), min_confidence is not None, box is not None, sort,
                                cursor is not None, job_id is not None, _place_kind(storey), _place_kind(room),
                                len(changes or ()), include_deleted)
    return stmt, params


# the register's columns of an asset, in this order at the end of a detail row (SQL and held alike)
REGISTER_COLUMNS = (_A.c.storey, _A.c.room, _A.c.obox, _A.c.global_id, _A.c.room_position, _A.c.bx, _A.c.by,
                    _A.c.bz, _A.c.evidence_key)
# the corrected state of an asset in its detail (merged_into: answered 410)
DETAIL_CORRECTION_COLUMNS = (_A.c.edited, _A.c.deleted, _A.c.attributes, _A.c.merged_into, _A.c.origin)
_DETAIL_COLUMNS = (*_LIST_COLUMNS, _A.c.id, _A.c.label_scores, _A.c.n_masks, _A.c.job_id, _A.c.thumbnail_key,
                   *DETAIL_CORRECTION_COLUMNS, *REGISTER_COLUMNS)
_DETAIL = {job: select(*_DETAIL_COLUMNS).where(_of_job(job), _A.c.object_id == bindparam("object_id"))
           for job in (False, True)}
# the asset's sightings, found by the same parameters (both statements go out together)
_SIGHTINGS = {job: (select(_O.c.view, _O.c.x, _O.c.y, _O.c.w, _O.c.h, _O.c.score, _O.c.source)
                    .join(_A, _A.c.id == _O.c.asset_id)
                    .where(_of_job(job), _A.c.object_id == bindparam("object_id"))
                    .order_by(_O.c.id)) for job in (False, True)}


def asset_detail(*, scan_id: str, object_id: int, job_id: str | None = None) -> tuple[tuple, tuple]:
    """The (statement, parameters) pairs of one asset's row (_DETAIL_COLUMNS) and its sightings:
    the one way an asset is read, by the async reads and by a session alike."""
    params = {**job_params(scan_id, job_id), "object_id": object_id}
    job = job_id is not None
    return (_DETAIL[job], params), (_SIGHTINGS[job], params)


def asset_thumbnail_key(session, *, scan_id: str, object_id: int, job_id: str | None = None) -> str | None:
    """The asset's thumbnail object key ('' when it has none); 404 when there is no such asset."""
    (stmt, params), _ = asset_detail(scan_id=scan_id, object_id=object_id, job_id=job_id)
    row = session.execute(stmt, params).first()
    if row is None:
        raise HTTPException(404, f"asset {object_id} not found in scan {scan_id}")
    return row.thumbnail_key or ""


def label_counts(session, *, scan_id: str, job_id: str) -> list[tuple[str, int]]:
    """(label, number of assets) of job ``job_id``'s inventory, by label."""
    return session.execute(select(Asset.label, func.count()).where(Asset.job_id == job_id, Asset.scan_id == scan_id,
                                                                   visible())
                           .group_by(Asset.label).order_by(Asset.label)).all()


def all_records(session, *, scan_id: str, job_id: str) -> list[inventory.AssetRecord]:
    """Every asset of job ``job_id``'s corrected inventory (no deleted or merged-away one) with its
    sightings, as inventory records."""
    rows = session.scalars(select(Asset).options(selectinload(Asset.observations))
                           .where(Asset.job_id == job_id, Asset.scan_id == scan_id, visible())
                           .order_by(Asset.object_id)).all()
    return [asset_record(r) for r in rows]


def corrected_count(session, *, scan_id: str, job_id: str) -> int:
    """How many assets of job ``job_id``'s corrected inventory an inspector's edit changed (the
    deleted ones included, the merged-away ones counted in the asset they went into)."""
    return int(session.scalar(select(func.count()).select_from(Asset).where(
        Asset.job_id == job_id, Asset.scan_id == scan_id, Asset.edited.is_(True), Asset.merged_into.is_(None))) or 0)


def correction_fields(session, *, scan_id: str, job_id: str) -> dict[int, dict]:
    """object id -> {"edited", "attributes"} of job ``job_id``'s corrected inventory."""
    rows = session.execute(select(Asset.object_id, Asset.edited, Asset.attributes).where(
        Asset.job_id == job_id, Asset.scan_id == scan_id, visible()))
    return {oid: {"edited": bool(edited), "attributes": attributes or {}} for oid, edited, attributes in rows}


def inventory_jobs(session, *, scan_id: str) -> list[tuple[str, object]]:
    """(job id, finished_at) of every job of the scan that has an inventory, newest first."""
    return session.execute(select(Job.id, Job.finished_at).where(
        Job.scan_id == scan_id, Job.id.in_(select(Asset.job_id).where(Asset.scan_id == scan_id).distinct()))
        .order_by(Job.created_at.desc())).all()


def has_inventory(session, *, scan_id: str, job_id: str) -> bool:
    """Whether job ``job_id`` of the scan published an inventory (its codebook stage succeeded)."""
    from splatscan.infra.db import StageRun

    if session.scalar(select(Asset.id).where(Asset.job_id == job_id, Asset.scan_id == scan_id).limit(1)):
        return True
    return session.scalar(select(StageRun.id).join(Job, Job.id == StageRun.job_id).where(  # an empty inventory
        Job.id == job_id, Job.scan_id == scan_id, StageRun.stage == "codebook",
        StageRun.status == "succeeded")) is not None


_CURRENT = select(_S.c.inventory_job_id, _S.c.register_token).where(_S.c.id == bindparam("scan_id"))


def current_inventory_job(*, scan_id: str) -> tuple:
    """(statement, parameters) of the scan's current inventory job id and its register token
    (changed by every register publish on the scan)."""
    return _CURRENT, {"scan_id": scan_id}


# -- the register (rooms, storeys, evidence) ------------------------------------------------------

def register_row(session, *, scan_id: str, job_id: str):
    from splatscan.infra.db import Register

    return session.scalar(select(Register).where(Register.job_id == job_id, Register.scan_id == scan_id))


def storeys(session, *, scan_id: str, job_id: str) -> list:
    from splatscan.infra.db import StoreyRow

    return session.scalars(select(StoreyRow).where(StoreyRow.job_id == job_id, StoreyRow.scan_id == scan_id)
                           .order_by(StoreyRow.index)).all()


def rooms_page(session, *, scan_id: str, job_id: str, storey: str | None, after: str | None, limit: int):
    """(rooms with their asset counts, ordered by room id, ``limit + 1`` of them; how many
    rooms match)."""
    from splatscan.infra.db import RoomRow

    counts = (select(Asset.room, func.count().label("n")).where(Asset.job_id == job_id, Asset.scan_id == scan_id,
                                                               Asset.room.is_not(None), visible())
              .group_by(Asset.room).subquery())
    where = [RoomRow.job_id == job_id, RoomRow.scan_id == scan_id]
    if storey is not None:
        where.append(RoomRow.storey == storey)
    total = session.scalar(select(func.count()).select_from(RoomRow).where(*where))
    q = (select(RoomRow, func.coalesce(counts.c.n, 0)).outerjoin(counts, counts.c.room == RoomRow.room_id)
         .where(*where))
    if after is not None:
        q = q.where(RoomRow.room_id > after)
    return session.execute(q.order_by(RoomRow.room_id).limit(limit + 1)).all(), total


def room(session, *, scan_id: str, job_id: str, room_id: str):
    from splatscan.infra.db import RoomRow

    return session.scalar(select(RoomRow).where(RoomRow.job_id == job_id, RoomRow.scan_id == scan_id,
                                                RoomRow.room_id == room_id))


def room_assets(session, *, scan_id: str, job_id: str, room_id: str) -> list:
    """The assets of a room (of the corrected inventory), rows of _LIST_COLUMNS + REGISTER_COLUMNS +
    LISTED_TAIL (the latest comparison's and the corrections, last, as in a listed row), by object id."""
    return session.execute(select(*_LIST_COLUMNS, *REGISTER_COLUMNS, *LISTED_TAIL).where(
        _A.c.job_id == job_id, _A.c.scan_id == scan_id, _A.c.room == room_id, visible())
        .order_by(_A.c.object_id)).all()


def asset_evidence(session, *, scan_id: str, job_id: str, object_id: int):
    """(global_id, evidence JSON, evidence crop key) of one asset, or None when there is no
    such asset."""
    return session.execute(select(Asset.global_id, Asset.evidence, Asset.evidence_key).where(
        Asset.job_id == job_id, Asset.scan_id == scan_id, Asset.object_id == object_id)).first()
