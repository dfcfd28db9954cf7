"""Keyset pages of the newest-first lists (scans, a scan's jobs): ``limit`` rows ordered by
(created_at, id) descending, a ``cursor`` naming the last row seen (the asset list's cursor
style: url-safe base64 of a JSON pair), the next page's URL in the body and in a
``Link: <…>; rel="next"`` header."""

from __future__ import annotations

import base64
import json
from datetime import datetime

from fastapi import Request, Response
from sqlalchemy import and_, or_

from services.api.problems import ProblemError, field_error

_BAD_CURSOR = "not a cursor this API returned"


def encode_cursor(created_at: datetime, row_id: str) -> str:
    return base64.urlsafe_b64encode(json.dumps([created_at.isoformat(), row_id]).encode()).decode().rstrip("=")


def decode_cursor(cursor: str) -> tuple[datetime, str]:
    try:
        stamp, row_id = json.loads(base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)))
        if not isinstance(stamp, str) or not isinstance(row_id, str):
            raise ValueError(cursor)
        return datetime.fromisoformat(stamp), row_id
    except Exception:
        raise ProblemError(422, f"cursor: {_BAD_CURSOR}", [field_error("query", "cursor", _BAD_CURSOR)]) from None


def after_cursor(created_col, id_col, cursor: str | None):
    """The WHERE clause of the rows after ``cursor`` (newest first), or None on the first page."""
    if not cursor:
        return None
    stamp, row_id = decode_cursor(cursor)
    return or_(created_col < stamp, and_(created_col == stamp, id_col < row_id))


def page(rows: list, limit: int, total: int, request: Request, response: Response) -> dict:
    """The page body of ``rows`` (fetched with ``limit + 1``: one more tells there is a next
    page); sets the Link header when there is one."""
    more = len(rows) > limit
    rows = rows[:limit]
    next_cursor = encode_cursor(rows[-1].created_at, rows[-1].id) if more else None
    next_url = str(request.url.include_query_params(cursor=next_cursor)) if next_cursor else None
    if next_url:
        response.headers["Link"] = f'<{next_url}>; rel="next"'
    return {"items": rows, "next_cursor": next_cursor, "next": next_url, "total": total}
