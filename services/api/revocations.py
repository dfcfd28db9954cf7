"""The API processes' broker listener. Revoked keys are refused by every API process at once:
``splatscan keys revoke`` and ``DELETE /v1/keys/{id}`` publish the key id on the broker
(``keys.announce_revocation``), and each API process listens here and forgets the key's cache
entries. After a lost connection the listener clears the whole key cache before it listens
again (an announcement may have been missed); without a broker the cache's time limit
(``api_key_cache_s``) still applies. The same listener drops a scan's cached inventory when a
codebook, register or comparison job publishes or the scan is deleted (``inventory_cache.py``)."""

from __future__ import annotations

import asyncio
import logging

from splatscan.infra.keys import inventory_channel, revocation_channel

log = logging.getLogger(__name__)


async def listen(app, retry_s: float = 2.0) -> None:
    import redis.asyncio as aioredis

    settings = app.state.settings
    keys, inventories = revocation_channel(settings.queue_prefix), inventory_channel(settings.queue_prefix)
    while True:
        client = aioredis.Redis.from_url(settings.broker_url)
        try:
            async with client.pubsub() as pubsub:
                await pubsub.subscribe(keys, inventories)
                # whatever was announced while we were not listening
                app.state.key_cache.clear()
                app.state.inventory_cache.clear()
                app.state.inventory_cache.listening = True
                async for message in pubsub.listen():
                    if message.get("type") != "message":
                        continue
                    channel, data = (m.decode() if isinstance(m, bytes) else m
                                     for m in (message["channel"], message["data"]))
                    if channel == keys:
                        app.state.key_cache.forget(data)
                        log.info("key %s revoked: forgotten by this API process", data)
                    else:
                        app.state.inventory_cache.drop_scan(data)
        except asyncio.CancelledError:
            app.state.inventory_cache.listening = False
            raise
        except Exception as exc:
            app.state.inventory_cache.listening = False
            app.state.inventory_cache.clear()
            log.warning("revocation listener: %s: %s; retrying in %.0f s", type(exc).__name__, exc, retry_s)
            await asyncio.sleep(retry_s)
        finally:
            await client.aclose()
