"""An inventory job's assets held in an API process, so that its asset list (filters, sort
orders, cursor pages) and asset details are answered without the database: an inventory
never changes once published (its placements and change classes only with a register
publish or a recorded comparison, which change the scan's token), so it is read once per
process and token (``load``), then every query is a few numpy operations. Orders and cursors
are those of the SQL path (``queries.py``): sort key, then object id; labels compare by code
point (the database's C collation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sqlalchemy import bindparam, select

from splatscan.infra.db import Asset, Observation

UNASSIGNED = "unassigned"  # queries.UNASSIGNED
# positions in a held row (_ROWS' columns): the row id first, then queries._DETAIL_COLUMNS' order
STOREY, ROOM, GLOBAL_ID = 17, 18, 20
REGISTER = slice(17, 26)  # queries.REGISTER_COLUMNS
CORRECTION = slice(26, 28)  # merged_into, origin (the rest of queries.DETAIL_CORRECTION_COLUMNS is in the tail)
MERGED_INTO = 26
CHANGE = 28  # then queries.LISTED_TAIL, last: change, baseline_asset_id, edited, deleted, attributes
EDITED, DELETED, ATTRIBUTES = 30, 31, 32

_A, _O = Asset.__table__, Observation.__table__
_ROWS = select(_A.c.id, _A.c.object_id, _A.c.label, _A.c.confidence, _A.c.cx, _A.c.cy, _A.c.cz, _A.c.min_x,
               _A.c.min_y, _A.c.min_z, _A.c.max_x, _A.c.max_y, _A.c.max_z, _A.c.n_gaussians, _A.c.label_scores,
               _A.c.n_masks, _A.c.thumbnail_key, _A.c.storey, _A.c.room, _A.c.obox, _A.c.global_id,
               _A.c.room_position, _A.c.bx, _A.c.by, _A.c.bz, _A.c.evidence_key, _A.c.merged_into, _A.c.origin,
               _A.c.change, _A.c.baseline_asset_id, _A.c.edited, _A.c.deleted, _A.c.attributes).where(
    _A.c.job_id == bindparam("job_id"), _A.c.scan_id == bindparam("scan_id")).order_by(_A.c.object_id)
_SIGHTS = (select(_O.c.asset_id, _O.c.view, _O.c.x, _O.c.y, _O.c.w, _O.c.h, _O.c.score, _O.c.source)
           .join(_A, _A.c.id == _O.c.asset_id)
           .where(_A.c.job_id == bindparam("job_id"), _A.c.scan_id == bindparam("scan_id")).order_by(_O.c.id))


def statements(scan_id: str, job_id: str) -> tuple[tuple, tuple]:
    params = {"scan_id": scan_id, "job_id": job_id}
    return (_ROWS, params), (_SIGHTS, params)


@dataclass
class InventoryIndex:
    job_id: str
    object_id: np.ndarray
    label: np.ndarray        # object array of str
    confidence: np.ndarray
    centre: np.ndarray       # [n, 3]
    rows: list               # the asset rows, in object id order (for bodies)
    sightings: dict          # asset row id -> [(view, x, y, w, h, score, source)]
    orders: dict             # sort ("-confidence", "label", …) -> row order
    labels: np.ndarray       # the distinct labels, in code point order
    rank: np.ndarray         # each row's label as its position in ``labels``
    storey: np.ndarray = None  # object array: each row's storey (None: none)
    room: np.ndarray = None    # object array: each row's room (None: none)
    registered: np.ndarray = None  # bool: the register placed the asset
    change: np.ndarray = None  # str: each row's change class ('': none)
    hidden: np.ndarray = None  # bool: merged into another asset (never listed)
    deleted: np.ndarray = None  # bool: deleted by an inspector (listed only with include_deleted)
    token: str | None = None   # the scan's register token when loaded (a register publish or a comparison
                               # changes it)

    @property
    def size(self) -> int:
        return len(self.object_id) + sum(len(v) for v in self.sightings.values())

    @classmethod
    def load(cls, job_id: str, rows, sights) -> InventoryIndex:
        rows = list(rows)
        oid = np.array([r[1] for r in rows], np.int64)
        label = np.array([r[2] for r in rows], dtype=object)
        conf = np.array([r[3] for r in rows], np.float64)
        centre = np.array([r[4:7] for r in rows], np.float64).reshape(-1, 3)
        by_asset: dict = {}
        for s in sights:
            by_asset.setdefault(s[0], []).append(tuple(s[1:]))
        labels = np.array(sorted(set(label.tolist())), dtype=object)
        rank = np.searchsorted(labels, label) if len(rows) else np.zeros(0, np.int64)
        # lexsort: last key first; ties broken by object id as the SQL orders do
        orders = {"id": np.arange(len(rows)), "-id": np.arange(len(rows))[::-1],
                  "confidence": np.lexsort((oid, conf)), "label": np.lexsort((oid, rank))}
        for key, values in (("confidence", conf), ("label", rank)):
            asc = orders[key]
            orders["-" + key] = asc[_descending_groups(values[asc])]
        storey = np.array([r[STOREY] for r in rows], dtype=object)
        room = np.array([r[ROOM] for r in rows], dtype=object)
        registered = np.array([r[GLOBAL_ID] is not None for r in rows], bool)
        change = np.array([r[CHANGE] or "" for r in rows], dtype=str)
        hidden = np.array([r[MERGED_INTO] is not None for r in rows], bool)
        deleted = np.array([bool(r[DELETED]) for r in rows], bool)
        return cls(job_id, oid, label, conf, centre, rows, by_asset, orders, labels, rank, storey, room, registered,
                   change, hidden=hidden, deleted=deleted)

    def page(self, *, labels, min_confidence, box, sort: str, limit: int, cursor, storey: str | None = None,
             room: str | None = None, changes=None, include_deleted: bool = False) -> tuple[list, bool, int]:
        """(the page's rows, whether there is a next page, how many match the filters): the
        SQL path's answer."""
        key, desc = sort.lstrip("-"), sort.startswith("-")
        matching = self._matching(labels, min_confidence, box) & ~self.hidden
        if not include_deleted:
            matching &= ~self.deleted
        if changes:
            matching &= np.isin(self.change, list(changes))
        for values, wanted in ((self.storey, storey), (self.room, room)):
            if wanted == UNASSIGNED:
                matching &= self.registered & np.equal(values, None)
            elif wanted is not None:
                matching &= values == wanted
        total = int(matching.sum())
        keep = matching if cursor is None else matching & self._beyond(key, desc, *cursor)
        order = self.orders[sort]
        chosen = order[keep[order]][:limit + 1]
        return [self.rows[i] for i in chosen[:limit]], len(chosen) > limit, total

    def _matching(self, labels, min_confidence, box) -> np.ndarray:
        keep = np.ones(len(self.rows), bool)
        if labels:
            wanted = set(labels)
            keep &= np.isin(self.rank, [i for i, lbl in enumerate(self.labels) if lbl in wanted])
        if min_confidence is not None:
            keep &= self.confidence >= min_confidence
        if box is not None:
            keep &= np.all((self.centre >= np.asarray(box[:3])) & (self.centre <= np.asarray(box[3:])), axis=1)
        return keep

    def _beyond(self, key: str, desc: bool, value, after: int) -> np.ndarray:
        """The rows after the cursor (value, object id) in the sort order."""
        oid = self.object_id
        if key == "id":
            return oid < after if desc else oid > after
        if key == "label":  # compare ranks: label > value ⟺ rank at or past value's right edge
            left, right = np.searchsorted(self.labels, value, "left"), np.searchsorted(self.labels, value, "right")
            gt, eq, lt = self.rank >= right, (self.rank >= left) & (self.rank < right), self.rank < left
        else:
            gt, eq, lt = self.confidence > value, self.confidence == value, self.confidence < value
        return (lt if desc else gt) | (eq & (oid > after))

    def detail(self, object_id: int):
        """(asset row, its sightings) or None."""
        i = int(np.searchsorted(self.object_id, object_id))
        if i >= len(self.object_id) or self.object_id[i] != object_id:
            return None
        row = self.rows[i]
        return row, self.sightings.get(row[0], [])


def _descending_groups(values) -> np.ndarray:
    """Positions that reverse an ascending (value, id) order into descending value, ids still
    ascending within each run of equal values (computed once, at load)."""
    n = len(values)
    out, end = [], n
    while end > 0:
        start = end - 1
        while start > 0 and values[start - 1] == values[end - 1]:
            start -= 1
        out.extend(range(start, end))
        end = start
    return np.array(out, np.int64)
