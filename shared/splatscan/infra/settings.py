"""One pydantic-settings ``Settings`` for the API, the workers and the embedded mode.

Environment variables use the ``SPLATSCAN_`` prefix and ``__`` for nesting, e.g.
``SPLATSCAN_STORAGE__BACKEND=s3`` or ``SPLATSCAN_DATABASE_URL=postgresql+psycopg://…``."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_HOME = Path.home() / ".cache" / "splatscan" / "home"
DEV_PEPPER = "dev-pepper-change-me"


class StorageSettings(BaseModel):
    backend: Literal["local", "s3"] = "local"
    root: Path = DEFAULT_HOME / "objects"  # local backend: the folder holding the objects
    endpoint: str = "127.0.0.1:9000"       # s3 backend: host:port of MinIO / S3
    access_key: str = "minioadmin"
    secret_key: str = "minioadmin"
    bucket: str = "splatscan"
    secure: bool = False
    region: str | None = None
    public_endpoint: str | None = None     # host:port clients reach for pre-signed URLs


class DetectionSettings(BaseModel):
    """The detection workers' model weights: server settings, never job parameters (a client
    must not name files on the server). Jobs that need them are refused at submit when unset."""
    owlv2: Path | None = None  # SPLATSCAN_DETECTION__OWLV2: folder of google/owlv2-large-patch14-ensemble
    sam: Path | None = None    # SPLATSCAN_DETECTION__SAM: SAM checkpoint, e.g. sam_vit_h_4b8939.pth
    sam_type: str = "auto"     # SPLATSCAN_DETECTION__SAM_TYPE: vit_h | vit_l | vit_b | auto

    def missing(self) -> list[str]:
        """The settings a job running the OWLv2 + SAM detector needs and this server lacks."""
        return [f"SPLATSCAN_DETECTION__{name.upper()}" for name in ("owlv2", "sam") if getattr(self, name) is None]

    def params(self) -> dict:
        """What the worker adds to a detection job's parameters."""
        return {"owlv2": str(self.owlv2) if self.owlv2 else None, "sam": str(self.sam) if self.sam else None,
                "sam_type": self.sam_type}


class CodebookSettings(BaseModel):
    """The codebook workers' sharding (docs/shards.md); the library reads the same variables."""
    max_worker_memory: str | None = None  # SPLATSCAN_CODEBOOK__MAX_WORKER_MEMORY, e.g. 4GiB: shards=auto keeps under it
    shard_processes: int | None = Field(default=None, ge=1)  # SPLATSCAN_CODEBOOK__SHARD_PROCESSES: embedded pool size


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SPLATSCAN_", env_nested_delimiter="__",
                                      env_file=".env", extra="ignore")

    environment: Literal["development", "production", "test"] = "development"
    database_url: str = f"sqlite:///{DEFAULT_HOME / 'splatscan.db'}"
    database_schema: str | None = None       # PostgreSQL schema (search_path); tests use one per run
    storage: StorageSettings = Field(default_factory=StorageSettings)
    detection: DetectionSettings = Field(default_factory=DetectionSettings)
    codebook: CodebookSettings = Field(default_factory=CodebookSettings)
    broker_url: str = "redis://127.0.0.1:6379/0"
    queue_prefix: str = "splatscan"          # queue names are "<prefix>.<stage>"
    visibility_timeout_s: int = 12 * 3600    # > the longest stage (3DGS training runs hours)
    work_dir: Path = DEFAULT_HOME / "work"   # workers' local copies of scans
    api_key_pepper: str = DEV_PEPPER         # HMAC key for stored API-key hashes
    api_key_cache_s: float = 30.0            # a verified key is trusted this long without a lookup
    api_async_reads: bool = True             # PostgreSQL: the inventory routes read through an async engine
    api_read_connections: int = Field(default=4, ge=1, le=64)  # …whose pool per API process has this many
    max_upload_bytes: int = 20 * 1024**3     # video / archive upload limit
    # per organisation (by name) a video limit of its own for resumable uploads, above or below
    # max_upload_bytes: SPLATSCAN_ORG_MAX_UPLOAD_BYTES='{"acme": 53687091200}'
    org_max_upload_bytes: dict[str, int] = Field(default_factory=dict)
    upload_part_bytes: int = Field(default=16 * 1024**2, ge=5 * 1024**2)  # resumable uploads' default part size
    upload_chunk_bytes: int = 1024 * 1024
    max_archive_bytes: int = 64 * 1024**3    # an imported archive unpacks to at most this…
    max_archive_members: int = 500_000       # …in at most this many members (decompression bombs: 413)
    presign_expiry_s: int = Field(default=3600, ge=1, le=7 * 24 * 3600)  # S3 caps pre-signed URLs at 7 days
    max_request_bytes: int = 1024 * 1024     # non-upload (JSON) request bodies
    # a resumable upload not completed this long after its start is aborted
    upload_expiry_s: int = Field(default=7 * 24 * 3600, ge=60)
    rate_limit_per_s: float = 20.0           # per API key: sustained requests per second…
    rate_limit_burst: int = 60               # …and the burst above it
    watchdog_stale_s: float = 600.0          # a running stage without a heartbeat this long is lost
    heartbeat_s: float = 30.0                # how often a running stage proves it is alive
    task_max_retries: int = 5                # transient errors (store, database unreachable) per stage
    stage_max_worker_losses: int = Field(default=3, ge=1)  # a stage whose worker died this often fails (resumably)
    cancel_grace_s: float = Field(default=5.0, ge=0.0)  # a cancelled stage ignoring it is ended after this
    # job events and webhooks (docs/events.md)
    events_poll_s: float = Field(default=0.5, gt=0.0)  # GET /v1/jobs/{id}/events looks for new events this often
    events_keepalive_s: float = Field(default=15.0, gt=0.0)  # …and a ": keep-alive" comment when quiet this long
    webhook_retry_delays_s: list[float] = Field(default_factory=lambda: [10.0, 30.0, 120.0, 600.0, 3600.0])
    webhook_timeout_s: float = Field(default=10.0, gt=0.0)  # per attempt: connect, send, first byte of the answer
    webhook_allow_loopback: bool = False            # http:// to 127.0.0.1 / localhost (tests); never in production
    webhook_poll_s: float = Field(default=1.0, gt=0.0)  # the sender looks for due deliveries this often

    @model_validator(mode="after")
    def _no_dev_secrets_in_production(self) -> Settings:
        if self.environment == "production":
            bad = default_secrets(self)
            if bad:
                raise ValueError("production settings refuse default or placeholder secrets: "
                                 + "; ".join(bad) + " (generate one with `openssl rand -hex 32`)")
        return self


# passwords this project's files ship as examples, and the stores' own defaults
KNOWN_DEFAULTS = {DEV_PEPPER, "minioadmin", "splatscan", "splatscan-secret", "splatscan-app-secret", "postgres",
                  "password", "secret", "changeme", "change-me"}


def _placeholder(value: str | None) -> bool:
    return value is not None and (value in KNOWN_DEFAULTS or "change-me" in value or "changeme" in value)


def default_secrets(settings: Settings) -> list[str]:
    """The settings that hold a default or placeholder secret (what production refuses)."""
    from sqlalchemy.engine import make_url

    bad = []
    if _placeholder(settings.api_key_pepper) or len(settings.api_key_pepper) < 16:
        bad.append("SPLATSCAN_API_KEY_PEPPER is a placeholder or shorter than 16 characters")
    if settings.storage.backend == "s3":
        if _placeholder(settings.storage.secret_key):
            bad.append("SPLATSCAN_STORAGE__SECRET_KEY is a default")
        if settings.storage.access_key == "minioadmin":
            bad.append("SPLATSCAN_STORAGE__ACCESS_KEY is MinIO's default root user (use the app's own user)")
    try:
        password = make_url(settings.database_url).password
    except Exception:
        password = None
    if _placeholder(password):
        bad.append("the password in SPLATSCAN_DATABASE_URL is a default")
    return bad


@lru_cache
def get_settings() -> Settings:
    return Settings()
