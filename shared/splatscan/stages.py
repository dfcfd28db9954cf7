"""The pipeline's stages, each declared once: what ``splatscan.pipeline`` calls, what a worker
fetches, clears before a rerun and publishes, what a scan needs before a job may start at it,
when a scan directory already holds a stage's outputs, which queue carries it and what its
worker asks of a machine. ``pipeline.py``, ``infra/jobs.py``, ``infra/worker.py``,
``infra/publish.py``, ``infra/queue.py`` and the deployment files (``docker-compose.yml``,
``deploy/worker-<stage>.yaml``, written by ``python -m splatscan.infra.deploy_files``) read
these declarations and nothing else, so a new stage is its entry module plus one ``StageSpec``
here (and a publisher in ``infra/publish.py`` when none of the existing kinds fits):
docs/CONVENTIONS.md.

This module imports nothing heavy: the API reads it to name queues and validate job stages.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

from splatscan.errors import InputError

Signature = Literal["source", "scan", "scan_out", "scan_out_no_params"]
Input = Literal["video", "scan", "results", "baseline", "design"]
Clear = Literal["scan", "results"]
Publish = Literal["scan", "scan_flags", "inventory", "register", "checks", "evaluation", "comparison",
                  "design_check"]
"""The publishers of ``splatscan.infra.publish`` (``PUBLISHERS``): one per kind."""


class ScanState(Protocol):
    """What ``Needs`` reads of a scan's record (``splatscan.infra.db.Scan``)."""

    video_key: str | None
    has_reconstruction: bool
    has_masks: bool
    inventory_job_id: str | None


@dataclass(frozen=True)
class Needs:
    """What a scan must hold before a job may start at the stage: ``met(scan)`` is true, else the
    job is refused with "the scan needs ``what``"."""

    met: Callable[[ScanState], object]
    what: str


@dataclass(frozen=True)
class Worker:
    """What the stage's worker asks of a machine; the deployment files are written from it."""

    about: str
    """One line for the deployment files' header: what the stage does and how long it takes."""
    cpu: int = 2
    memory_gib: int = 8
    gpu: bool = False
    """A CUDA image, one GPU and the GPU nodes' toleration."""
    max_replicas: int = 4
    """At most this many run at once (the Kubernetes ScaledJob's maxReplicaCount)."""
    models: bool = False
    """The detector's model weights mounted read-only at /models."""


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
    (the comparison stage: its params name the baseline scan), the scan's uploaded ``design``
    model (the design check: ``PUT /v1/scans/{id}/design``)."""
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
    on the comparison and its assets (docs/rescans.md); ``design_check`` uploads ``design/`` beside
    the register (docs/design-check.md)."""
    done: Callable[[Path], bool] | None
    """True when a scan directory already holds this stage's outputs (where ``splatscan run``
    resumes); None: the stage always runs."""
    queue: str
    """The Celery queue suffix of its workers (``<prefix>.<queue>``)."""
    needs: Needs
    """What the scan must hold for a job to start at this stage (``infra/jobs.py``)."""
    worker: Worker
    """Its worker's machine: ``splatscan worker --stage <name>`` in the compose and k8s files."""
    scan_flag: str | None = None
    """With ``publish="scan_flags"``: the Scan column set to True once it succeeded."""


def _has_scan(root: Path) -> bool:
    return (root / "scan.json").is_file()


def _has_reconstruction(root: Path) -> bool:
    return (root / "gaussians.ply").is_file() and (root / "sparse" / "0").is_dir()


def _has_masks(root: Path) -> bool:
    return (root / "masks").is_dir() and any((root / "masks").rglob("*.json"))


def _video(scan: ScanState) -> object:
    return scan.video_key


def _images(scan: ScanState) -> object:
    return scan.video_key or scan.has_reconstruction


def _reconstructed(scan: ScanState) -> object:
    return scan.has_reconstruction


def _masked(scan: ScanState) -> object:
    return scan.has_masks or scan.has_reconstruction


def _inventory(scan: ScanState) -> object:
    return scan.inventory_job_id


SPECS: tuple[StageSpec, ...] = (
    StageSpec("ingestion", "splatscan.capture.ingest:run_ingestion", "IngestParams", "source",
              inputs=("video",), clears=("scan",), publish="scan", done=_has_scan, queue="ingestion",
              needs=Needs(_video, "an uploaded video"),
              worker=Worker("the 360° video → frames → 8 perspective views per frame", memory_gib=4)),
    StageSpec("reconstruction", "splatscan.reconstruct.run:run_reconstruction", "ReconstructParams", "scan",
              inputs=("scan",), clears=(), publish="scan_flags", done=_has_reconstruction, queue="reconstruction",
              scan_flag="has_reconstruction", needs=Needs(_images, "a video or ingested images"),
              worker=Worker("SfM + 3D Gaussian Splatting training, hours on a large building", cpu=8, memory_gib=48,
                            gpu=True)),
    StageSpec("detection", "splatscan.detect.run:run_detection", "DetectParams", "scan",
              inputs=("scan",), clears=(), publish="scan_flags", done=_has_masks, queue="detection",
              scan_flag="has_masks",
              needs=Needs(_reconstructed, "a reconstruction (import one or start from ingestion)"),
              worker=Worker("OWLv2 + SAM masks for every view", cpu=4, memory_gib=24, gpu=True, models=True)),
    StageSpec("codebook", "splatscan.codebook.build:run_codebook", "CodebookParams", "scan_out",
              inputs=("scan",), clears=("results",), publish="inventory", done=None, queue="codebook",
              needs=Needs(_masked, "a reconstruction with masks"),
              worker=Worker("the 3D object codebook, tens of minutes", cpu=4, memory_gib=16, max_replicas=8)),
    StageSpec("register", "splatscan.register.run:run_register", "RegisterParams", "scan_out",
              inputs=("scan", "results"), clears=(), publish="register", done=None, queue="register",
              needs=Needs(_inventory, "a codebook result"),
              worker=Worker("storeys, rooms, asset placements, evidence crops; minutes")),
    StageSpec("checks", "splatscan.checks.run:run_checks", "CheckParams", "scan_out",
              inputs=("scan", "results"), clears=(), publish="checks", done=None, queue="checks",
              needs=Needs(_inventory, "a codebook result with a register"),
              worker=Worker("fire-safety rules on the register and the walkable floor; a minute or two", cpu=1,
                            memory_gib=4)),
    StageSpec("evaluation", "splatscan.evaluate.run:run_evaluation", None, "scan_out_no_params",
              inputs=("scan", "results"), clears=(), publish="evaluation", done=None, queue="evaluation",
              needs=Needs(_inventory, "a codebook result"),
              worker=Worker("metrics against ground truth", cpu=1, memory_gib=4, max_replicas=2)),
    # after evaluation, so no default chain runs it: POST /v1/scans/{id}/comparisons starts it alone
    StageSpec("compare", "splatscan.compare.run:run_comparison_stage", "CompareStageParams", "scan_out",
              inputs=("scan", "results", "baseline"), clears=(), publish="comparison", done=None,
              queue="compare", needs=Needs(_inventory, "a codebook result (and a baseline: POST …/comparisons)"),
              worker=Worker("a re-scan aligned to its baseline and its assets matched, docs/rescans.md; about a "
                            "minute")),
    # after the comparison: a job runs it alone, once a design model is uploaded (PUT …/design)
    StageSpec("design_check", "splatscan.design.stage:run_design_check_stage", "DesignStageParams", "scan_out",
              inputs=("scan", "results", "design"), clears=(), publish="design_check", done=None,
              queue="design_check", needs=Needs(_inventory, "a codebook result with a register"),
              worker=Worker("the scan against its IFC design model, docs/design-check.md; a minute or two", cpu=1,
                            memory_gib=4, max_replicas=2)),
)
STAGES: tuple[str, ...] = tuple(s.name for s in SPECS)
_BY_NAME = {s.name: s for s in SPECS}


def spec(stage: str) -> StageSpec:
    """The declaration of ``stage``; an unknown name is refused with the list of stages."""
    try:
        return _BY_NAME[stage]
    except KeyError:
        raise InputError(f"unknown stage '{stage}'; stages are {', '.join(STAGES)}") from None
