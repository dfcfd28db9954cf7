"""The FastAPI application: ``create_app()`` for tests and ``splatscan serve``; ``app`` for
``uvicorn services.api.app:app`` in deployment (Celery enqueuer, settings from the env)."""

from __future__ import annotations

from fastapi import APIRouter, FastAPI
from fastapi.responses import JSONResponse

from services.api.deps import _KeyCache
from services.api.middleware import install as install_guards
from services.api.routes import assets, evaluations, jobs, scans
from splatscan.errors import SplatScanError
from splatscan.infra.db import make_engine, make_session_factory
from splatscan.infra.queue import CeleryEnqueuer, Enqueuer, make_celery
from splatscan.infra.settings import Settings, get_settings
from splatscan.infra.storage import Storage, make_storage


def create_app(settings: Settings | None = None, *, enqueuer: Enqueuer | None = None,
               storage: Storage | None = None, sessions=None) -> FastAPI:
    settings = settings or get_settings()
    app = FastAPI(title="SplatScan", version="1", description="Indoor asset inventories from 360° drone video. "
                  "Authenticate with `Authorization: Bearer <key>` (`splatscan keys create --org NAME`).")
    app.state.settings = settings
    if sessions is None:
        sessions = make_session_factory(make_engine(settings.database_url, settings.database_schema,
                                                    **_pool_options(settings.database_url)))
    app.state.sessions = sessions
    # the inventory routes run single read-only Core statements: no BEGIN/ROLLBACK round trips
    app.state.engine = sessions.kw["bind"].execution_options(isolation_level="AUTOCOMMIT")
    app.state.storage = storage or make_storage(settings)
    app.state.enqueuer = enqueuer or CeleryEnqueuer(make_celery(settings), settings.queue_prefix)
    app.state.key_cache = _KeyCache(ttl_s=settings.api_key_cache_s)
    app.state.scan_cache = _KeyCache(ttl_s=settings.api_key_cache_s)

    v1 = APIRouter(prefix="/v1")
    for r in (scans.router, jobs.router, assets.router, evaluations.router):
        v1.include_router(r)
    app.include_router(v1)
    install_guards(app, settings)  # body size limits, per-key rate limits, secret-free logs

    @app.get("/health", tags=["health"])
    def health() -> dict:
        return {"status": "ok"}

    @app.exception_handler(SplatScanError)
    def _library_error(_request, exc: SplatScanError):
        return JSONResponse(status_code=422, content={"detail": str(exc)})

    return app


def _pool_options(url: str) -> dict:
    """Enough pooled connections for the threadpool (anyio's default: 40 threads), so that
    concurrent requests do not queue for a connection."""
    if url.startswith("sqlite"):
        return {}
    return {"pool_size": 20, "max_overflow": 20}


def __getattr__(name: str):
    # `uvicorn services.api.app:app` builds the app on first access, not at import
    if name == "app":
        global app
        app = create_app()
        return app
    raise AttributeError(name)
