"""The pipeline's stages, each declared once: what ``splatscan.pipeline`` calls, what a worker
fetches, clears before a rerun and publishes, when a scan directory already holds a stage's
outputs, and which queue carries it. ``pipeline.py``, ``infra/worker.py`` and
``infra/queue.py`` read these declarations and nothing else, so a new stage is its entry
module plus one ``StageSpec`` here (and a publish step in ``infra/worker.py`` when none of the
existing ones fits).

This module imports nothing heavy: the API reads it to name queues and validate job stages.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from splatscan.errors import InputError

Signature = Literal["source", "scan", "scan_out", "scan_out_no_params"]
Input = Literal["video", "scan", "results", "baseline"]
Clear = Literal["scan", "results"]
Publish = Literal["scan", "scan_flags", "inventory", "register", "checks", "evaluation", "comparison"]


@dataclass(frozen=True)
class StageSpec:
    name: str
    entry: str
    """``module:function``: the stage's single entry function."""
    params: str | None
    """Its frozen parameters dataclass, in the entry's module (None: it takes none)."""
    signature: Signature
    """How the entry is called: ``source`` fn(source, scan, params, progress); ``scan``
    fn(scan, params, progress); ``scan_out`` fn(scan, out, params, progress);
    ``scan_out_no_params`` fn(scan, out, progress)."""
    inputs: tuple[Input, ...]
    """What a worker downloads before running it: the uploaded ``video``, the ``scan``
    directory, the job's ``results`` directory, the ``baseline`` scan and its current result
    (the comparison stage: its params name the baseline scan)."""
    clears: tuple[Clear, ...]
    """What a redelivered task removes from the worker's cache first: the whole ``scan`` (a
    fresh ingestion), the job's ``results``. (Files a killed attempt left in the scan copy,
    such as unpublished masks, need no entry: fetching the ``scan`` input mirrors the
    store's set and removes them.)"""
    publish: Publish
    """What a finished run uploads and records: changed ``scan`` files; ``scan_flags`` as
    well sets the scan's has_reconstruction / has_masks; ``inventory`` uploads the results and
    replaces the scan's inventory; ``register`` uploads what the register added to the results and
    records rooms and asset placements; ``checks`` uploads checks.json and checks/ beside the
    register and records the rule outcomes; ``evaluation`` uploads the results and records metrics;
    ``comparison`` uploads ``comparisons/<id>/`` beside the compared result and records the changes
    on the comparison and its assets (docs/rescans.md)."""
    done: Callable[[Path], bool] | None
    """True when a scan directory already holds this stage's outputs (where ``splatscan run``
    resumes); None: the stage always runs."""
    queue: str
    """The Celery queue suffix of its workers (``<prefix>.<queue>``)."""
    scan_flag: str | None = None
    """With ``publish="scan_flags"``: the Scan column set to True once it succeeded."""


def _has_scan(root: Path) -> bool:
    return (root / "scan.json").is_file()


def _has_reconstruction(root: Path) -> bool:
    return (root / "gaussians.ply").is_file() and (root / "sparse" / "0").is_dir()


def _has_masks(root: Path) -> bool:
    return (root / "masks").is_dir() and any((root / "masks").rglob("*.json"))


SPECS: tuple[StageSpec, ...] = (
    StageSpec("ingestion", "splatscan.capture.ingest:run_ingestion", "IngestParams", "source",
              inputs=("video",), clears=("scan",), publish="scan", done=_has_scan, queue="ingestion"),
    StageSpec("reconstruction", "splatscan.reconstruct.run:run_reconstruction", "ReconstructParams", "scan",
              inputs=("scan",), clears=(), publish="scan_flags", done=_has_reconstruction, queue="reconstruction",
              scan_flag="has_reconstruction"),
    StageSpec("detection", "splatscan.detect.run:run_detection", "DetectParams", "scan",
              inputs=("scan",), clears=(), publish="scan_flags", done=_has_masks, queue="detection",
              scan_flag="has_masks"),
    StageSpec("codebook", "splatscan.codebook.build:run_codebook", "CodebookParams", "scan_out",
              inputs=("scan",), clears=("results",), publish="inventory", done=None, queue="codebook"),
    StageSpec("register", "splatscan.register.run:run_register", "RegisterParams", "scan_out",
              inputs=("scan", "results"), clears=(), publish="register", done=None, queue="register"),
    StageSpec("checks", "splatscan.checks.run:run_checks", "CheckParams", "scan_out",
              inputs=("scan", "results"), clears=(), publish="checks", done=None, queue="checks"),
    StageSpec("evaluation", "splatscan.evaluate.run:run_evaluation", None, "scan_out_no_params",
              inputs=("scan", "results"), clears=(), publish="evaluation", done=None, queue="evaluation"),
    # after evaluation, so no default chain runs it: POST /v1/scans/{id}/comparisons starts it alone
    StageSpec("compare", "splatscan.compare.run:run_comparison_stage", "CompareStageParams", "scan_out",
              inputs=("scan", "results", "baseline"), clears=(), publish="comparison", done=None,
              queue="compare"),
)
STAGES: tuple[str, ...] = tuple(s.name for s in SPECS)
_BY_NAME = {s.name: s for s in SPECS}


def spec(stage: str) -> StageSpec:
    """The declaration of ``stage``; an unknown name is refused with the list of stages."""
    try:
        return _BY_NAME[stage]
    except KeyError:
        raise InputError(f"unknown stage '{stage}'; stages are {', '.join(STAGES)}") from None
