"""What a finished stage uploads and records, one publisher per kind: a stage's ``StageSpec``
names its kind (``publish``), and ``infra/worker.py`` calls ``PUBLISHERS[kind]`` with no branch
of its own. A publisher uploads (invisible until the stage ends) and returns the step that
records it, run inside the transaction that ends the stage; ``clear`` removes what an older run
of the stage left in the results before a rerun; ``changes_inventory``: the API processes drop
their cached "latest" inventory once it is published.

A new kind is one ``Publisher`` in ``PUBLISHERS`` (docs/CONVENTIONS.md)."""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sqlalchemy.orm import Session

from splatscan import inventory
from splatscan.infra import edits, layout, records, scanstore
from splatscan.infra.db import Scan
from splatscan.infra.scrub import scrub_paths
from splatscan.infra.storage import Storage, put_tree
from splatscan.stages import StageSpec

if TYPE_CHECKING:
    from splatscan.infra.worker import Begun

log = logging.getLogger(__name__)

Record = Callable[[Session], None]


@dataclass(frozen=True)
class Publication:
    """A finished run of a stage, as its publisher sees it."""

    storage: Storage
    begun: Begun
    job_id: str
    spec: StageSpec
    scan_root: Path
    out_root: Path
    staged: scanstore.StagedSet | None
    """The scan's changed files, uploaded and switched in by the worker's step."""
    summary: dict[str, Any]


@dataclass(frozen=True)
class Publisher:
    publish: Callable[[Publication], Record | None]
    clear: Callable[[Path], None] | None = None
    changes_inventory: bool = False


def _nothing(_: Publication) -> Record | None:
    """The scan's own files: the worker's staged switch is all there is."""
    return None


def _scan_flags(p: Publication) -> Record:
    scan_id, flag = p.begun.scan_id, p.spec.scan_flag
    if flag is None:
        raise ValueError(f"stage {p.spec.name} publishes scan_flags but names no scan_flag")

    def record(s: Session) -> None:
        setattr(s.get(Scan, scan_id), flag, True)
    return record


def _inventory(p: Publication) -> Record:
    from splatscan.scene import ScanDir

    scan_id = p.begun.scan_id
    scan_dir = ScanDir(p.scan_root)
    assets = inventory.read_inventory(p.out_root)
    thumbs = inventory.write_thumbnails(scan_dir, p.out_root, assets)
    prefix = layout.result_prefix(scan_id, p.job_id)
    put_tree(p.storage, prefix, p.out_root)
    files = p.staged.files if p.staged else scanstore.read_manifest(p.storage, scan_id)
    views = [(v, c.width, c.height, files.get(f"images/{c.image_name}") if c.image_name else None)
             for v, c in scan_dir.cameras.items()]

    def record(s: Session) -> None:
        records.replace_views(s, scan_id, views)
        records.replace_inventory(s, scan_id, p.job_id, assets,
                                  {i: f"{prefix}/thumbnails/{t.name}" for i, t in thumbs.items()})
        # the inspectors' corrections last: the scan's edits re-anchored onto the new job's assets
        changed = edits.correct_job(s, scan_id, p.job_id, p.out_root, p.scan_root)
        if changed is not None:
            log.info("job %s: the scan's edits re-applied to its inventory (%d assets changed)", p.job_id, changed)
    return record


def _evaluation(p: Publication) -> Record:
    scan_id, job_id = p.begun.scan_id, p.job_id
    put_tree(p.storage, layout.result_prefix(scan_id, job_id), p.out_root)
    summary = scrub_paths(p.summary)

    def record(s: Session) -> None:
        records.record_evaluation(s, scan_id, job_id, summary)
    return record


def register_dir() -> str:
    from splatscan.register.model import REGISTER_DIR

    return REGISTER_DIR


def _results_job(p: Publication) -> str:
    if p.begun.results_job is None:
        raise ValueError(f"stage {p.spec.name} of job {p.job_id} read no codebook result")
    return p.begun.results_job


def _clear_register(out_root: Path) -> None:
    """The register rewrites all it adds: none of an older run survives."""
    shutil.rmtree(out_root / register_dir(), ignore_errors=True)
    (out_root / "labels.npy").unlink(missing_ok=True)


def _register(p: Publication) -> Record:
    """The register belongs with the codebook result it read: upload what it added
    (``register/``, ``labels.npy``) under that result's prefix, and return the step recording
    its storeys, rooms and the assets' placements on that result's job. Objects an older
    register left there (crops of assets gone) and the exports the API built from it are
    deleted in that step."""
    from splatscan.register.model import read_register

    register = read_register(p.out_root)
    results_job, scan_id, reg_dir, storage = _results_job(p), p.begun.scan_id, register_dir(), p.storage
    prefix = layout.result_prefix(scan_id, results_job)
    added = {f.relative_to(p.out_root).as_posix() for f in (p.out_root / reg_dir).rglob("*") if f.is_file()}
    if (p.out_root / "labels.npy").is_file():
        added.add("labels.npy")
    put_tree(storage, prefix, p.out_root, only=added)
    crops = {a.id: f"{prefix}/{reg_dir}/{a.best_view.crop}" for a in register.assets
             if a.best_view is not None and a.best_view.crop and f"{reg_dir}/{a.best_view.crop}" in added}

    def record(s: Session) -> None:
        n = records.replace_register(s, scan_id, results_job, register, crops, register_job_id=p.job_id,
                                     token=p.begun.owner[:32])
        log.info("job %s: register of result %s: %d storeys, %d rooms, %d assets placed", p.job_id, results_job,
                 len(register.storeys), len(register.rooms), n)
        stale = [o.key for o in storage.list(f"{prefix}/{reg_dir}/") if o.key[len(prefix) + 1:] not in added]
        stale += [o.key for o in storage.list(layout.export_prefix(scan_id, results_job) + "/")]
        for key in stale:
            storage.delete(key)
    return record


def _clear_checks(out_root: Path) -> None:
    """The checks rewrite checks.json and checks/ whole."""
    from splatscan.checks.run import CHECKS_DIR, CHECKS_FILE

    shutil.rmtree(out_root / CHECKS_DIR, ignore_errors=True)
    (out_root / CHECKS_FILE).unlink(missing_ok=True)


def _checks(p: Publication) -> Record:
    """The checks belong with the registered result they read, as the register does: upload
    ``checks.json`` and ``checks/`` under that result's prefix and return the step recording
    the document on that result's job (deleting what an older checks run left under checks/)."""
    from splatscan.checks.run import CHECKS_DIR, CHECKS_FILE, read_checks

    doc = read_checks(p.out_root)
    results_job, scan_id, storage = _results_job(p), p.begun.scan_id, p.storage
    prefix = layout.result_prefix(scan_id, results_job)
    added = {f.relative_to(p.out_root).as_posix() for f in (p.out_root / CHECKS_DIR).rglob("*") if f.is_file()}
    added.add(CHECKS_FILE)
    put_tree(storage, prefix, p.out_root, only=added)

    def record(s: Session) -> None:
        records.replace_checks(s, scan_id, results_job, doc, checks_job_id=p.job_id)
        log.info("job %s: checks of result %s: %s", p.job_id, results_job, doc.get("summary"))
        stale = [o.key for o in storage.list(f"{prefix}/{CHECKS_DIR}/") if o.key[len(prefix) + 1:] not in added]
        for key in stale:
            storage.delete(key)
    return record


def _comparison(p: Publication) -> Record:
    """Upload ``comparisons/<id>/`` under the compared result's prefix and return the step that
    records the changes on the comparison and marks the result's assets (change, baseline id)."""
    from splatscan.compare.run import comparison_dir, read_changes

    begun = p.begun
    results_job = _results_job(p)
    cid = str(begun.params.get("comparison_id") or "")
    out = comparison_dir(p.out_root, cid)
    doc = read_changes(out)
    doc["base"] = {"scan_id": begun.params.get("baseline_scan_id"), "job_id": begun.params.get("baseline_job_id"),
                   "name": doc["base"].get("name")}  # the worker's local paths mean nothing elsewhere
    doc["new"] = {"scan_id": begun.scan_id, "job_id": results_job, "name": doc["new"].get("name")}
    added = {f.relative_to(p.out_root).as_posix() for f in out.rglob("*") if f.is_file()}
    put_tree(p.storage, layout.result_prefix(begun.scan_id, results_job), p.out_root, only=added)

    def record(s: Session) -> None:
        n = records.record_comparison(s, cid, begun.scan_id, results_job, doc, token=begun.owner[:32])
        log.info("comparison %s of scan %s: %s (%d assets marked)", cid, begun.scan_id, doc.get("summary"), n)
    return record


def _clear_design_check(out_root: Path) -> None:
    """The design check rewrites design/ whole."""
    from splatscan.design.keys import RESULT_DIR

    shutil.rmtree(out_root / RESULT_DIR, ignore_errors=True)


def _design_check(p: Publication) -> Record:
    """Upload ``design/`` (the check's JSON, CSV, plans and BCF) under the checked result's prefix
    and return the step that deletes what an older check left there (a BCF of a check that is
    no longer trusted, a plan of a storey no longer found)."""
    from splatscan.design.keys import RESULT_DIR

    results_job, scan_id, storage = _results_job(p), p.begun.scan_id, p.storage
    prefix = layout.result_prefix(scan_id, results_job)
    added = {f.relative_to(p.out_root).as_posix() for f in (p.out_root / RESULT_DIR).rglob("*") if f.is_file()}
    put_tree(storage, prefix, p.out_root, only=added)

    def record(s: Session) -> None:
        log.info("job %s: design check of result %s: %s", p.job_id, results_job, p.summary.get("summary"))
        stale = [o.key for o in storage.list(f"{prefix}/{RESULT_DIR}/") if o.key[len(prefix) + 1:] not in added]
        for key in stale:
            storage.delete(key)
    return record


PUBLISHERS: dict[str, Publisher] = {
    "scan": Publisher(_nothing),
    "scan_flags": Publisher(_scan_flags),
    "inventory": Publisher(_inventory, changes_inventory=True),
    "register": Publisher(_register, clear=_clear_register, changes_inventory=True),  # the assets' placements
    "checks": Publisher(_checks, clear=_clear_checks),
    "evaluation": Publisher(_evaluation),
    "comparison": Publisher(_comparison, changes_inventory=True),  # the held assets' changes
    "design_check": Publisher(_design_check, clear=_clear_design_check),
}


def publisher(spec: StageSpec) -> Publisher:
    """The publisher of ``spec``'s kind; a kind with none is a programming error, named."""
    try:
        return PUBLISHERS[spec.publish]
    except KeyError:
        raise ValueError(f"stage {spec.name} publishes '{spec.publish}', which has no publisher in "
                         f"splatscan.infra.publish (kinds: {', '.join(PUBLISHERS)})") from None
