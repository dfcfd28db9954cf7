"""Alembic environment: migrations run on the engine handed over by ``splatscan.infra.db.migrate``
(or, from the alembic command line, on ``SPLATSCAN_DATABASE_URL``)."""

from alembic import context

from splatscan.infra.db import Base, make_engine

config = context.config
target_metadata = Base.metadata


def run_migrations_online() -> None:
    engine = config.attributes.get("engine")
    if engine is None:
        from splatscan.infra.settings import get_settings

        s = get_settings()
        engine = make_engine(s.database_url, s.database_schema)
    with engine.begin() as connection:
        context.configure(connection=connection, target_metadata=target_metadata,
                          render_as_batch=connection.dialect.name == "sqlite")
        context.run_migrations()


run_migrations_online()
