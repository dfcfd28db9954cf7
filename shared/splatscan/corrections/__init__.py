"""Inspectors' corrections of an inventory: audited edit records (``splatscan-edits/1``), the
corrected inventory of a job with re-anchoring of edits made on another job, and corrected
result directories. See docs/corrections.md."""

from splatscan.corrections.apply import apply_edits
from splatscan.corrections.edits import (
    EDIT_KINDS,
    EDITS_FORMAT,
    AssetState,
    Edit,
    EditRequest,
    append_edit,
    edits_from_json,
    edits_to_json,
    parse_add,
    parse_merge,
    parse_patch,
    parse_revert,
    parse_split,
    read_edits,
    write_edits,
)
from splatscan.corrections.effect import effect_found
from splatscan.corrections.make import new_edit
from splatscan.corrections.materialise import materialise
from splatscan.corrections.register import correct_register
from splatscan.corrections.state import (
    AssetNotFound,
    AssetRedirected,
    Base,
    Conflict,
    Corrected,
    CorrectedAsset,
    EditRejected,
    load_base,
)

__all__ = [
    "EDITS_FORMAT",
    "EDIT_KINDS",
    "AssetNotFound",
    "AssetRedirected",
    "AssetState",
    "Base",
    "Conflict",
    "Corrected",
    "CorrectedAsset",
    "Edit",
    "correct_register",
    "EditRejected",
    "EditRequest",
    "append_edit",
    "apply_edits",
    "edits_from_json",
    "effect_found",
    "edits_to_json",
    "load_base",
    "materialise",
    "new_edit",
    "parse_add",
    "parse_merge",
    "parse_patch",
    "parse_revert",
    "parse_split",
    "read_edits",
    "write_edits",
]
