"""`python -m splatscan.infra.migrate`: upgrade the configured database to the latest schema
(the deployment's one-off migration job)."""

from splatscan.infra.db import make_engine, migrate
from splatscan.infra.settings import get_settings


def main() -> None:
    s = get_settings()
    engine = make_engine(s.database_url, s.database_schema)
    migrate(engine)
    print(f"database at head: {engine.url.render_as_string(hide_password=True)}")


if __name__ == "__main__":
    main()
