"""Webhooks (docs/events.md): organisations subscribe a URL to event types; the state machine
writes one outbox row per matching webhook with each event (``splatscan.infra.events``), and
the sender here POSTs them, signed, with retries.

- ``check_url``: https only (http only to loopback where ``allow_loopback``), and no URL whose
  host resolves to a private, loopback, link-local or otherwise non-public address (SSRF).
  The sender checks again when it connects and connects to the address it checked (no DNS
  rebinding between check and use), and never follows redirects.
- ``sign`` / ``verify``: ``SplatScan-Signature: t=<unix time>,v1=<hex HMAC-SHA256 of
  "<t>.<body>" with the webhook's secret>`` (Stripe's scheme).
- ``deliver_due``: one pass of the sender. Due deliveries are claimed in a short transaction
  (``FOR UPDATE SKIP LOCKED``, then pushed back by a lease), sent outside any transaction,
  and each attempt is recorded. Several senders may run; one that dies mid-send leaves its
  claims to come due again after the lease (deliveries are at least once: receivers dedupe
  on the payload's ``id``).
- ``run_forever`` / ``start_thread``: the sender loop (``splatscan webhooks``; also a thread of
  ``splatscan watchdog`` and ``splatscan serve``)."""

from __future__ import annotations

import hashlib
import hmac
import http.client
import ipaddress
import logging
import secrets
import socket
import ssl
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import timedelta
from urllib.parse import urlsplit

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from splatscan.errors import InputError
from splatscan.infra.db import Webhook, WebhookAttempt, WebhookDelivery, utcnow
from splatscan.infra.events import WEBHOOK_EVENT_TYPES

log = logging.getLogger(__name__)

SIGNATURE_HEADER = "SplatScan-Signature"
MAX_WEBHOOKS_PER_ORG = 20
USER_AGENT = "SplatScan-Webhooks/1"


class UnsafeUrl(InputError):
    """A webhook URL this server will not call."""


@dataclass(frozen=True)
class WebhookConfig:
    retry_delays_s: tuple[float, ...] = (10.0, 30.0, 120.0, 600.0, 3600.0)  # then it is given up
    timeout_s: float = 10.0
    allow_loopback: bool = False
    poll_s: float = 1.0
    batch: int = 50
    concurrency: int = 4

    @property
    def lease_s(self) -> float:
        """A claimed delivery not recorded within this long is due again (its sender died)."""
        return 3 * self.timeout_s + 30.0

    @classmethod
    def from_settings(cls, settings) -> WebhookConfig:
        return cls(retry_delays_s=tuple(settings.webhook_retry_delays_s), timeout_s=settings.webhook_timeout_s,
                   allow_loopback=allow_loopback(settings), poll_s=settings.webhook_poll_s)


def allow_loopback(settings) -> bool:
    """The loopback exception is for tests and development; production never calls itself."""
    return bool(settings.webhook_allow_loopback) and settings.environment != "production"


# -- which URLs ------------------------------------------------------------------------------

# IPv6 forms that carry an IPv4 address in their last 32 bits: a packet to one reaches that
# IPv4 address (NAT64, SIIT) or was meant to (IPv4-compatible, ::/96 but :: and ::1)
_NAT64 = ipaddress.ip_network("64:ff9b::/96")
_NAT64_LOCAL = ipaddress.ip_network("64:ff9b:1::/48")  # RFC 8215: a site's own translator
_SIIT = ipaddress.ip_network("::ffff:0:0:0/96")
_IPV4_COMPATIBLE = ipaddress.ip_network("::/96")


def _ipv4_inside(ip: ipaddress.IPv6Address) -> ipaddress.IPv4Address | None:
    """The IPv4 address an IPv6 address embeds (mapped, 6to4, Teredo's client, NAT64, SIIT,
    IPv4-compatible), or None."""
    if ip.ipv4_mapped is not None:
        return ip.ipv4_mapped
    if ip.sixtofour is not None:
        return ip.sixtofour
    if ip.teredo is not None:
        return ip.teredo[1]
    if ip in _NAT64 or ip in _SIIT or (ip in _IPV4_COMPATIBLE and int(ip) > 1):
        return ipaddress.IPv4Address(int(ip) & 0xFFFFFFFF)
    return None


def _allowed_ip(address: str, loopback_ok: bool) -> bool:
    ip = ipaddress.ip_address(address.split("%", 1)[0])
    if ip.version == 6:
        if ip in _NAT64_LOCAL:
            return False
        ip = _ipv4_inside(ip) or ip
    if ip.is_loopback:
        return loopback_ok
    return ip.is_global and not ip.is_multicast


def _resolve(host: str, port: int) -> list[str]:
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError, ValueError) as exc:
        raise UnsafeUrl(f"the webhook host {host!r} does not resolve: {exc}") from None
    return list(dict.fromkeys(str(info[4][0]) for info in infos))  # the address: a str for IPv4 and IPv6


def checked_addresses(host: str, port: int, *, scheme: str, loopback_ok: bool) -> list[str]:
    """The host's addresses, when every one may be called; else UnsafeUrl."""
    addresses = _resolve(host, port)
    if not addresses:
        raise UnsafeUrl(f"the webhook host {host!r} has no address")
    for a in addresses:
        if not _allowed_ip(a, loopback_ok):
            raise UnsafeUrl(f"the webhook host {host!r} resolves to {a}, a private, loopback, link-local or "
                            "reserved address: webhooks go to public addresses only")
    if scheme == "http" and not all(ipaddress.ip_address(a.split("%", 1)[0]).is_loopback for a in addresses):
        raise UnsafeUrl("webhook URLs must be https:// (http:// only to localhost where the server allows it)")
    return addresses


def _split(url: str) -> tuple[str, str, int]:
    try:
        parts = urlsplit(url)
        port = parts.port
        host = parts.hostname
    except ValueError as exc:
        raise UnsafeUrl(f"not a URL: {exc}") from None
    scheme = parts.scheme.lower()
    if scheme not in ("https", "http"):
        raise UnsafeUrl("webhook URLs must be https://")
    if not host:
        raise UnsafeUrl("the webhook URL has no host")
    if parts.username is not None or parts.password is not None:
        raise UnsafeUrl("the webhook URL must not hold credentials (verify the signature instead)")
    if parts.fragment:
        raise UnsafeUrl("the webhook URL must not have a #fragment")
    return scheme, host, port or (443 if scheme == "https" else 80)


def check_url(url: str, *, loopback_ok: bool) -> None:
    """Raise UnsafeUrl (a 422 in the API) unless this server may POST to ``url``."""
    scheme, host, port = _split(url)
    if scheme == "http" and not loopback_ok:
        raise UnsafeUrl("webhook URLs must be https://")
    checked_addresses(host, port, scheme=scheme, loopback_ok=loopback_ok)


# -- subscriptions ----------------------------------------------------------------------------

def create_webhook(session: Session, org_id: int, url: str, events: list[str], *,
                   loopback_ok: bool) -> tuple[Webhook, str]:
    """A new webhook and its signing secret (returned here, and only here, to the client)."""
    unknown = sorted(set(events) - set(WEBHOOK_EVENT_TYPES))
    if unknown or not events:
        raise InputError(f"unknown webhook event type(s) {unknown}; types are {list(WEBHOOK_EVENT_TYPES)}"
                         if unknown else "a webhook needs at least one event type")
    check_url(url, loopback_ok=loopback_ok)
    count = len(session.scalars(select(Webhook.id).where(Webhook.org_id == org_id)).all())
    if count >= MAX_WEBHOOKS_PER_ORG:
        raise InputError(f"an organisation has at most {MAX_WEBHOOKS_PER_ORG} webhooks; delete one first")
    secret = "whsec_" + secrets.token_urlsafe(32)
    hook = Webhook(org_id=org_id, url=url, events=sorted(set(events), key=WEBHOOK_EVENT_TYPES.index), secret=secret)
    session.add(hook)
    session.flush()
    return hook, secret


# -- signatures -------------------------------------------------------------------------------

def sign(secret: str, body: bytes, timestamp: int) -> str:
    mac = hmac.new(secret.encode(), f"{timestamp}.".encode() + body, hashlib.sha256).hexdigest()
    return f"t={timestamp},v1={mac}"


def verify(secret: str, header: str, body: bytes, *, tolerance_s: float = 300.0, now: float | None = None) -> bool:
    """Whether ``header`` (SplatScan-Signature) signs ``body`` with ``secret`` and is recent."""
    try:
        fields = dict(part.split("=", 1) for part in header.split(","))
        timestamp = int(fields["t"])
    except (KeyError, ValueError):
        return False
    if abs((time.time() if now is None else now) - timestamp) > tolerance_s:
        return False
    expected = sign(secret, body, timestamp).split("v1=", 1)[1]
    return hmac.compare_digest(expected, fields.get("v1", ""))


# -- sending ----------------------------------------------------------------------------------

class _Guarded:
    """http.client connections that connect only to the address they checked."""
    loopback_ok = False

    def connect(self):
        scheme = "https" if isinstance(self, http.client.HTTPSConnection) else "http"
        address = checked_addresses(self.host, self.port, scheme=scheme, loopback_ok=self.loopback_ok)[0]
        sock = socket.create_connection((address, self.port), self.timeout)
        if scheme == "https":
            sock = self._context.wrap_socket(sock, server_hostname=self.host)
        self.sock = sock


class _GuardedHTTP(_Guarded, http.client.HTTPConnection):
    pass


class _GuardedHTTPS(_Guarded, http.client.HTTPSConnection):
    pass


def post(url: str, body: bytes, headers: dict[str, str], *, timeout_s: float, loopback_ok: bool
         ) -> tuple[int, str]:
    """POST ``body``; (status code, the start of the answer). Raises on no answer."""
    scheme, host, port = _split(url)
    parts = urlsplit(url)
    target = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
    conn: _GuardedHTTP | _GuardedHTTPS
    if scheme == "https":
        conn = _GuardedHTTPS(host, port, timeout=timeout_s, context=ssl.create_default_context())
    else:
        conn = _GuardedHTTP(host, port, timeout=timeout_s)
    conn.loopback_ok = loopback_ok
    try:
        conn.request("POST", target, body=body, headers=headers)
        response = conn.getresponse()
        return response.status, response.read(300).decode("utf-8", "replace")
    finally:
        conn.close()


@dataclass(frozen=True)
class _Claim:
    delivery_id: int
    attempt: int
    url: str
    secret: str
    event_type: str
    event_id: str
    body: str


@dataclass
class DeliveryReport:
    succeeded: list[int] = field(default_factory=list)  # delivery ids
    retrying: list[int] = field(default_factory=list)
    failed: list[int] = field(default_factory=list)     # given up

    @property
    def sent(self) -> int:
        return len(self.succeeded) + len(self.retrying) + len(self.failed)


def _claim(sessions: sessionmaker, config: WebhookConfig) -> list[_Claim]:
    now = utcnow()
    with sessions.begin() as s:
        rows = s.execute(select(WebhookDelivery, Webhook.url, Webhook.secret)
                         .join(Webhook, Webhook.id == WebhookDelivery.webhook_id)
                         .where(WebhookDelivery.status == "pending", WebhookDelivery.next_attempt_at <= now)
                         .order_by(WebhookDelivery.next_attempt_at).limit(config.batch)
                         .with_for_update(of=WebhookDelivery, skip_locked=True)).all()
        claims = []
        for d, url, secret in rows:
            d.next_attempt_at = now + timedelta(seconds=config.lease_s)
            claims.append(_Claim(d.id, d.attempts + 1, url, secret, d.event_type, d.event_id, d.body))
    return claims


def _send(claim: _Claim, config: WebhookConfig) -> tuple[int | None, str | None, float]:
    body = claim.body.encode()
    headers = {"Content-Type": "application/json", "User-Agent": USER_AGENT,
               SIGNATURE_HEADER: sign(claim.secret, body, int(time.time())),
               "SplatScan-Event-Type": claim.event_type, "SplatScan-Event-Id": claim.event_id,
               "SplatScan-Delivery": str(claim.delivery_id), "SplatScan-Attempt": str(claim.attempt)}
    started = time.monotonic()
    try:
        status, answer = post(claim.url, body, headers, timeout_s=config.timeout_s, loopback_ok=config.allow_loopback)
        # the status only: the receiver's answer is not the organisation's to read (it may be
        # an internal service's, the address having changed since it was checked)
        error = None if 200 <= status < 300 else f"HTTP {status}"
    except Exception as exc:  # refused, timed out, TLS, an address no longer allowed: recorded, retried
        status, error = None, f"{type(exc).__name__}: {exc}"[:500]
    return status, error, (time.monotonic() - started) * 1000.0


def _record(sessions: sessionmaker, claim: _Claim, config: WebhookConfig, status: int | None, error: str | None,
            duration_ms: float, report: DeliveryReport) -> None:
    now = utcnow()
    with sessions.begin() as s:
        d = s.get(WebhookDelivery, claim.delivery_id, with_for_update=True)
        if d is None or d.status != "pending":  # the webhook was deleted meanwhile
            return
        d.attempts = claim.attempt
        d.attempt_log.append(WebhookAttempt(attempt=claim.attempt, status_code=status, error=error,
                                            duration_ms=duration_ms, created_at=now))
        d.last_status_code, d.last_error, d.last_attempt_at = status, error, now
        if error is None:
            d.status, d.delivered_at, d.next_attempt_at = "succeeded", now, None
            report.succeeded.append(d.id)
        elif claim.attempt > len(config.retry_delays_s):
            d.status, d.next_attempt_at = "failed", None
            report.failed.append(d.id)
            log.warning("webhook delivery %s (%s) to webhook %s given up after %d attempts: %s",
                        d.id, d.event_type, d.webhook_id, claim.attempt, error)
        else:
            d.next_attempt_at = now + timedelta(seconds=config.retry_delays_s[claim.attempt - 1])
            report.retrying.append(d.id)


def deliver_due(sessions: sessionmaker, config: WebhookConfig = WebhookConfig()) -> DeliveryReport:
    """Send every delivery now due (up to ``config.batch``, ``config.concurrency`` at a time)
    and record each attempt."""
    report = DeliveryReport()
    claims = _claim(sessions, config)
    if not claims:
        return report
    with ThreadPoolExecutor(min(config.concurrency, len(claims)), thread_name_prefix="webhook") as pool:
        results = list(pool.map(lambda c: _send(c, config), claims))
    for claim, (status, error, duration_ms) in zip(claims, results, strict=False):
        _record(sessions, claim, config, status, error, duration_ms, report)
    return report


def run_forever(sessions: sessionmaker, config: WebhookConfig, stop: threading.Event | None = None) -> None:
    stop = stop or threading.Event()
    while not stop.is_set():
        try:
            report = deliver_due(sessions, config)
            if report.sent:
                log.info("webhooks: %d delivered, %d to retry, %d given up", len(report.succeeded),
                         len(report.retrying), len(report.failed))
                if report.sent >= config.batch:
                    continue  # more may be due at once
        except Exception as exc:  # the database is unreachable: try again at the next poll
            log.warning("webhook delivery pass failed: %s: %s", type(exc).__name__, exc)
        stop.wait(config.poll_s)


def start_thread(sessions: sessionmaker, config: WebhookConfig) -> tuple[threading.Thread, threading.Event]:
    """The sender on a daemon thread (``splatscan watchdog``, ``splatscan serve``); set the
    event to stop it."""
    stop = threading.Event()
    thread = threading.Thread(target=run_forever, args=(sessions, config, stop), name="webhook-sender", daemon=True)
    thread.start()
    return thread, stop
