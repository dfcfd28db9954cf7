"""Request and response bodies of /v1 (pydantic). Stems shared, suffixes say the role:
``ScanCreate`` in, ``ScanPublic`` out, ``ScansPublic`` a page."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from splatscan.errors import InputError
from splatscan.infra.scrub import scrub, scrub_paths
from splatscan.scene.scandir import validate_classes
from splatscan.stages import STAGES

Stage = Literal[STAGES]  # the stage names as splatscan.stages declares them


class ScanCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")  # a misspelt field is an error, as on POST /v1/webhooks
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
    video_verified: bool = Field(True, description="whether the stored video's SHA-256 was checked against "
                                                   "video_sha256: at once for a streamed upload, by the "
                                                   "ingestion stage for a resumable or pre-signed one")
    has_reconstruction: bool
    has_masks: bool
    has_gt: bool
    inventory_job_id: str | None
    corrected_assets: int = Field(0, description="how many assets of the current inventory inspectors corrected "
                                                 "(docs/corrections.md)")
    edit_conflicts: int = Field(0, description="how many of the scan's edits did not apply to the current "
                                               "inventory (GET …/edits/conflicts)")
    created_at: datetime


class ScansPublic(BaseModel):
    items: list[ScanPublic]
    next_cursor: str | None = Field(description="pass as ?cursor= for the next page; null on the last")
    next: str | None = Field(description="the next page's URL (also in the Link header, rel=\"next\"); "
                                         "null on the last")
    total: int = Field(description="how many scans the organisation has, over all pages")


class UploadPublic(BaseModel):
    key: str
    bytes: int
    sha256: str | None = Field(description="the video's SHA-256: computed (streamed upload), or as claimed "
                                           "(pre-signed upload; null when none was given)")
    verified: bool = Field(True, description="false for a pre-signed upload: the ingestion stage checks the "
                                             "checksum while it reads the video, and fails on a mismatch")


class UploadUrlPublic(BaseModel):
    url: str
    fields: dict[str, str] = Field(description="form fields to send before the file (multipart/form-data)")
    key: str
    expires_s: int
    max_bytes: int = Field(description="the store refuses a larger file (signed into the upload policy)")
    method: str = "POST"


class UploadComplete(BaseModel):
    sha256: str | None = Field(default=None, pattern="^[0-9a-f]{64}$",
                               description="when given, the uploaded object's checksum must match")


class ImportPublic(BaseModel):
    views: int
    gaussians: int
    masks: int
    has_gt: bool


class JobCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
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

    # written by workers for the server's own files and logs: no server paths or host names
    # reach clients (splatscan/infra/scrub.py)
    _public = field_validator("message", "summary", "error", mode="after")(lambda v: scrub(v))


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

    _public = field_validator("error", "reproducibility", mode="after")(lambda v: scrub(v))


class JobsPublic(BaseModel):
    items: list[JobPublic]
    next_cursor: str | None = Field(description="pass as ?cursor= for the next page; null on the last")
    next: str | None = Field(description="the next page's URL (also in the Link header, rel=\"next\"); "
                                         "null on the last")
    total: int = Field(description="how many jobs the scan has, over all pages")


class Box3D(BaseModel):
    min: tuple[float, float, float]
    max: tuple[float, float, float]


class AssetPublic(BaseModel):
    id: int = Field(description="the codebook object id, stable within the scan's result")
    label: str
    confidence: float = Field(description="the mean detector score of the masks that make the asset, 0 to 1 (how "
                                          "sure the detector was, on average, each time it saw the asset)")
    center: tuple[float, float, float]
    box: Box3D
    n_gaussians: int


AssetChange = Literal["unchanged", "moved", "added", "relabelled", "unverified"]


class ChangeFields(BaseModel):
    """What the latest comparison of the asset's result with a baseline scan said of it
    (docs/rescans.md); both null until a comparison ran on the result."""
    change: AssetChange | None = Field(
        None, description="what the latest comparison with a baseline scan found (docs/rescans.md; unverified: "
                          "claimed added, but no baseline view saw the place); null: none ran")
    baseline_asset_id: int | None = Field(None, description="the baseline's asset id this asset carries forward "
                                                            "(null: added, or no comparison)")


class CorrectionFields(BaseModel):
    """What inspectors changed on the asset (docs/corrections.md)."""
    edited: bool = Field(False, description="an inspector's edit changed the asset (GET …/edits?asset=ID)")
    deleted: bool = Field(False, description="deleted by an inspector (listed only with ?include_deleted=true; "
                                             "PATCH {\"deleted\": false} restores it)")
    attributes: dict[str, str | float | int | bool] = Field(default_factory=dict,
                                                           description="the inspectors' fields (e.g. tag)")


class AssetListed(AssetPublic, ChangeFields, CorrectionFields):
    pass


class AssetsPublic(BaseModel):
    items: list[AssetListed]
    next_cursor: str | None = Field(description="pass as ?cursor= for the next page; null on the last")
    next: str | None = Field(None, description="the next page's URL (also in the Link header, rel=\"next\"); "
                                               "null on the last")
    total: int | None = Field(None, description="how many assets match the filters, over all pages (null when "
                                                "the inventory is too large to hold in the API process)")


class SightingPublic(BaseModel):
    view: str
    bbox: tuple[float, float, float, float] = Field(description="[x, y, w, h] in pixels")
    score: float | None
    source: str = Field(description="mask (an input mask relabelled to the asset), render (the codebook's rendered "
                                    "box) or an inspector's box (an added or split asset)")


class OrientedBoxPublic(BaseModel):
    center: tuple[float, float, float] = Field(description="building frame, metres")
    size: tuple[float, float, float] = Field(description="[length >= width, width, height], metres")
    yaw_deg: float = Field(description="the length axis from building x, in [0, 180)")


class Placement(BaseModel):
    """Where the register put an asset (docs/register.md); every field null until the register
    stage ran on the asset's result."""
    storey: str | None = Field(None, description="the storey whose floor-to-ceiling span holds the centre")
    room: str | None = Field(None, description="the room whose polygon holds the box's footprint centre "
                                               "(null: unassigned)")
    obox: OrientedBoxPublic | None = Field(None, description="gravity-aligned oriented box, building frame")
    global_id: str | None = Field(None, description="the IFC GlobalId the exports give the asset")
    room_position: tuple[float, float, float] | None = Field(
        None, description="the centre from the room polygon's lowest x, lowest y corner and the storey's floor")
    building_center: tuple[float, float, float] | None = Field(None, description="the centre in the building "
                                                                                 "frame (metres, z up)")


class AssetDetail(AssetPublic, Placement, ChangeFields, CorrectionFields):
    origin: Literal["added", "split"] | None = Field(None, description="null: detected; else made by an edit")
    label_scores: dict[str, float]
    n_masks: int
    score_aggregate: float = Field(description="the paper's object score c_O = ln(n_masks) x the confidence "
                                               "(0 for an asset of one mask; not a probability): what the "
                                               "codebook's object filter compares with tau_object")
    job_id: str
    views: list[SightingPublic]
    thumbnail_url: str | None
    evidence_url: str | None = Field(None, description="the register's proof of the asset (null: no register)")


class StoreyPublic(BaseModel):
    id: str
    index: int
    elevation: float = Field(description="the storey's floor height (building z, metres)")
    height: float = Field(description="floor to ceiling, metres")


class RoomPublic(BaseModel):
    id: str
    storey: str
    name: str
    polygon: list[tuple[float, float]] = Field(description="building x, y (metres), counter-clockwise, not closed")
    area_m2: float
    height: float
    n_assets: int


class RoomsPublic(BaseModel):
    job_id: str
    storeys: list[StoreyPublic]
    items: list[RoomPublic]
    unassigned: int = Field(description="how many assets the register placed in no room "
                                        "(GET …/assets?room=unassigned)")
    next_cursor: str | None = Field(description="pass as ?cursor= for the next page; null on the last")
    next: str | None = Field(None, description="the next page's URL (also in the Link header); null on the last")
    total: int = Field(description="how many rooms match, over all pages")


class RoomAsset(AssetPublic, Placement, ChangeFields, CorrectionFields):
    pass


class RoomDetail(RoomPublic):
    job_id: str
    assets: list[RoomAsset]


class RegisterSighting(BaseModel):
    view: str
    mask: int
    bbox: tuple[float, float, float, float] = Field(description="[x, y, w, h] in pixels")
    score: float


class BestViewPublic(RegisterSighting):
    crop_url: str | None = Field(description="the evidence crop (image/jpeg)")


class SourceFramePublic(BaseModel):
    frame: str
    index: int
    time_s: float | None
    equirect_px: tuple[float, float]
    panorama_size: tuple[int, int]


class EvidencePublic(BaseModel):
    id: int
    job_id: str
    global_id: str | None
    best_view: BestViewPublic | None
    sightings: list[RegisterSighting]
    source_frame: SourceFramePublic | None = Field(description="the 360° source frame of the best view "
                                                               "(null for perspective captures)")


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

    # metrics.json names the worker's copies of the scan and the result, and its plots' files
    _public = field_validator("metrics", mode="after")(lambda v: scrub_paths(v))


class InventoryJob(BaseModel):
    job_id: str
    finished_at: datetime | None
    current: bool


class InventoriesPublic(BaseModel):
    items: list[InventoryJob]


class FieldProblem(BaseModel):
    location: str = Field(description="body, query, path or header")
    name: str = Field(description="the field, dotted (e.g. params.codebook.tau_overlap)")
    message: str


class Problem(BaseModel):
    """An error, as RFC 9457 problem details (application/problem+json)."""
    type: str = Field(description="a URI naming the kind of problem (https://splatscan.dev/problems/…)")
    title: str = Field(description="the HTTP status phrase")
    status: int
    detail: str = Field(description="what went wrong, for a person")
    instance: str | None = Field(default=None, description="the request path")
    errors: list[FieldProblem] | None = Field(default=None, description="with 422: each invalid field")
    merged_into: int | None = Field(default=None, description="with 410 for an asset: the asset it was merged into "
                                                            "(docs/corrections.md)")


# -- the inspectors' corrections (docs/corrections.md) ---------------------------------------------

class Box3DEdit(BaseModel):
    model_config = ConfigDict(extra="forbid")
    bbox_min: tuple[float, float, float] | None = None
    bbox_max: tuple[float, float, float] | None = None
    center: tuple[float, float, float] | None = Field(None, description="alone: moves the box")


Attributes = dict[str, str | float | int | bool | None]


class AssetPatch(BaseModel):
    """Any of label, deleted, box, attributes (applied in that order, one edit each)."""
    model_config = ConfigDict(extra="forbid")
    label: str | None = Field(None, description="one of the scan's classes")
    deleted: bool | None = Field(None, description="true deletes the asset, false restores it")
    box: Box3DEdit | None = Field(None, description="the asset's 3D box (scan frame, metres)")
    attributes: Attributes | None = Field(None, description="fields to set; null removes one")
    comment: str | None = Field(None, max_length=2000, description="why (kept in the edit log)")


PixelBox = tuple[float, float, float, float]


class AssetAdd(BaseModel):
    """``label``, ``view`` and ``box`` or ``mask`` (with a mask and no box, the box is the mask's bounds)."""
    model_config = ConfigDict(extra="forbid")
    label: str = Field(description="one of the scan's classes")
    view: str = Field(description="the view the box is drawn on (GET …/views)")
    box: PixelBox | None = Field(None, description="[x, y, w, h] in that view's pixels")
    mask: MaskRle | None = Field(None, description="instead of (or besides) box: the object's outline, a COCO RLE "
                                                   "of the view's size")
    comment: str | None = Field(None, max_length=2000)


class AssetMerge(BaseModel):
    model_config = ConfigDict(extra="forbid")
    asset_ids: list[int] = Field(description="two or more assets; the smallest id is kept, the others answer 410")
    comment: str | None = Field(None, max_length=2000)


class MaskRle(BaseModel):
    size: tuple[int, int] = Field(description="[height, width] of the view")
    counts: str = Field(description="COCO compressed run-length counts")


class AssetSplit(BaseModel):
    """``view`` and either ``box`` or ``mask``: the part of the asset under it becomes an asset of its own."""
    model_config = ConfigDict(extra="forbid")
    view: str = Field(description="the view the region is drawn on")
    box: PixelBox | None = Field(None, description="[x, y, w, h] in that view's pixels")
    mask: MaskRle | None = Field(None, description="instead of box: a COCO RLE mask of the view's size")
    comment: str | None = Field(None, max_length=2000)


class EditRevert(BaseModel):
    model_config = ConfigDict(extra="forbid")
    comment: str | None = Field(None, max_length=2000)


class AssetStatePublic(BaseModel):
    id: int
    label: str
    deleted: bool
    bbox_min: tuple[float, float, float]
    bbox_max: tuple[float, float, float]
    center: tuple[float, float, float]
    attributes: dict[str, Any]


class EditAuthor(BaseModel):
    key_id: str = Field(description="the API key's public id")
    key_name: str
    org: str


class EditPublic(BaseModel):
    id: str = Field(description="the edit's id (POST …/edits/{id}/revert)")
    kind: Literal["relabel", "delete", "restore", "box", "attributes", "merge", "split", "add", "revert"]
    asset_ids: list[int] = Field(description="the assets it names, as ids of the job it was made on")
    job_id: str = Field(description="the inventory job it was made on")
    payload: dict[str, Any] = Field(description="what was asked (e.g. {\"label\": \"door\"})")
    before: list[AssetStatePublic]
    after: list[AssetStatePublic]
    comment: str | None
    author: EditAuthor
    created_at: datetime
    reverts: str | None = Field(None, description="the edit this one undoes")
    reverted_by: str | None = Field(None, description="the edit that undid this one")


class EditsPublic(BaseModel):
    items: list[EditPublic]
    next_cursor: str | None = Field(description="pass as ?cursor= for the next page; null on the last")
    next: str | None = Field(None, description="the next page's URL (also in the Link header); null on the last")
    total: int = Field(description="how many edits match, over all pages")
    conflicts: int = Field(description="how many of the scan's edits did not apply to the current inventory")


class ConflictPublic(BaseModel):
    edit: EditPublic
    job_id: str = Field(description="the inventory job the edit did not apply to")
    reason: str = Field(description="not_found | ambiguous | already | redirected | reverted_target | invalid")
    detail: str


class ConflictsPublic(BaseModel):
    job_id: str | None
    items: list[ConflictPublic]
