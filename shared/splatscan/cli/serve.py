"""`splatscan serve`: the REST API with in-process workers, on SQLite and a local folder."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app


@app.command()
def serve(host: str = typer.Option("127.0.0.1", help="address to listen on"),
          port: int = typer.Option(8000, help="port"),
          home: Path = typer.Option(None, help="folder for the database, objects and work files "
                                               "(default: ~/.cache/splatscan/home)")) -> None:
    """Serve /v1 (docs at /docs); the pipeline's stages run one at a time in a worker child process."""
    import uvicorn

    from services.api import http_protocol
    from services.api.app import create_app
    from services.api.inprocess import InProcessEnqueuer
    from splatscan.infra import watchdog, webhooks
    from splatscan.infra.db import make_engine, make_session_factory, migrate
    from splatscan.infra.settings import Settings, StorageSettings
    from splatscan.infra.storage import make_storage

    settings = Settings()
    if home is not None:
        settings = settings.model_copy(update={
            "database_url": f"sqlite:///{home / 'splatscan.db'}", "database_schema": None,
            "storage": StorageSettings(backend="local", root=home / "objects"), "work_dir": home / "work"})
    engine = make_engine(settings.database_url, settings.database_schema)
    migrate(engine)
    sessions, storage = make_session_factory(engine), make_storage(settings)
    enqueuer = InProcessEnqueuer(settings=settings)
    api = create_app(settings, enqueuer=enqueuer, storage=storage, sessions=sessions)
    _, stop_webhooks = webhooks.start_thread(sessions, webhooks.WebhookConfig.from_settings(settings))
    # the queue lived in the last server's process: what it left running or queued resumes, and
    # the sweep fails (resumably) a stage whose holder stays silent past watchdog_stale_s
    watchdog.resume_orphans(sessions, enqueuer)
    _, stop_watchdog = watchdog.start_thread(sessions, enqueuer, watchdog.WatchdogConfig.from_settings(settings))
    typer.echo(f"database {engine.url.render_as_string(hide_password=True)}; objects in "
               f"{settings.storage.root if settings.storage.backend == 'local' else settings.storage.endpoint}\n"
               f"create a key with: splatscan keys create --org NAME"
               + (f" --home {home}" if home else ""))
    try:
        import pycolmap  # noqa: F401  (before uvicorn's signal handlers: see services.worker)
    except ImportError:
        pass
    try:
        uvicorn.run(api, host=host, port=port, log_level="info", http=http_protocol.protocol())
    finally:
        stop_webhooks.set()
        stop_watchdog.set()
        enqueuer.close()
