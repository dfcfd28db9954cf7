"""API keys: ``ssk_<key id>_<secret>`` bearer tokens. Only HMAC-SHA256(pepper, token) is
stored; lookups go by that hash and are confirmed with a constant-time comparison."""

from __future__ import annotations

import hashlib
import hmac
import secrets

from sqlalchemy import select
from sqlalchemy.orm import Session, joinedload

from splatscan.infra.db import ApiKey, Organisation

PREFIX = "ssk"


def hash_key(token: str, pepper: str) -> str:
    return hmac.new(pepper.encode(), token.encode(), hashlib.sha256).hexdigest()


def get_or_create_org(session: Session, name: str) -> Organisation:
    org = session.scalar(select(Organisation).where(Organisation.name == name))
    if org is None:
        org = Organisation(name=name)
        session.add(org)
        session.flush()
    return org


def create_key(session: Session, org_name: str, pepper: str, name: str = "") -> tuple[ApiKey, str]:
    """A new key for ``org_name`` (created when missing). Returns the row and the token, which
    is shown once and never stored."""
    org = get_or_create_org(session, org_name)
    key_id = secrets.token_hex(6)
    token = f"{PREFIX}_{key_id}_{secrets.token_urlsafe(32)}"
    row = ApiKey(org_id=org.id, key_id=key_id, key_hash=hash_key(token, pepper), name=name)
    session.add(row)
    session.flush()
    return row, token


def authenticate(session: Session, token: str, pepper: str) -> ApiKey | None:
    """The live key ``token`` names, or None."""
    parts = token.split("_", 2)
    if len(parts) != 3 or parts[0] != PREFIX:
        return None
    digest = hash_key(token, pepper)
    row = session.scalar(select(ApiKey).options(joinedload(ApiKey.organisation)).where(ApiKey.key_id == parts[1]))
    if row is None or row.revoked_at is not None or not hmac.compare_digest(row.key_hash, digest):
        return None
    return row
