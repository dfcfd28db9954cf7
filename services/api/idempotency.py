"""``Idempotency-Key`` on the creating POSTs (``POST /v1/scans``, ``POST …/jobs``): the same
key with the same body gets the first response again (a client retrying after a timeout
creates nothing twice); the same key with another body is a 422; a retry while the first
request still runs is a 409. Keys are per organisation and route, kept in
``idempotency_keys``."""

from __future__ import annotations

import hashlib
import json
from typing import Annotated

from fastapi import Header, HTTPException
from fastapi.encoders import jsonable_encoder
from fastapi.responses import JSONResponse
from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError

from splatscan.infra.db import IdempotencyKey

KeyHeader = Annotated[str | None, Header(alias="Idempotency-Key", min_length=1, max_length=255,
                                         description="a unique string per intended request: a retry with the "
                                                     "same key and body gets the first response again")]


def _digest(body) -> str:
    return hashlib.sha256(json.dumps(jsonable_encoder(body), sort_keys=True).encode()).hexdigest()


class Idempotent:
    """``respond(status, produce)``: the stored response of an earlier request with the key,
    or ``produce()``'s, remembered (a failure frees the key so that a retry may run)."""

    def __init__(self, sessions, org_id: int, route: str, key: str | None, body):
        self.sessions, self.org_id, self.route, self.key = sessions, org_id, route, key
        self.digest = _digest(body)

    def respond(self, status_code: int, produce):
        replayed = self.replay()
        if replayed is not None:
            return replayed
        try:
            out = produce()
        except BaseException:
            self.forget()
            raise
        self.remember(status_code, out)
        return out

    def replay(self) -> JSONResponse | None:
        if self.key is None:
            return None
        with self.sessions() as s:
            row = s.scalar(select(IdempotencyKey).where(IdempotencyKey.org_id == self.org_id,
                                                        IdempotencyKey.route == self.route,
                                                        IdempotencyKey.key == self.key))
            if row is None:
                s.add(IdempotencyKey(org_id=self.org_id, route=self.route, key=self.key, request_sha256=self.digest))
                try:
                    s.commit()
                    return None
                except IntegrityError:  # claimed by a concurrent request a moment ago
                    s.rollback()
                    row = s.scalar(select(IdempotencyKey).where(IdempotencyKey.org_id == self.org_id,
                                                                IdempotencyKey.route == self.route,
                                                                IdempotencyKey.key == self.key))
            if row.request_sha256 != self.digest:
                raise HTTPException(422, f"Idempotency-Key {self.key!r} was used with another request body on "
                                         f"this route: use a new key for a new request")
            if row.status_code is None:
                raise HTTPException(409, f"a request with Idempotency-Key {self.key!r} is still being processed")
            return JSONResponse(json.loads(row.response_body), status_code=row.status_code,
                                headers={"Idempotent-Replayed": "true"})

    def remember(self, status_code: int, body) -> None:
        if self.key is None:
            return
        with self.sessions.begin() as s:
            row = s.scalar(select(IdempotencyKey).where(IdempotencyKey.org_id == self.org_id,
                                                        IdempotencyKey.route == self.route,
                                                        IdempotencyKey.key == self.key))
            row.status_code, row.response_body = status_code, json.dumps(jsonable_encoder(body))

    def forget(self) -> None:
        if self.key is None:
            return
        with self.sessions.begin() as s:
            s.execute(delete(IdempotencyKey).where(IdempotencyKey.org_id == self.org_id,
                                                   IdempotencyKey.route == self.route, IdempotencyKey.key == self.key,
                                                   IdempotencyKey.status_code.is_(None)))
