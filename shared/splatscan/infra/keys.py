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


def find_org(session: Session, name: str) -> Organisation | None:
    return session.scalar(select(Organisation).where(Organisation.name == name))


def list_keys(session: Session, org_id: int) -> list[ApiKey]:
    """The organisation's keys, newest first (ids, names and dates; never a secret)."""
    return list(session.scalars(select(ApiKey).where(ApiKey.org_id == org_id).order_by(ApiKey.created_at.desc(),
                                                                                    ApiKey.id.desc())))


def revoke_key(session: Session, key_id: str, org_id: int | None = None) -> ApiKey | None:
    """Mark the key revoked (idempotent); None when there is no such key (in ``org_id``)."""
    from splatscan.infra.db import utcnow

    q = select(ApiKey).where(ApiKey.key_id == key_id)
    if org_id is not None:
        q = q.where(ApiKey.org_id == org_id)
    row = session.scalar(q)
    if row is not None and row.revoked_at is None:
        row.revoked_at = utcnow()
    return row


def revocation_channel(queue_prefix: str) -> str:
    """The broker channel every API process listens on to forget a revoked key at once."""
    return f"{queue_prefix}:revoked-keys"


def inventory_channel(queue_prefix: str) -> str:
    """The broker channel that tells API processes a scan's inventory changed (a codebook,
    register or comparison job published, the scan was deleted): they drop what they cached of it."""
    return f"{queue_prefix}:inventory-changed"


def _publish(broker_url: str, channel: str, message: str) -> bool:
    import redis

    try:
        redis.Redis.from_url(broker_url, socket_timeout=5).publish(channel, message)
        return True
    except redis.RedisError:
        return False


def announce_inventory_change(broker_url: str, queue_prefix: str, scan_id: str) -> bool:
    return _publish(broker_url, inventory_channel(queue_prefix), scan_id)


def announce_revocation(broker_url: str, queue_prefix: str, key_id: str) -> bool:
    """Tell every API process (``services/api/revocations.py``) to drop ``key_id`` from its
    cache. False when the broker cannot be reached: the processes then stop accepting the key
    when their cache entry expires (``api_key_cache_s``)."""
    return _publish(broker_url, revocation_channel(queue_prefix), key_id)
