"""`splatscan keys create --org NAME`: a new API key, printed once (only its hash is stored)."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app

keys_app = typer.Typer(help="API keys of the service (bearer tokens, one organisation each).", no_args_is_help=True)
app.add_typer(keys_app, name="keys")


@keys_app.command("create")
def create(org: str = typer.Option(..., "--org", help="the organisation the key belongs to (created when new)"),
           name: str = typer.Option("", "--name", help="a note to recognise the key by"),
           home: Path = typer.Option(None, help="the folder of `splatscan serve --home` (its SQLite database); "
                                                "default: SPLATSCAN_DATABASE_URL")) -> None:
    """Create an API key for ORG and print it. It is shown this once: store it now."""
    from splatscan.infra.db import make_engine, make_session_factory, migrate
    from splatscan.infra.keys import create_key
    from splatscan.infra.settings import Settings

    settings = Settings()
    if home is not None:
        settings = settings.model_copy(update={"database_url": f"sqlite:///{home / 'splatscan.db'}",
                                               "database_schema": None})
    engine = make_engine(settings.database_url, settings.database_schema)
    migrate(engine)
    with make_session_factory(engine).begin() as session:
        row, token = create_key(session, org, settings.api_key_pepper, name)
        key_id = row.key_id
    engine.dispose()
    typer.echo(f"organisation: {org}\nkey id:       {key_id}\nkey (shown once, store it now):\n{token}")
