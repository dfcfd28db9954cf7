from sqlalchemy import inspect, select

from splatscan.infra.db import Base, Organisation, Scan, make_engine, migrate


def test_sqlite_migration_matches_the_models_and_downgrades(tmp_path):
    from alembic import command
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    from splatscan.infra.db import alembic_config

    engine = make_engine(f"sqlite:///{tmp_path / 'db.sqlite'}")
    migrate(engine)
    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
    assert diff == [], f"models and migrations differ: {diff}"
    names = set(inspect(engine).get_table_names())
    assert {"organisations", "api_keys", "scans", "jobs", "stage_runs", "views", "assets", "observations",
            "evaluations"} <= names
    command.downgrade(alembic_config(engine), "base")
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}


def test_postgres_schema_has_the_inventory_indexes(pg_schema):
    engine, schema = pg_schema
    idx = {i["name"]: i["column_names"] for i in inspect(engine).get_indexes("assets", schema=schema)}
    assert idx["ix_assets_job_label_conf"] == ["job_id", "label", "confidence", "object_id"]
    assert idx["ix_assets_job_conf"] == ["job_id", "confidence", "object_id"]
    assert idx["ix_assets_job_centre"] == ["job_id", "cx", "cy", "cz"]
    active = {i["name"]: i for i in inspect(engine).get_indexes("jobs", schema=schema)}["uq_jobs_one_active_per_scan"]
    assert active["unique"] and active["column_names"] == ["scan_id"]
    migrate(engine)  # idempotent: already at head


def test_scans_belong_to_organisations(sessions):
    with sessions.begin() as s:
        org = Organisation(name="db-test-org")
        s.add(org)
        s.flush()
        s.add(Scan(org_id=org.id, name="x", classes=["door"]))
    with sessions() as s:
        scan = s.scalar(select(Scan).join(Organisation).where(Organisation.name == "db-test-org"))
        assert scan.classes == ["door"] and len(scan.id) == 32 and scan.has_gt is False


def test_register_migration_downgrades_to_0006_and_upgrades_again(tmp_path):
    from alembic import command

    from splatscan.infra.db import alembic_config

    engine = make_engine(f"sqlite:///{tmp_path / 'db.sqlite'}")
    migrate(engine)
    cols = {c["name"] for c in inspect(engine).get_columns("assets")}
    assert {"storey", "room", "bx", "by", "bz", "obox", "room_position", "global_id", "evidence_key"} <= cols
    assert {"registers", "storeys", "rooms"} <= set(inspect(engine).get_table_names())
    command.downgrade(alembic_config(engine), "0006")
    assert not {"registers", "storeys", "rooms"} & set(inspect(engine).get_table_names())
    assert "room" not in {c["name"] for c in inspect(engine).get_columns("assets")}
    assert "register_token" not in {c["name"] for c in inspect(engine).get_columns("scans")}
    migrate(engine)
    assert "room" in {c["name"] for c in inspect(engine).get_columns("assets")}


def test_postgres_schema_has_the_register_tables(pg_schema):
    engine, schema = pg_schema
    idx = {i["name"]: i["column_names"] for i in inspect(engine).get_indexes("assets", schema=schema)}
    assert idx["ix_assets_job_storey_room"] == ["job_id", "storey", "room"]
    uniques = {u["name"] for u in inspect(engine).get_unique_constraints("rooms", schema=schema)}
    assert "uq_rooms_job_room" in uniques
