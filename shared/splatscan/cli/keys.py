"""`splatscan keys create --org NAME`: a new API key, printed once (only its hash is stored);
`splatscan keys list --org NAME`; `splatscan keys revoke KEY_ID` (refused by every API
process at once)."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app

keys_app = typer.Typer(help="API keys of the service (bearer tokens, one organisation each).", no_args_is_help=True)
app.add_typer(keys_app, name="keys")


HOME_HELP = "the folder of `splatscan serve --home` (its SQLite database); default: SPLATSCAN_DATABASE_URL"


def _database(home: Path | None):
    from splatscan.infra.db import make_engine, migrate
    from splatscan.infra.settings import Settings

    settings = Settings()
    if home is not None:
        settings = settings.model_copy(update={"database_url": f"sqlite:///{home / 'splatscan.db'}",
                                               "database_schema": None})
    engine = make_engine(settings.database_url, settings.database_schema)
    migrate(engine)
    return settings, engine


@keys_app.command("create")
def create(org: str = typer.Option(..., "--org", help="the organisation the key belongs to (created when new)"),
           name: str = typer.Option("", "--name", help="a note to recognise the key by"),
           home: Path = typer.Option(None, help="the folder of `splatscan serve --home` (its SQLite database); "
                                                "default: SPLATSCAN_DATABASE_URL")) -> None:
    """Create an API key for ORG and print it. It is shown this once: store it now."""
    from splatscan.infra.db import make_session_factory
    from splatscan.infra.keys import create_key

    settings, engine = _database(home)
    with make_session_factory(engine).begin() as session:
        row, token = create_key(session, org, settings.api_key_pepper, name)
        key_id = row.key_id
    engine.dispose()
    typer.echo(f"organisation: {org}\nkey id:       {key_id}\nkey (shown once, store it now):\n{token}")


@keys_app.command("list")
def list_(org: str = typer.Option(..., "--org", help="the organisation"),
          home: Path = typer.Option(None, help=HOME_HELP)) -> None:
    """The organisation's keys: id, name, created, revoked (never a secret)."""
    from splatscan.infra.db import make_session_factory
    from splatscan.infra.keys import find_org, list_keys

    _, engine = _database(home)
    with make_session_factory(engine)() as session:
        row = find_org(session, org)
        if row is None:
            raise typer.BadParameter(f"no organisation named {org!r}", param_hint="--org")
        for k in list_keys(session, row.id):
            state = f"revoked {k.revoked_at:%Y-%m-%d %H:%M}" if k.revoked_at else "active"
            typer.echo(f"{k.key_id}  {k.created_at:%Y-%m-%d %H:%M}  {state:<24}  {k.name}")
    engine.dispose()


@keys_app.command("revoke")
def revoke(key_id: str = typer.Argument(..., help="the key id (`ssk_<key id>_…`, or from `keys list`)"),
           home: Path = typer.Option(None, help=HOME_HELP)) -> None:
    """Revoke a key: every API process refuses it at once (told through the broker)."""
    from splatscan.infra.db import make_session_factory
    from splatscan.infra.keys import announce_revocation, revoke_key

    settings, engine = _database(home)
    key_id = key_id.split("_")[1] if key_id.startswith("ssk_") else key_id
    with make_session_factory(engine).begin() as session:
        row = revoke_key(session, key_id)
    engine.dispose()
    if row is None:
        typer.echo(f"no key with id {key_id}", err=True)
        raise typer.Exit(1)
    told = announce_revocation(settings.broker_url, settings.queue_prefix, key_id)
    typer.echo(f"revoked {key_id}" + ("" if told else f" (the broker at {settings.broker_url.split('@')[-1]} did "
               f"not answer: API processes refuse it within {settings.api_key_cache_s:.0f} s)"))
