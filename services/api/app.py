"""The FastAPI application: ``create_app()`` for tests and ``splatscan serve``; ``app`` for
``uvicorn services.api.app:app`` in deployment (Celery enqueuer, settings from the env)."""

from __future__ import annotations

from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI

from services.api import openapi, problems
from services.api.deps import KeyCache
from services.api.inventory_cache import InventoryCache
from services.api.middleware import install as install_guards
from services.api.reads import AsyncReads, ThreadReads
from services.api.routes import assets, evaluations, jobs, scans
from services.api.routes import capabilities as capability_routes
from services.api.routes import checks as checks_routes
from services.api.routes import comparisons as comparison_routes
from services.api.routes import design as design_routes
from services.api.routes import edits as edit_routes
from services.api.routes import events as event_routes
from services.api.routes import keys as keys_routes
from services.api.routes import register as register_routes
from services.api.routes import sightings as sighting_routes
from services.api.routes import splat as splat_routes
from services.api.routes import video_uploads as video_upload_routes
from services.api.routes import web as web_routes
from services.api.routes import webhooks as webhook_routes
from splatscan.infra import scrub
from splatscan.infra.db import make_engine, make_session_factory
from splatscan.infra.queue import CeleryEnqueuer, Enqueuer, make_celery
from splatscan.infra.settings import Settings, get_settings
from splatscan.infra.storage import Storage, make_storage


def create_app(settings: Settings | None = None, *, enqueuer: Enqueuer | None = None,
               storage: Storage | None = None, sessions=None) -> FastAPI:
    settings = settings or get_settings()
    app = FastAPI(title="SplatScan", version="1", description="Indoor asset inventories from 360° drone video. "
                  "Authenticate with `Authorization: Bearer <key>` (`splatscan keys create --org NAME`).",
                  lifespan=_lifespan)
    app.state.settings = settings
    if sessions is None:
        engine = make_engine(settings.database_url, settings.database_schema)
        sessions = make_session_factory(engine)
        read_engine = (engine if engine.dialect.name == "sqlite" else  # one file (or memory): one engine
                       make_engine(settings.database_url, settings.database_schema, **_READ_POOL))
    else:
        read_engine = sessions.kw["bind"]
    app.state.sessions = sessions
    # the hot read routes (services.api.reads): worker threads until the lifespan, on
    # PostgreSQL, swaps in the async engine
    app.state.reads = ThreadReads(read_engine, READ_THREADS)
    app.state.storage = storage or make_storage(settings)
    app.state.enqueuer = enqueuer or CeleryEnqueuer(make_celery(settings), settings.queue_prefix)
    app.state.key_cache = KeyCache(ttl_s=settings.api_key_cache_s)
    app.state.scan_cache = KeyCache(ttl_s=settings.api_key_cache_s)
    app.state.inventory_jobs = set()  # (scan, job) pairs known to have an inventory (it never goes away)
    app.state.inventory_cache = InventoryCache()

    v1 = APIRouter(prefix="/v1")
    for r in (assets.router, register_routes.router, checks_routes.router, comparison_routes.router, scans.router,
              jobs.router,
              evaluations.router,
              event_routes.router, webhook_routes.router):
        v1.include_router(r)
    v1.include_router(keys_routes.router)
    v1.include_router(web_routes.router)  # the web app's read-only helpers (overview, camera path, points)
    v1.include_router(sighting_routes.router)
    v1.include_router(splat_routes.router)  # the web viewer's splat: a decimated first pass, then all of it
    v1.include_router(capability_routes.router)
    v1.include_router(design_routes.router)  # the design model and the design check
    v1.include_router(edit_routes.router)  # the inspectors' corrections (docs/corrections.md)
    v1.include_router(video_upload_routes.router)  # resumable multipart video uploads
    app.include_router(v1)
    install_guards(app, settings)  # body size limits, per-key rate limits, secret-free logs

    @app.get("/health", tags=["health"])
    def health() -> dict:
        return {"status": "ok"}

    web_routes.install(app)  # the browser inventory: `/` and its static files under /web (docs/web.md)

    problems.install(app)  # every error as RFC 9457 problem details
    openapi.install(app)  # problem responses and upload bodies declared for every route
    # what jobs show clients names none of the server's hosts (splatscan/infra/scrub.py)
    scrub.register_hosts(settings.database_url, settings.broker_url, settings.storage.endpoint)
    return app


# The hot read routes' worker threads (without the async engine) and their pool: one
# connection per thread, so no request queues for a connection, and no ping on each checkout
# (a read is retried once on a dead connection).
READ_THREADS = 2
_READ_POOL = {"pool_size": READ_THREADS, "max_overflow": 0, "pool_pre_ping": False}


@asynccontextmanager
async def _lifespan(app: FastAPI):
    settings: Settings = app.state.settings
    threads: ThreadReads = app.state.reads
    url = threads.engine.url
    if settings.api_async_reads and url.get_backend_name() == "postgresql":
        # opened here, in the serving event loop, which its connections then belong to
        app.state.reads = AsyncReads(url.render_as_string(hide_password=False), settings.database_schema,
                                     settings.api_read_connections)
    listener = None
    if settings.broker_url.startswith(("redis://", "rediss://")):
        import asyncio

        from services.api import revocations

        listener = asyncio.create_task(revocations.listen(app))
    try:
        yield
    finally:
        if listener is not None:
            listener.cancel()
        await app.state.reads.close()
        app.state.reads = threads


def __getattr__(name: str):
    # `uvicorn services.api.app:app` builds the app on first access, not at import
    if name == "app":
        global app
        app = create_app()
        return app
    raise AttributeError(name)
