"""Dependencies: database session, object store, enqueuer, settings, and the caller's
organisation (from the bearer key)."""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request, status
from fastapi.concurrency import run_in_threadpool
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
# an asset's id in a path: the database's integer range, so that a larger number is a 422, never a 500
AssetId = Annotated[int, Path(ge=0, le=2**31 - 1, description="the asset's id (its codebook object id)")]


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


class KeyCache:
    """Recently verified tokens → organisation id, for ``ttl_s`` seconds (a revoked key is forgotten
    at once when the broker announces it, ``services/api/revocations.py``; else within that
    time). Keyed by the token's HMAC, never the token itself. (Also
    confirmed scan ownership, keyed "org/scan".) Used from the event loop only."""

    def __init__(self, ttl_s: float = 30.0, size: int = 4096):
        self.ttl_s, self.size, self._items = ttl_s, size, {}

    def get(self, digest: str) -> int | None:
        hit = self._items.get(digest)
        return hit[0] if hit and hit[1] > time.monotonic() else None

    def put(self, digest: str, org_id: int, tag: str | None = None) -> None:
        if len(self._items) >= self.size:
            self._items.clear()
        self._items[digest] = (org_id, time.monotonic() + self.ttl_s, tag)

    def forget(self, tag: str) -> None:
        """Drop the entries put with ``tag`` (a revoked key's id)."""
        for digest in [d for d, v in self._items.items() if v[2] == tag]:
            del self._items[digest]

    def clear(self) -> None:
        self._items.clear()


def _verify_key(sessions, token: str, pepper: str) -> int | None:
    with sessions() as session:
        key = authenticate(session, token, pepper)
        return key.org_id if key is not None else None


async def current_org(request: Request,
                      creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> OrgRef:
    """The caller's organisation. Async, so that a cached key costs no threadpool hop; only a
    cache miss goes to the database (on a worker thread)."""
    if creds is not None:
        settings: Settings = request.app.state.settings
        cache: KeyCache = request.app.state.key_cache
        digest = hash_key(creds.credentials, settings.api_key_pepper)
        org_id = cache.get(digest)
        if org_id is None:
            org_id = await run_in_threadpool(_verify_key, request.app.state.sessions, creds.credentials,
                                             settings.api_key_pepper)
            if org_id is not None:
                cache.put(digest, org_id, tag=creds.credentials.split("_")[1])
        if org_id is not None:
            return OrgRef(org_id)
    raise HTTPException(status.HTTP_401_UNAUTHORIZED, "a valid API key is required (Authorization: Bearer …)",
                        headers={"WWW-Authenticate": "Bearer"})


CurrentOrg = Annotated[OrgRef, Depends(current_org)]


def org_scan(scan_id: str, session: SessionDep, org: CurrentOrg) -> Scan:
    """The scan, when it belongs to the caller's organisation; 404 otherwise (also for other
    organisations' scans, so ids are not confirmed to outsiders)."""
    scan = session.scalar(select(Scan).where(Scan.id == scan_id, Scan.org_id == org.id))
    if scan is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"scan {scan_id} not found")
    return scan


ScanDep = Annotated[Scan, Depends(org_scan)]


def _owns_scan(sessions, scan_id: str, org_id: int) -> bool:
    with sessions() as session:
        return session.scalar(select(Scan.id).where(Scan.id == scan_id, Scan.org_id == org_id)) is not None


async def owned_scan_id(scan_id: str, request: Request, org: CurrentOrg) -> str:
    """``scan_id`` when the scan belongs to the caller's organisation, else 404 (like
    ``org_scan``, without loading the row). A scan never changes organisation, so a confirmed
    (scan, organisation) pair is remembered for the key cache's time; the hot routes then
    reach the database once per request."""
    cache: KeyCache = request.app.state.scan_cache
    ref = f"{org.id}/{scan_id}"
    if cache.get(ref) is None:
        if not await run_in_threadpool(_owns_scan, request.app.state.sessions, scan_id, org.id):
            raise HTTPException(status.HTTP_404_NOT_FOUND, f"scan {scan_id} not found")
        cache.put(ref, org.id)
    return scan_id


OwnedScanId = Annotated[str, Depends(owned_scan_id)]


def org_job(job_id: str, session: SessionDep, org: CurrentOrg) -> Job:
    job = session.scalar(select(Job).join(Scan, Scan.id == Job.scan_id)
                         .where(Job.id == job_id, Scan.org_id == org.id))
    if job is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"job {job_id} not found")
    return job


JobDep = Annotated[Job, Depends(org_job)]
