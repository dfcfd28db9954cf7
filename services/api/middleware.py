"""Request guards of the API: body size limits, per-key rate limiting, and the logging filter
of ``splatscan.infra.log_redaction`` that keeps API keys and server secrets out of every log
record.

``install(app, settings)`` adds all three; ``create_app`` calls it."""

from __future__ import annotations

import hashlib
import json
import logging
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass

from fastapi import HTTPException

from services.api.problems import MEDIA_TYPE, problem
from splatscan.infra.log_redaction import (  # noqa: F401 (re-exported)
    REDACTED,
    RedactingFilter,
    SecretRedactor,
    install_log_redaction,
    redact_record,
    settings_secrets,
)
from splatscan.infra.multipart import MAX_PART

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GuardConfig:
    """Limits of the request guards. Bodies of PUT routes (uploads) may be up to
    ``max_upload_bytes``; every other body up to ``max_body_bytes``. Each API key (or, without
    one, each client address) gets a token bucket of ``rate_burst`` requests refilled at
    ``rate_per_s``."""
    max_body_bytes: int = 1024 * 1024
    max_upload_bytes: int = 20 * 1024**3
    rate_per_s: float = 20.0
    rate_burst: int = 60
    auth_failures_per_s: float = 1.0   # requests with a refused key, per client address…
    auth_failure_burst: int = 20       # …and the burst above it
    max_tracked_clients: int = 100_000

    @classmethod
    def from_settings(cls, settings) -> GuardConfig:
        return cls(max_body_bytes=getattr(settings, "max_request_bytes", cls.max_body_bytes),
                   max_upload_bytes=settings.max_upload_bytes,
                   rate_per_s=getattr(settings, "rate_limit_per_s", cls.rate_per_s),
                   rate_burst=getattr(settings, "rate_limit_burst", cls.rate_burst))


async def _send_json(send, status: int, detail: str, headers: dict[str, str] | None = None, *,
                     scope=None) -> None:
    """A problem-details answer (services/api/problems.py), sent before the app runs."""
    body = json.dumps(problem(status, detail, instance=scope.get("path") if scope else None)).encode()
    hdrs = [(b"content-type", MEDIA_TYPE.encode()), (b"content-length", str(len(body)).encode())]
    hdrs += [(k.encode(), v.encode()) for k, v in (headers or {}).items()]
    await send({"type": "http.response.start", "status": status, "headers": hdrs})
    await send({"type": "http.response.body", "body": body})


class _BodyTooLarge(HTTPException):
    """Raised while the app reads a streamed body past the limit: an HTTPException, so that
    FastAPI's body parsing passes it on (a 413 problem) instead of answering 400."""

    def __init__(self, limit: int, method: str):
        super().__init__(413, f"request body exceeds the {limit}-byte limit of {method} requests")


class BodySizeLimit:
    """413 for a body over the limit: at once when Content-Length says so, else as soon as
    the streamed body passes it (chunked uploads cannot slip through)."""

    def __init__(self, app, config: GuardConfig):
        self.app, self.config = app, config

    def limit_for(self, scope) -> int:
        if scope["method"] != "PUT":
            return self.config.max_body_bytes
        if "/video/uploads/" in scope.get("path", "") and "/parts/" in scope["path"]:
            return MAX_PART  # one part of a resumable upload: its route holds it to the part's exact length
        return self.config.max_upload_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        limit = self.limit_for(scope)
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None:
            try:
                n = int(declared)
            except ValueError:
                return await _send_json(send, 400, f"Content-Length {declared.decode(errors='replace')!r} "
                                                   "is not a number", scope=scope)
            if n > limit:
                return await _send_json(send, 413, f"request body of {n} bytes exceeds the {limit}-byte limit "
                                                   f"of {scope['method']} requests", scope=scope)
        seen, started = 0, False

        async def limited_receive():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    raise _BodyTooLarge(limit, scope["method"])
            return message

        async def tracking_send(message):
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _BodyTooLarge as exc:
            if started:
                raise
            await _send_json(send, 413, exc.detail, scope=scope)


class TokenBuckets:
    """Token buckets by client id (thread-safe, least recently used ones forgotten)."""

    def __init__(self, rate_per_s: float, burst: int, max_clients: int = 100_000, clock=time.monotonic):
        self.rate, self.burst, self.max_clients, self.clock = rate_per_s, burst, max_clients, clock
        self._buckets: OrderedDict[str, tuple[float, float]] = OrderedDict()  # id -> (tokens, last time)
        self._lock = threading.Lock()

    def take(self, client: str) -> float:
        """0.0 when a request may go ahead (and takes a token), else the seconds to wait."""
        now = self.clock()
        with self._lock:
            tokens, last = self._buckets.pop(client, (float(self.burst), now))
            tokens = min(float(self.burst), tokens + (now - last) * self.rate)
            wait = 0.0
            if tokens >= 1.0:
                tokens -= 1.0
            else:
                wait = (1.0 - tokens) / self.rate if self.rate > 0 else float("inf")
            self._buckets[client] = (tokens, now)
            while len(self._buckets) > self.max_clients:
                self._buckets.popitem(last=False)
        return wait

    def empty(self, client: str) -> float:
        """Like ``take`` without taking: the seconds until ``client`` has a token (0.0: it has)."""
        now = self.clock()
        with self._lock:
            tokens, last = self._buckets.get(client, (float(self.burst), now))
        tokens = min(float(self.burst), tokens + (now - last) * self.rate)
        return 0.0 if tokens >= 1.0 else ((1.0 - tokens) / self.rate if self.rate > 0 else float("inf"))


def client_address(scope) -> str:
    client = scope.get("client") or ("unknown", 0)
    return f"addr:{client[0]}"


def client_id(scope) -> str:
    """Who a request counts against: a digest of its bearer credential (so a guessed key id
    with a wrong secret cannot drain the real key's bucket, and no secret is kept), else the
    client address."""
    auth = dict(scope.get("headers") or []).get(b"authorization", b"")
    if auth[:7].lower() == b"bearer " and len(auth) > 7:
        return "key:" + hashlib.sha256(auth[7:].strip()).hexdigest()[:32]
    client = scope.get("client") or ("unknown", 0)
    return f"addr:{client[0]}"


class RateLimit:
    """429 with Retry-After once a client's bucket is empty. /health is not limited."""

    EXEMPT = ("/health",)

    def __init__(self, app, config: GuardConfig):
        self.app = app
        self.buckets = TokenBuckets(config.rate_per_s, config.rate_burst, config.max_tracked_clients)
        # refused credentials count against the client's address, not the token: a fresh
        # random token per request must not buy a fresh burst
        self.failures = TokenBuckets(config.auth_failures_per_s, config.auth_failure_burst, config.max_tracked_clients)
        self.good: OrderedDict[str, None] = OrderedDict()  # credentials that were accepted lately

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["path"] in self.EXEMPT:
            return await self.app(scope, receive, send)
        who, address = client_id(scope), client_address(scope)
        if who not in self.good:
            wait = self.failures.empty(address)
            if wait > 0:
                retry = max(1, int(wait + 0.999))
                return await _send_json(send, 429, f"too many requests with invalid API keys from this address: "
                                                   f"try again in {retry} s", {"Retry-After": str(retry)}, scope=scope)
        wait = self.buckets.take(who)
        if wait > 0:
            retry = max(1, int(wait + 0.999))
            return await _send_json(send, 429, f"rate limit exceeded: try again in {retry} s",
                                    {"Retry-After": str(retry)}, scope=scope)

        async def watching_send(message):
            if message["type"] == "http.response.start" and who.startswith("key:"):
                if message["status"] == 401:
                    self.good.pop(who, None)
                    self.failures.take(address)
                else:
                    self.good[who] = None
                    self.good.move_to_end(who)
                    while len(self.good) > 10_000:
                        self.good.popitem(last=False)
            await send(message)

        return await self.app(scope, receive, watching_send)


def install(app, settings) -> GuardConfig:
    """Add the body size limit and the rate limit to ``app``; redact secrets from logs."""
    config = GuardConfig.from_settings(settings)
    app.add_middleware(RateLimit, config=config)
    app.add_middleware(BodySizeLimit, config=config)  # outermost: refuse big bodies first
    install_log_redaction(settings_secrets(settings))
    return config
