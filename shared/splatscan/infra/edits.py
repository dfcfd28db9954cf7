"""The inspectors' corrections in the service's database (docs/corrections.md): the scan's edit
log (``asset_edits``, the library's audited ``splatscan.corrections.Edit`` records in the order
they apply), and the corrected inventory written onto an inventory job's asset rows.

The rows of a job hold its corrected assets: ``sync_inventory`` makes them what
``splatscan.corrections.apply_edits`` says (labels, boxes, deletions, attributes; a merged-away
asset keeps its row and names the asset it went into; an added or split-off asset gets a row of its
own), records the edits that did not apply to the job (``edit_conflicts``) and the scan's counts.
``correct_job`` does it for a newly published job (the edits made on older jobs re-anchored onto
its assets); the API does it after every edit. Either changes the scan's ``register_token``, which
the API's held inventories and cached pages are keyed by."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session, selectinload

from splatscan.errors import SplatScanError
from splatscan.infra.db import Asset, AssetEdit, EditConflict, Observation, Scan, new_id

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Actor:
    """Who makes an edit: the API key's public id and name, and its organisation's name."""
    key_id: str
    key_name: str
    org_name: str

    @property
    def author(self) -> str:
        return f"{self.key_name or self.key_id}@{self.org_name}"


def scan_edits(session: Session, scan_id: str) -> list[Any]:
    """Every edit of the scan as the library's records, in the order they apply."""
    from splatscan.corrections import Edit

    rows = session.scalars(select(AssetEdit.edit).where(AssetEdit.scan_id == scan_id).order_by(AssetEdit.id))
    return [Edit.from_json(doc, f"asset_edits[{i}]") for i, doc in enumerate(rows)]


def has_edits(session: Session, scan_id: str) -> bool:
    return session.scalar(select(AssetEdit.id).where(AssetEdit.scan_id == scan_id).limit(1)) is not None


def record_edit(session: Session, scan_id: str, job_id: str, edit, actor: Actor) -> AssetEdit:
    """Append ``edit`` (a ``splatscan.corrections.Edit``) to the scan's log; a revert also marks
    the edit it undoes."""
    reverts = str(edit.payload.get("edit")) if edit.kind == "revert" else None
    ids = list(edit.asset_ids) or [s.id for s in edit.after[-1:]]
    ids += sorted({s.id for s in (*edit.before, *edit.after)} - set(ids))  # a split's piece, a revert's assets
    row = AssetEdit(edit_id=edit.id, scan_id=scan_id, job_id=job_id, object_id=ids[0] if ids else None,
                    asset_ids=ids, kind=edit.kind, edit=edit.to_json(), comment=edit.comment, key_id=actor.key_id,
                    key_name=actor.key_name, org_name=actor.org_name, reverts=reverts)
    session.add(row)
    if reverts is not None:
        target = session.scalar(select(AssetEdit).where(AssetEdit.scan_id == scan_id, AssetEdit.edit_id == reverts))
        if target is not None:
            target.reverted_by = edit.id
    session.flush()
    return row


def _values(c) -> dict[str, Any]:
    """The asset row's columns of a ``splatscan.corrections.CorrectedAsset``."""
    origin = "added" if getattr(c, "added", False) else "split" if getattr(c, "split_from", None) else None
    return {"label": c.label, "confidence": float(c.confidence), "label_scores": dict(c.label_scores or {}),
            "n_masks": int(c.n_masks), "n_gaussians": int(c.n_gaussians),
            "cx": float(c.center[0]), "cy": float(c.center[1]), "cz": float(c.center[2]),
            "min_x": float(c.bbox_min[0]), "min_y": float(c.bbox_min[1]), "min_z": float(c.bbox_min[2]),
            "max_x": float(c.bbox_max[0]), "max_y": float(c.bbox_max[1]), "max_z": float(c.bbox_max[2]),
            "deleted": bool(c.deleted), "edited": bool(c.edited), "attributes": dict(c.attributes or {}) or None,
            "merged_into": None, "origin": origin}


def _row_of(c) -> tuple:
    values = _values(c)
    return tuple(values[n] for n in _COLUMNS)


def _sightings(row: Asset) -> tuple:
    return tuple((o.view, (o.x, o.y, o.w, o.h), o.score, o.source) for o in row.observations)


def _set_row(row: Asset, c) -> bool:
    """Give ``row`` the corrected asset's state; whether anything changed."""
    changed = False
    for name, value in _values(c).items():
        if getattr(row, name) != value:
            setattr(row, name, value)
            changed = True
    wanted = tuple((s.view, tuple(float(v) for v in s.bbox), s.score, s.source) for s in c.sightings)
    if _sightings(row) != wanted:
        row.observations = [Observation(view=v, x=b[0], y=b[1], w=b[2], h=b[3], score=sc, source=src)
                            for v, b, sc, src in wanted]
        changed = True
    return changed


_COLUMNS = ("label", "confidence", "label_scores", "n_masks", "n_gaussians", "cx", "cy", "cz", "min_x", "min_y",
            "min_z", "max_x", "max_y", "max_z", "deleted", "edited", "attributes", "merged_into", "origin")


def sync_inventory(session: Session, scan_id: str, job_id: str, corrected) -> int:
    """Make job ``job_id``'s asset rows the corrected inventory ``corrected`` (a
    ``splatscan.corrections.Corrected``), record its conflicts on the job and the scan's counts,
    and give the scan a new ``register_token``. Only the rows that differ are loaded and
    written (their sightings with them). Returns the number of rows changed."""
    of_job = (Asset.job_id == job_id, Asset.scan_id == scan_id)
    current = {r[0]: tuple(r[1:]) for r in session.execute(
        select(Asset.object_id, *(getattr(Asset, n) for n in _COLUMNS)).where(*of_job))}
    wanted = {c.object_id: c for c in corrected.assets}
    differ = [oid for oid, c in wanted.items() if oid not in current or _row_of(c) != current[oid]]
    gone = [oid for oid in current if oid not in wanted]
    rows = {a.object_id: a for a in session.scalars(select(Asset).options(selectinload(Asset.observations)).where(
        *of_job, Asset.object_id.in_(differ + gone)))} if differ or gone else {}
    changed = 0
    for oid in differ:
        row = rows.get(oid)
        if row is None:
            row = Asset(scan_id=scan_id, job_id=job_id, object_id=oid)
            session.add(row)
        changed += _set_row(row, wanted[oid])
    for oid in gone:
        row, into = rows[oid], corrected.redirects.get(oid)
        if into is not None:  # merged away: answers 410 naming the asset it went into
            if row.merged_into != into:
                row.merged_into, row.edited = into, True
                changed += 1
        else:  # an asset an edit added, that edit since reverted
            session.delete(row)
            changed += 1
    record_conflicts(session, scan_id, job_id, corrected.conflicts)
    scan = session.get(Scan, scan_id)
    if scan is not None and scan.inventory_job_id == job_id:
        scan.corrected_assets = int(corrected.assets_corrected)
        scan.edit_conflicts = len(corrected.conflicts)
    if scan is not None:
        scan.register_token = new_id()
    session.flush()
    return changed


def record_conflicts(session: Session, scan_id: str, job_id: str, conflicts: Sequence[Any]) -> None:
    """The edits that did not apply to job ``job_id`` (replacing what was recorded for it)."""
    session.execute(delete(EditConflict).where(EditConflict.scan_id == scan_id, EditConflict.job_id == job_id))
    session.flush()
    known = set(session.scalars(select(AssetEdit.edit_id).where(AssetEdit.scan_id == scan_id)))
    session.add_all(EditConflict(scan_id=scan_id, job_id=job_id, edit_id=c.edit_id, reason=str(c.reason)[:32],
                                 detail=str(c.detail or c.reason)) for c in conflicts if c.edit_id in known)


def correct_job(session: Session, scan_id: str, job_id: str, result_dir: Path,
                scan_root: Path | None = None) -> int | None:
    """A newly published inventory job gets the scan's edits, re-anchored onto its assets (the
    conflicts recorded, none dropped); ``scan_root``: the scan, whose splat's centres the boxes
    of merged and split assets are refitted to. None when the scan has no edits. Under the scan's
    row lock, as an edit is made: an edit is applied to the job it was made on and re-anchored
    here, or made on this job, never neither."""
    from splatscan.infra.jobs import lock_scan

    lock_scan(session, scan_id)
    if not has_edits(session, scan_id):
        return None
    from splatscan.corrections import apply_edits, load_base
    from splatscan.scene import ScanDir

    scan = ScanDir(scan_root) if scan_root is not None else None
    means = scan.gaussians().means if scan is not None and scan.path_gaussians.is_file() else None
    edits = scan_edits(session, scan_id)
    try:
        corrected = apply_edits(load_base(result_dir, job=job_id, means=means), edits)
    except SplatScanError as exc:  # the library cannot apply them to this result at all: the inventory publishes
        # as the codebook found it and every edit is listed as a conflict of the job, none dropped
        log.error("scan %s: the edits could not be applied to job %s: %s", scan_id, job_id, exc)
        _all_conflicts(session, scan_id, job_id, edits, str(exc))
        return 0
    return sync_inventory(session, scan_id, job_id, corrected)


def _all_conflicts(session: Session, scan_id: str, job_id: str, edits: Sequence[Any], why: str) -> None:
    session.execute(delete(EditConflict).where(EditConflict.scan_id == scan_id, EditConflict.job_id == job_id))
    session.add_all(EditConflict(scan_id=scan_id, job_id=job_id, edit_id=e.id, reason="invalid",
                                 detail=f"the edits could not be applied to this job's result: {why}") for e in edits)
    scan = session.get(Scan, scan_id)
    if scan is not None:
        scan.edit_conflicts, scan.corrected_assets = len(edits), 0


def conflict_counts(session: Session, scan_id: str, job_id: str) -> int:
    return int(session.scalar(select(func.count()).select_from(EditConflict).where(
        EditConflict.scan_id == scan_id, EditConflict.job_id == job_id)) or 0)


# the stages that read the corrected inventory of the result they take (the evaluation measures
# the codebook itself against the ground truth, so it reads the result as the codebook wrote it)
READS_CORRECTED = frozenset({"register", "checks", "comparison", "design_check"})
_MATERIALISED = ("codebook.json", "object_gaussians.npz", "masks", "detections.json", "edits.json")


def last_edit(session: Session, scan_id: str) -> AssetEdit | None:
    return session.scalar(select(AssetEdit).where(AssetEdit.scan_id == scan_id).order_by(AssetEdit.id.desc())
                          .limit(1))


def register_stale(session: Session, scan_id: str, job_id: str) -> bool:
    """Whether job ``job_id``'s register predates the scan's latest edit (it lists the assets as
    they were then: ``corrected_results`` corrects it)."""
    from splatscan.infra.db import Register
    from splatscan.infra.watchdog import as_utc

    reg = session.scalar(select(Register).where(Register.scan_id == scan_id, Register.job_id == job_id))
    edit = last_edit(session, scan_id)
    return reg is not None and edit is not None and as_utc(edit.created_at) >= as_utc(reg.created_at)


def corrected_results(sessions, scan_id: str, job_id: str, scan_root: Path | None, result_dir: Path) -> Path:
    """``result_dir`` (job ``job_id``'s result), or, when the scan has edits, its corrected copy
    beside it (``splatscan.corrections.materialise``: codebook.json, object_gaussians.npz,
    masks/, detections.json with the edits applied; the rest of the result, the register and the
    checks, linked in unchanged), which a stage or an export then reads as its result folder. A
    register older than the latest edit is corrected there too (``correct_register``: deleted and
    merged-away assets out, labels as edited, moved and new assets placed by their boxes)."""
    import shutil

    with sessions() as s:
        edits = scan_edits(s, scan_id)
        stale = register_stale(s, scan_id, job_id)
    if not edits:
        return result_dir
    from splatscan.corrections import materialise

    corrected = result_dir.with_name(result_dir.name + ".corrected")
    tmp = result_dir.with_name(result_dir.name + ".corrected-tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    scan = scan_root if scan_root is not None and (scan_root / "scan.json").is_file() else None
    materialise(scan, result_dir, edits, tmp, job=job_id)
    _link_rest(result_dir, tmp)
    if stale and (tmp / "register" / "register.json").is_file():
        _correct_register(scan, result_dir, tmp, edits, job_id)
    shutil.rmtree(corrected, ignore_errors=True)
    tmp.rename(corrected)
    return corrected


def _link_rest(result_dir: Path, out: Path) -> None:
    """The result's files that materialise does not write, linked (else copied) into ``out``."""
    import os
    import shutil

    def link(src, dst):
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)

    for p in result_dir.iterdir():
        if p.name in _MATERIALISED:
            continue
        if p.is_dir():
            shutil.copytree(p, out / p.name, copy_function=link)
        else:
            link(p, out / p.name)


def _correct_register(scan_root: Path | None, result_dir: Path, out: Path, edits: Sequence[Any], job_id: str) -> None:
    from splatscan.corrections import apply_edits, correct_register, load_base
    from splatscan.register.model import read_register
    from splatscan.scene import ScanDir

    scan = ScanDir(scan_root) if scan_root is not None else None
    means = scan.gaussians().means if scan is not None and scan.path_gaussians.is_file() else None
    base = load_base(result_dir, job=job_id, means=means)
    path = out / "register" / "register.json"
    register = read_register(out)
    path.unlink()  # a link to the result's own file: written anew, not through the link
    correct_register(register, apply_edits(base, edits), base).write(out)
