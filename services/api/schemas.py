"""Request and response bodies of /v1 (pydantic). Stems shared, suffixes say the role:
``ScanCreate`` in, ``ScanPublic`` out, ``ScansPublic`` a page."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from splatscan.errors import InputError
from splatscan.scene.scandir import validate_classes
from splatscan.stages import STAGES

Stage = Literal[STAGES]  # the stage names as splatscan.stages declares them


class ScanCreate(BaseModel):
    name: str = Field(min_length=1, max_length=256)
    classes: list[str] = Field(description="the target classes: non-empty, unique, each at most 64 characters")

    @field_validator("classes")
    @classmethod
    def _classes(cls, v: list[str]) -> list[str]:
        try:
            return validate_classes(v)
        except InputError as exc:
            raise ValueError(str(exc)) from None


class ScanPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: str
    name: str
    classes: list[str]
    video_bytes: int | None
    video_sha256: str | None
    has_reconstruction: bool
    has_masks: bool
    has_gt: bool
    inventory_job_id: str | None
    created_at: datetime


class ScansPublic(BaseModel):
    items: list[ScanPublic]


class UploadPublic(BaseModel):
    key: str
    bytes: int
    sha256: str


class UploadUrlPublic(BaseModel):
    url: str
    key: str
    expires_s: int
    method: str = "PUT"


class UploadComplete(BaseModel):
    sha256: str | None = Field(default=None, pattern="^[0-9a-f]{64}$",
                               description="when given, the uploaded object's checksum must match")


class ImportPublic(BaseModel):
    views: int
    gaussians: int
    masks: int
    has_gt: bool


class JobCreate(BaseModel):
    from_stage: Stage | None = Field(default=None, description="default: the first stage not yet done")
    to_stage: Stage | None = None
    params: dict[Stage, dict[str, Any]] = Field(default_factory=dict,
                                                description="per-stage parameter overrides")


class StageRunPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    stage: str
    status: str
    progress: float
    message: str
    attempts: int
    started_at: datetime | None
    finished_at: datetime | None
    duration_s: float | None
    summary: dict[str, Any]
    error: str | None


class JobPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: str
    scan_id: str
    status: str
    stages: list[str]
    params: dict[str, Any]
    error: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    stage_runs: list[StageRunPublic]
    reproducibility: dict[str, Any]


class JobsPublic(BaseModel):
    items: list[JobPublic]


class Box3D(BaseModel):
    min: tuple[float, float, float]
    max: tuple[float, float, float]


class AssetPublic(BaseModel):
    id: int = Field(description="the codebook object id, stable within the scan's result")
    label: str
    confidence: float
    center: tuple[float, float, float]
    box: Box3D
    n_gaussians: int


class AssetsPublic(BaseModel):
    items: list[AssetPublic]
    next_cursor: str | None = Field(description="pass as ?cursor= for the next page; null on the last")


class SightingPublic(BaseModel):
    view: str
    bbox: tuple[float, float, float, float] = Field(description="[x, y, w, h] in pixels")
    score: float | None
    source: Literal["mask", "render"]


class AssetDetail(AssetPublic):
    label_scores: dict[str, float]
    n_masks: int
    job_id: str
    views: list[SightingPublic]
    thumbnail_url: str | None


class LabelCount(BaseModel):
    label: str
    count: int


class InventorySummary(BaseModel):
    job_id: str | None
    total: int
    by_label: list[LabelCount]


class EvaluationPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    job_id: str
    metrics: dict[str, Any]
    created_at: datetime
