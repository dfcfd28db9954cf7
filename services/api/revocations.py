"""Revoked keys are refused by every API process at once: ``splatscan keys revoke`` and
``DELETE /v1/keys/{id}`` publish the key id on the broker (``keys.announce_revocation``), and
each API process listens here and forgets the key's cache entries. After a lost connection the
listener clears the whole key cache before it listens again (an announcement may have been
missed); without a broker the cache's time limit (``api_key_cache_s``) still applies."""

from __future__ import annotations

import asyncio
import logging

from splatscan.infra.keys import revocation_channel

log = logging.getLogger(__name__)


async def listen(app, retry_s: float = 2.0) -> None:
    import redis.asyncio as aioredis

    settings = app.state.settings
    channel = revocation_channel(settings.queue_prefix)
    while True:
        client = aioredis.Redis.from_url(settings.broker_url)
        try:
            async with client.pubsub() as pubsub:
                await pubsub.subscribe(channel)
                app.state.key_cache.clear()  # whatever was announced while we were not listening
                app.state.revocations_listening = True
                async for message in pubsub.listen():
                    if message.get("type") == "message":
                        key_id = message["data"].decode() if isinstance(message["data"], bytes) else message["data"]
                        app.state.key_cache.forget(key_id)
                        log.info("key %s revoked: forgotten by this API process", key_id)
        except asyncio.CancelledError:
            raise
        except Exception as exc:
            app.state.revocations_listening = False
            log.warning("revocation listener: %s: %s; retrying in %.0f s", type(exc).__name__, exc, retry_s)
            await asyncio.sleep(retry_s)
        finally:
            await client.aclose()
