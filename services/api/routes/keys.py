"""/v1/keys: the caller's organisation's API keys (never their secrets), and revocation,
refused by every API process at once."""

from __future__ import annotations

from datetime import datetime

from fastapi import APIRouter, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel

from services.api.deps import CurrentOrg, SessionDep
from splatscan.infra.keys import announce_revocation, list_keys, revoke_key

router = APIRouter(prefix="/keys", tags=["keys"])


class KeyPublic(BaseModel):
    key_id: str
    name: str
    created_at: datetime
    revoked_at: datetime | None


class KeysPublic(BaseModel):
    items: list[KeyPublic]


@router.get("", response_model=KeysPublic, summary="The organisation's API keys (ids and dates, no secrets)")
def get_keys(session: SessionDep, org: CurrentOrg):
    return {"items": list_keys(session, org.id)}


@router.delete("/{key_id}", response_model=KeyPublic,
               summary="Revoke a key of the organisation (this one included): refused at once by every API process")
async def delete_key(key_id: str, request: Request, session: SessionDep, org: CurrentOrg):
    row = revoke_key(session, key_id, org.id)
    if row is None:
        raise HTTPException(404, f"key {key_id} not found")
    session.commit()
    request.app.state.key_cache.forget(key_id)
    settings = request.app.state.settings
    await run_in_threadpool(announce_revocation, settings.broker_url, settings.queue_prefix, key_id)
    return row
