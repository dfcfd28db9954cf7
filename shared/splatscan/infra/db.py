"""SQLAlchemy 2 models of the service state, the engine/session factory and migrations.

PostgreSQL in deployment, SQLite in the embedded mode. The schema is created by Alembic
(``splatscan/infra/migrations``); ``migrate()`` upgrades a database to the latest revision."""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    UniqueConstraint,
    create_engine,
    event,
    text,
)
from sqlalchemy.engine import Engine
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship, sessionmaker

MIGRATIONS_DIR = Path(__file__).with_name("migrations")


ACTIVE_JOB = "status IN ('queued', 'running')"


def utcnow() -> datetime:
    return datetime.now(UTC)


def new_id() -> str:
    return uuid.uuid4().hex


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON}


class Organisation(Base):
    __tablename__ = "organisations"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(128), unique=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class ApiKey(Base):
    """A bearer key. Only its HMAC-SHA256 (server pepper) is stored; ``key_id`` is the public
    part shown in listings."""
    __tablename__ = "api_keys"
    id: Mapped[int] = mapped_column(primary_key=True)
    org_id: Mapped[int] = mapped_column(ForeignKey("organisations.id", ondelete="CASCADE"), index=True)
    key_id: Mapped[str] = mapped_column(String(32), unique=True)
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    name: Mapped[str] = mapped_column(String(128), default="")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    organisation: Mapped[Organisation] = relationship()


class Scan(Base):
    __tablename__ = "scans"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    org_id: Mapped[int] = mapped_column(ForeignKey("organisations.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(256))
    classes: Mapped[list[Any]] = mapped_column(JSON)
    video_key: Mapped[str | None] = mapped_column(String(512))
    video_bytes: Mapped[int | None] = mapped_column(BigInteger)
    video_sha256: Mapped[str | None] = mapped_column(String(64))
    video_verified: Mapped[bool] = mapped_column(Boolean, default=True)  # False: ingestion checks video_sha256
    has_reconstruction: Mapped[bool] = mapped_column(Boolean, default=False)
    has_masks: Mapped[bool] = mapped_column(Boolean, default=False)
    has_gt: Mapped[bool] = mapped_column(Boolean, default=False)
    inventory_job_id: Mapped[str | None] = mapped_column(String(32))  # the job whose assets are listed
    # a fresh token at every register publish or recorded comparison on any of the scan's jobs:
    # what the API's held inventories and cached pages are keyed by (services/api/inventory_cache.py)
    register_token: Mapped[str | None] = mapped_column(String(32))
    # the inspectors' corrections (docs/corrections.md): how many assets of the current inventory
    # they changed (deleted, relabelled, added, …), and how many of their edits did not apply to it
    corrected_assets: Mapped[int] = mapped_column(Integer, default=0, server_default=text("0"))
    edit_conflicts: Mapped[int] = mapped_column(Integer, default=0, server_default=text("0"))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (Index("ix_scans_org_created", "org_id", "created_at"),)


class Job(Base):
    __tablename__ = "jobs"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"), index=True)
    status: Mapped[str] = mapped_column(String(16), default="queued")
    stages: Mapped[list[Any]] = mapped_column(JSON)          # the stages this job runs, in order
    params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)  # stage -> params dict
    reproducibility: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    stage_runs: Mapped[list[StageRun]] = relationship(order_by="StageRun.position",
                                                        cascade="all, delete-orphan")
    # one queued or running job per scan, held by the database (the API's check alone races)
    __table_args__ = (Index("uq_jobs_one_active_per_scan", "scan_id", unique=True,
                            postgresql_where=text(ACTIVE_JOB), sqlite_where=text(ACTIVE_JOB)),)


class StageRun(Base):
    __tablename__ = "stage_runs"
    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"))
    stage: Mapped[str] = mapped_column(String(32))
    position: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(16), default="pending")
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(Text, default="")
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    task_id: Mapped[str | None] = mapped_column(String(64))
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    duration_s: Mapped[float | None] = mapped_column(Float)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    error: Mapped[str | None] = mapped_column(Text)
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))  # watchdog.py
    requeues: Mapped[int] = mapped_column(Integer, default=0)  # re-sent by the watchdog
    owner: Mapped[str | None] = mapped_column(String(64))  # the attempt holding the stage (worker.py)
    worker_losses: Mapped[int] = mapped_column(Integer, default=0)  # attempts whose worker died
    __table_args__ = (UniqueConstraint("job_id", "stage", name="uq_stage_runs_job_stage"),)


class View(Base):
    __tablename__ = "views"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(512))
    width: Mapped[int] = mapped_column(Integer)
    height: Mapped[int] = mapped_column(Integer)
    image_key: Mapped[str | None] = mapped_column(String(1024))
    __table_args__ = (UniqueConstraint("scan_id", "name", name="uq_views_scan_name"),)


class Asset(Base):
    """One object of a codebook job's inventory. (job, object id) is unique: a redelivered
    task replaces its own job's rows, and every inventory job keeps its assets (history)."""
    __tablename__ = "assets"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"))
    job_id: Mapped[str] = mapped_column(String(32))
    object_id: Mapped[int] = mapped_column(Integer)
    label: Mapped[str] = mapped_column(String(64))
    confidence: Mapped[float] = mapped_column(Float)
    label_scores: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    n_masks: Mapped[int] = mapped_column(Integer, default=0)
    n_gaussians: Mapped[int] = mapped_column(Integer, default=0)
    cx: Mapped[float] = mapped_column(Float)
    cy: Mapped[float] = mapped_column(Float)
    cz: Mapped[float] = mapped_column(Float)
    min_x: Mapped[float] = mapped_column(Float)
    min_y: Mapped[float] = mapped_column(Float)
    min_z: Mapped[float] = mapped_column(Float)
    max_x: Mapped[float] = mapped_column(Float)
    max_y: Mapped[float] = mapped_column(Float)
    max_z: Mapped[float] = mapped_column(Float)
    thumbnail_key: Mapped[str | None] = mapped_column(String(1024))
    # the register (docs/register.md), null until the register stage ran on this job's result
    storey: Mapped[str | None] = mapped_column(String(32))
    room: Mapped[str | None] = mapped_column(String(64))
    bx: Mapped[float | None] = mapped_column(Float)  # the centre in the building frame (metres)
    by: Mapped[float | None] = mapped_column(Float)
    bz: Mapped[float | None] = mapped_column(Float)
    obox: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # {center, size, yaw_deg}, building frame
    room_position: Mapped[list[Any] | None] = mapped_column(JSON)
    global_id: Mapped[str | None] = mapped_column(String(22))
    evidence: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # {best_view, sightings, source_frame}
    evidence_key: Mapped[str | None] = mapped_column(String(1024))  # the best view's crop (object key)
    # a comparison with a baseline scan (docs/rescans.md), null until one ran on this job's result
    change: Mapped[str | None] = mapped_column(String(16))  # unchanged | moved | added | relabelled
    baseline_asset_id: Mapped[int | None] = mapped_column(Integer)  # the baseline's asset id (matched)
    # the inspectors' corrections (AssetEdit): the row holds the corrected asset; a deleted or
    # merged one stays (hidden from the lists), a merged one names the asset it went into
    edited: Mapped[bool] = mapped_column(Boolean, default=False, server_default=text("false"))
    deleted: Mapped[bool] = mapped_column(Boolean, default=False, server_default=text("false"))
    attributes: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # the inspectors' fields (e.g. tag)
    merged_into: Mapped[int | None] = mapped_column(Integer)
    origin: Mapped[str | None] = mapped_column(String(16))  # null: detected; "added" | "split": by an edit
    observations: Mapped[list[Observation]] = relationship(cascade="all, delete-orphan",
                                                             order_by="Observation.id")
    __table_args__ = (
        UniqueConstraint("job_id", "object_id", name="uq_assets_job_object"),
        Index("ix_assets_job_conf", "job_id", "confidence", "object_id"),
        Index("ix_assets_job_label_conf", "job_id", "label", "confidence", "object_id"),
        Index("ix_assets_job_centre", "job_id", "cx", "cy", "cz"),
        Index("ix_assets_scan_id", "scan_id"),
        Index("ix_assets_job_storey_room", "job_id", "storey", "room"),
    )


class AssetEdit(Base):
    """One correction of a scan's inventory by an inspector (docs/corrections.md), in the order
    they apply (``id``). Edits belong to the scan: made on the inventory job ``job_id``, applied
    again (re-anchored) to every later inventory job. ``edit`` is the library's audited record
    (``splatscan.corrections.Edit.to_json()``: its payload and the asset states before and after).
    A revert is an edit of its own (``reverts``); the reverted edit names it (``reverted_by``)."""
    __tablename__ = "asset_edits"
    id: Mapped[int] = mapped_column(primary_key=True)
    edit_id: Mapped[str] = mapped_column(String(32), unique=True)  # the library's id ("e-…")
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"))
    job_id: Mapped[str] = mapped_column(String(32))
    object_id: Mapped[int | None] = mapped_column(Integer)  # the asset it names (a merge: the one kept)
    asset_ids: Mapped[list[Any]] = mapped_column(JSON)
    kind: Mapped[str] = mapped_column(String(16))
    edit: Mapped[dict[str, Any]] = mapped_column(JSON)
    comment: Mapped[str | None] = mapped_column(Text)
    key_id: Mapped[str] = mapped_column(String(32))  # who: the API key's public id, name and organisation
    key_name: Mapped[str] = mapped_column(String(128))
    org_name: Mapped[str] = mapped_column(String(128))
    reverts: Mapped[str | None] = mapped_column(String(32))
    reverted_by: Mapped[str | None] = mapped_column(String(32))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (Index("ix_asset_edits_scan", "scan_id", "id"),
                      Index("ix_asset_edits_scan_object", "scan_id", "object_id", "id"))


class EditConflict(Base):
    """An edit that does not apply to an inventory job (re-anchoring onto a new codebook job found
    no asset for it, or two, or it depends on a reverted edit): kept and listed, never dropped
    silently. Rewritten for the job whenever its corrected inventory is computed again."""
    __tablename__ = "edit_conflicts"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"))
    job_id: Mapped[str] = mapped_column(String(32))
    edit_id: Mapped[str] = mapped_column(ForeignKey("asset_edits.edit_id", ondelete="CASCADE"))
    reason: Mapped[str] = mapped_column(String(32))  # not_found | ambiguous | already | redirected | …
    detail: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (UniqueConstraint("job_id", "edit_id", name="uq_edit_conflicts_job_edit"),
                      Index("ix_edit_conflicts_scan_job", "scan_id", "job_id"))


class Register(Base):
    """A codebook job's register (``OUT/register/register.json``): its building frame. A
    register stage publishing again on the same result replaces it with its storeys and rooms."""
    __tablename__ = "registers"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"), index=True)
    job_id: Mapped[str] = mapped_column(String(32))  # the codebook job whose result it extends
    register_job_id: Mapped[str] = mapped_column(String(32))  # the job whose register stage made it
    token: Mapped[str] = mapped_column(String(32))
    frame: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (UniqueConstraint("job_id", name="uq_registers_job"),)


class CheckRun(Base):
    """A codebook job's inspection checks (``OUT/checks.json``, docs/checks.md): the whole
    document (rules, items, measured values) and its summary. A checks stage publishing again on
    the same result replaces it."""
    __tablename__ = "checks"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"), index=True)
    job_id: Mapped[str] = mapped_column(String(32))  # the codebook job whose result (and register) it checked
    checks_job_id: Mapped[str] = mapped_column(String(32))  # the job whose checks stage made it
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    doc: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (UniqueConstraint("job_id", name="uq_checks_job"),)


class Comparison(Base):
    """A scan compared with a baseline scan (``changes.json``, docs/rescans.md): requested by
    ``POST /v1/scans/{id}/comparisons``, run by the job ``job_id`` (its ``comparison`` stage) on
    the scan's result ``result_job_id``; ``doc`` is null until the stage published."""
    __tablename__ = "comparisons"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"), index=True)
    baseline_scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"))
    baseline_job_id: Mapped[str] = mapped_column(String(32))  # the baseline's result compared with
    result_job_id: Mapped[str] = mapped_column(String(32))  # the scan's result compared
    job_id: Mapped[str] = mapped_column(String(32))  # the job running the comparison stage
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    doc: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))


class StoreyRow(Base):
    __tablename__ = "storeys"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"), index=True)
    job_id: Mapped[str] = mapped_column(String(32))
    storey_id: Mapped[str] = mapped_column(String(32))
    index: Mapped[int] = mapped_column(Integer)
    elevation: Mapped[float] = mapped_column(Float)
    height: Mapped[float] = mapped_column(Float)
    __table_args__ = (UniqueConstraint("job_id", "storey_id", name="uq_storeys_job_storey"),)


class RoomRow(Base):
    """A room of a job's register: its outline (building x, y, counter-clockwise, not closed)."""
    __tablename__ = "rooms"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"), index=True)
    job_id: Mapped[str] = mapped_column(String(32))
    room_id: Mapped[str] = mapped_column(String(64))
    storey: Mapped[str] = mapped_column(String(32))
    name: Mapped[str] = mapped_column(String(256))
    polygon: Mapped[list[Any]] = mapped_column(JSON)
    area_m2: Mapped[float] = mapped_column(Float)
    height: Mapped[float] = mapped_column(Float)
    __table_args__ = (UniqueConstraint("job_id", "room_id", name="uq_rooms_job_room"),)


class Observation(Base):
    """A view that sees an asset, with its 2D box ([x, y, w, h], COCO)."""
    __tablename__ = "observations"
    id: Mapped[int] = mapped_column(primary_key=True)
    asset_id: Mapped[int] = mapped_column(ForeignKey("assets.id", ondelete="CASCADE"), index=True)
    view: Mapped[str] = mapped_column(String(512))
    x: Mapped[float] = mapped_column(Float)
    y: Mapped[float] = mapped_column(Float)
    w: Mapped[float] = mapped_column(Float)
    h: Mapped[float] = mapped_column(Float)
    score: Mapped[float | None] = mapped_column(Float)
    source: Mapped[str] = mapped_column(String(16))  # "mask" (a relabelled input mask) or "render"


class IdempotencyKey(Base):
    """A POST answered under an ``Idempotency-Key``: the same key and body get the same
    response again (services/api/idempotency.py)."""
    __tablename__ = "idempotency_keys"
    id: Mapped[int] = mapped_column(primary_key=True)
    org_id: Mapped[int] = mapped_column(ForeignKey("organisations.id", ondelete="CASCADE"))
    key: Mapped[str] = mapped_column(String(255))
    route: Mapped[str] = mapped_column(String(512))
    request_sha256: Mapped[str] = mapped_column(String(64))
    status_code: Mapped[int | None] = mapped_column(Integer)
    response_body: Mapped[str | None] = mapped_column(Text)
    response_headers: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (UniqueConstraint("org_id", "route", "key", name="uq_idempotency_org_route_key"),)


class Evaluation(Base):
    __tablename__ = "evaluations"
    id: Mapped[int] = mapped_column(primary_key=True)
    scan_id: Mapped[str] = mapped_column(ForeignKey("scans.id", ondelete="CASCADE"), index=True)
    job_id: Mapped[str] = mapped_column(String(32))
    metrics: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (UniqueConstraint("scan_id", "job_id", name="uq_evaluations_scan_job"),)


# -- engine, sessions, migrations ---------------------------------------------------------------

def make_engine(url: str, schema: str | None = None, **kwargs) -> Engine:
    """An engine; on PostgreSQL ``schema`` becomes the search_path (created when missing)."""
    if url.startswith("sqlite"):
        path = url.split("///", 1)[-1]
        if path and path != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30}, **kwargs)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record):
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA journal_mode=WAL")
            cur.close()
        return engine
    connect_args = {"options": f"-csearch_path={schema}"} if schema else {}
    kwargs.setdefault("pool_pre_ping", True)
    engine = create_engine(url, connect_args=connect_args, **kwargs)
    if schema:
        with engine.begin() as conn:
            conn.execute(text(f'CREATE SCHEMA IF NOT EXISTS "{schema}"'))
    return engine


def make_session_factory(engine: Engine) -> sessionmaker:
    return sessionmaker(engine, expire_on_commit=False)


def alembic_config(engine: Engine):
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    cfg.attributes["engine"] = engine
    return cfg


def migrate(engine: Engine, revision: str = "head") -> None:
    """Upgrade the database behind ``engine`` to ``revision`` (Alembic)."""
    from alembic import command

    command.upgrade(alembic_config(engine), revision)


def drop_schema(engine: Engine, schema: str) -> None:
    with engine.begin() as conn:
        conn.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))


# -- job events and webhooks (splatscan.infra.events, splatscan.infra.webhooks) ------------------

class JobEvent(Base):
    """What happened to a job, in order: a stage started or ended, (throttled) progress, the
    job's end. Written by the state machine in the transaction of the change; ``seq`` counts
    1, 2, … per job (under the job's row lock), the id of GET /v1/jobs/{id}/events."""
    __tablename__ = "job_events"
    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"))
    seq: Mapped[int] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(16))  # stage | progress | end
    data: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    __table_args__ = (UniqueConstraint("job_id", "seq", name="uq_job_events_job_seq"),)


class Webhook(Base):
    """An organisation's subscription: ``events`` (types such as "job.succeeded") are POSTed
    to ``url``, signed with ``secret`` (kept to sign; shown to the client once)."""
    __tablename__ = "webhooks"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    org_id: Mapped[int] = mapped_column(ForeignKey("organisations.id", ondelete="CASCADE"), index=True)
    url: Mapped[str] = mapped_column(String(2048))
    events: Mapped[list[Any]] = mapped_column(JSON)
    secret: Mapped[str] = mapped_column(String(128))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


PENDING_DELIVERY = "status = 'pending'"


class WebhookDelivery(Base):
    """The outbox: one row per (event, matching webhook), written with the event; the sender
    (``webhooks.deliver_due``) POSTs ``body`` until a 2xx or the retries run out."""
    __tablename__ = "webhook_deliveries"
    id: Mapped[int] = mapped_column(primary_key=True)
    webhook_id: Mapped[str] = mapped_column(ForeignKey("webhooks.id", ondelete="CASCADE"))
    event_id: Mapped[str] = mapped_column(String(64))  # the payload's id: the same on every attempt
    event_type: Mapped[str] = mapped_column(String(32))
    body: Mapped[str] = mapped_column(Text)  # the exact bytes signed and sent on every attempt
    status: Mapped[str] = mapped_column(String(16), default="pending")  # pending | succeeded | failed
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    next_attempt_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    last_status_code: Mapped[int | None] = mapped_column(Integer)
    last_error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    last_attempt_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    delivered_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    attempt_log: Mapped[list[WebhookAttempt]] = relationship(cascade="all, delete-orphan",
                                                               order_by="WebhookAttempt.id")
    __table_args__ = (
        Index("ix_webhook_deliveries_due", "next_attempt_at",
              postgresql_where=text(PENDING_DELIVERY), sqlite_where=text(PENDING_DELIVERY)),
        Index("ix_webhook_deliveries_webhook", "webhook_id", "id"),
    )


class WebhookAttempt(Base):
    """One POST of a delivery: the status code it got (None: no answer) or the error."""
    __tablename__ = "webhook_attempts"
    id: Mapped[int] = mapped_column(primary_key=True)
    delivery_id: Mapped[int] = mapped_column(ForeignKey("webhook_deliveries.id", ondelete="CASCADE"), index=True)
    attempt: Mapped[int] = mapped_column(Integer)
    status_code: Mapped[int | None] = mapped_column(Integer)
    error: Mapped[str | None] = mapped_column(Text)
    duration_ms: Mapped[float] = mapped_column(Float)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
