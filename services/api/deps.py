"""Dependencies: database session, object store, enqueuer, settings, and the caller's
organisation (from the bearer key)."""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import select
from sqlalchemy.orm import Session

from splatscan.infra.db import Job, Scan
from splatscan.infra.keys import authenticate, hash_key
from splatscan.infra.queue import Enqueuer
from splatscan.infra.settings import Settings
from splatscan.infra.storage import Storage

_bearer = HTTPBearer(auto_error=False, description="an API key from `splatscan keys create --org NAME`")


def get_session(request: Request) -> Generator[Session]:
    with request.app.state.sessions() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session)]


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_storage(request: Request) -> Storage:
    return request.app.state.storage


def get_enqueuer(request: Request) -> Enqueuer:
    return request.app.state.enqueuer


SettingsDep = Annotated[Settings, Depends(get_settings)]
StorageDep = Annotated[Storage, Depends(get_storage)]
EnqueuerDep = Annotated[Enqueuer, Depends(get_enqueuer)]


@dataclass(frozen=True)
class OrgRef:
    """The caller's organisation (its id is all the routes filter by)."""
    id: int


class _KeyCache:
    """Recently verified tokens → organisation id, for ``ttl_s`` seconds (a revoked key stops
    working within that time). Keyed by the token's HMAC, never the token itself."""

    def __init__(self, ttl_s: float = 30.0, size: int = 4096):
        self.ttl_s, self.size, self._items = ttl_s, size, {}

    def get(self, digest: str) -> int | None:
        hit = self._items.get(digest)
        return hit[0] if hit and hit[1] > time.monotonic() else None

    def put(self, digest: str, org_id: int) -> None:
        if len(self._items) >= self.size:
            self._items.clear()
        self._items[digest] = (org_id, time.monotonic() + self.ttl_s)


def current_org(request: Request, session: SessionDep, settings: SettingsDep,
                creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> OrgRef:
    cache: _KeyCache = request.app.state.key_cache
    digest = hash_key(creds.credentials, settings.api_key_pepper) if creds else None
    org_id = cache.get(digest) if digest else None
    if org_id is None:
        key = authenticate(session, creds.credentials, settings.api_key_pepper) if creds else None
        if key is None:
            raise HTTPException(status.HTTP_401_UNAUTHORIZED,
                                "a valid API key is required (Authorization: Bearer …)",
                                headers={"WWW-Authenticate": "Bearer"})
        org_id = key.org_id
        cache.put(digest, org_id)
    return OrgRef(org_id)


CurrentOrg = Annotated[OrgRef, Depends(current_org)]


def org_scan(scan_id: str, session: SessionDep, org: CurrentOrg) -> Scan:
    """The scan, when it belongs to the caller's organisation; 404 otherwise (also for other
    organisations' scans, so ids are not confirmed to outsiders)."""
    scan = session.scalar(select(Scan).where(Scan.id == scan_id, Scan.org_id == org.id))
    if scan is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"scan {scan_id} not found")
    return scan


ScanDep = Annotated[Scan, Depends(org_scan)]


def org_job(job_id: str, session: SessionDep, org: CurrentOrg) -> Job:
    job = session.scalar(select(Job).join(Scan, Scan.id == Job.scan_id)
                         .where(Job.id == job_id, Scan.org_id == org.id))
    if job is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"job {job_id} not found")
    return job


JobDep = Annotated[Job, Depends(org_job)]
