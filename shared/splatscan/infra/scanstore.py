"""A scan's files in the object store, switched as a whole: ``scans/<id>/manifest.json``
names the complete set (relative path → object key). A stage or an import uploads what it
changed under a fresh prefix (``scans/<id>/files/<token>/…``), then replaces the manifest in
one PUT. A crash before the switch leaves the old set untouched (its uploads are garbage the
next switch deletes); readers never see a mix of two versions.

Stores written before the manifest existed (objects under ``scans/<id>/scan/``) are read as
their listing; the first switch moves them under the manifest.

A worker's local copy of a scan is a cache keyed by object key (``.splatscan-fetched.json``):
a file is downloaded again when its key changed (same-size replacements included), and local
files the store's set no longer holds are removed."""

from __future__ import annotations

import json
import uuid
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from pathlib import Path

from splatscan.infra import layout
from splatscan.infra.storage import Storage, check_key

MANIFEST_FORMAT = "splatscan-manifest/1"
CACHE_INDEX = ".splatscan-fetched.json"


def new_token() -> str:
    return uuid.uuid4().hex


def read_manifest(storage: Storage, scan_id: str) -> dict[str, str]:
    """Relative path → object key of the scan's current files ({} for a scan with none)."""
    try:
        with storage.open(layout.manifest_key(scan_id)) as f:
            doc = json.loads(f.read())
    except KeyError:
        legacy = layout.scan_prefix(scan_id) + "/"
        return {o.key[len(legacy):]: o.key for o in storage.list(legacy)}
    if doc.get("format") != MANIFEST_FORMAT:
        raise ValueError(f"{layout.manifest_key(scan_id)}: format {doc.get('format')!r}, expected {MANIFEST_FORMAT}")
    return dict(doc["files"])


@dataclass
class StagedSet:
    """A new version of a scan's files, uploaded but not yet visible (``switch`` makes it so)."""
    scan_id: str
    token: str
    files: dict[str, str]                      # the complete new set
    previous: dict[str, str] = field(default_factory=dict)


def stage_files(storage: Storage, scan_id: str, root: Path, changed: set[str], *,
                removed: AbstractSet[str] = frozenset(), replace: bool = False, keep_prefixes: tuple[str, ...] = (),
                token: str | None = None) -> StagedSet:
    """Upload ``changed`` (paths relative to ``root``) under a fresh prefix and return the set
    the scan will have: the current one with ``changed`` replaced and ``removed`` dropped, or,
    with ``replace``, only ``changed`` plus the current files under ``keep_prefixes``."""
    token = token or new_token()
    previous = read_manifest(storage, scan_id)
    if replace:
        files = {k: v for k, v in previous.items() if k.startswith(keep_prefixes)} if keep_prefixes else {}
    else:
        files = {k: v for k, v in previous.items() if k not in removed}
    base = layout.files_prefix(scan_id, token)
    for rel in sorted(changed):
        key = f"{base}/{check_key(rel)}"
        storage.put_file(key, Path(root) / rel)
        files[rel] = key
    return StagedSet(scan_id, token, files, previous)


def switch(storage: Storage, staged: StagedSet) -> int:
    """Make ``staged`` the scan's set (one PUT), then delete every object of the scan's files
    the new set does not name (the old versions, and uploads of attempts that never switched).
    Returns how many objects were deleted."""
    import io

    body = json.dumps({"format": MANIFEST_FORMAT, "token": staged.token, "files": staged.files},
                      indent=0, sort_keys=True).encode()
    storage.put_stream(layout.manifest_key(staged.scan_id), io.BytesIO(body), len(body))
    keep = set(staged.files.values())
    stale = [o.key for prefix in (layout.files_root(staged.scan_id) + "/", layout.scan_prefix(staged.scan_id) + "/")
             for o in storage.list(prefix) if o.key not in keep]
    for key in stale:
        storage.delete(key)
    return len(stale)


def fetch(storage: Storage, scan_id: str, root: Path, *, under: str = "") -> int:
    """Mirror the scan's files (or those under ``under``) into ``root``: download what is
    missing or whose object key changed, remove what the set no longer holds. Returns the
    number of downloads."""
    root = Path(root)
    files = {k: v for k, v in read_manifest(storage, scan_id).items() if k.startswith(under)}
    index_path = root / CACHE_INDEX
    index = json.loads(index_path.read_text()) if index_path.is_file() else {}
    n = 0
    for rel, key in sorted(files.items()):
        dst = root / check_key(rel)
        if index.get(rel) == key and dst.is_file():
            continue
        storage.get_file(key, dst)
        index[rel] = key
        n += 1
    local = {p.relative_to(root).as_posix() for p in (root / under if under else root).rglob("*")
             if p.is_file()} if (root / under if under else root).is_dir() else set()
    for rel in local - set(files) - {CACHE_INDEX}:
        (root / rel).unlink()
        index.pop(rel, None)
    for rel in [r for r in index if r.startswith(under) and r not in files]:
        index.pop(rel)
    root.mkdir(parents=True, exist_ok=True)
    index_path.write_text(json.dumps(index))
    return n


def delete_all(storage: Storage, scan_id: str) -> int:
    """Every object of the scan's files and its manifest."""
    n = 0
    for prefix in (layout.files_root(scan_id), layout.scan_prefix(scan_id)):
        n += storage.delete_prefix(prefix)
    if storage.stat(layout.manifest_key(scan_id)) is not None:
        storage.delete(layout.manifest_key(scan_id))
        n += 1
    return n
