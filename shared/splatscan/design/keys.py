"""Where a deployment keeps a scan's design model and a result's design check (object keys).

The design (``PUT /v1/scans/{id}/design``) lives beside the scan, outside its versioned files:
``scans/<scan>/design/model.ifc`` and its description ``scans/<scan>/design/design.json``
(what the upload's validation read). The check of a result lives in the result, as
``splatscan design-check`` writes it: ``<result prefix>/design/design_check.json`` and the
CSV, the plans and the BCF beside it."""

from __future__ import annotations

MODEL_NAME = "model.ifc"
DESCRIPTION_NAME = "design.json"
RESULT_DIR = "design"  # under a result directory or prefix (run.DESIGN_DIR)
DESCRIPTION_FORMAT = "splatscan-design-upload/1"


def design_prefix(scan_id: str) -> str:
    return f"scans/{scan_id}/design"


def model_key(scan_id: str) -> str:
    """The scan's design model (an IFC STEP file)."""
    return f"{design_prefix(scan_id)}/{MODEL_NAME}"


def description_key(scan_id: str) -> str:
    """What the upload read of the model (``DESCRIPTION_FORMAT``)."""
    return f"{design_prefix(scan_id)}/{DESCRIPTION_NAME}"


def check_key(result_prefix: str, name: str) -> str:
    """A file of the design check in a result: design_check.json / .csv / .bcf, design_plan_<storey>.png."""
    return f"{result_prefix}/{RESULT_DIR}/{name}"
