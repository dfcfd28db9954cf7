"""Receiving request bodies without holding them in memory: chunks go to a temporary file
(size limit enforced while reading, SHA-256 computed on the way), archives are unpacked
safely (no absolute paths, no '..', no links)."""

from __future__ import annotations

import gzip
import hashlib
import lzma
import os
import shutil
import tarfile
import tempfile
import zipfile
import zlib
from pathlib import Path

from fastapi import HTTPException, Request, status


async def receive_to_file(request: Request, limit: int, tmp_dir: Path | None = None) -> tuple[Path, int, str]:
    """Stream the body to a temporary file. Returns (path, bytes, sha256 hex). The caller
    deletes the file."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE,
                            f"body of {declared} bytes exceeds the {limit}-byte limit")
    if tmp_dir is not None:
        tmp_dir.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix="upload-", dir=tmp_dir)
    digest, n = hashlib.sha256(), 0
    try:
        with os.fdopen(fd, "wb") as f:
            async for chunk in request.stream():
                n += len(chunk)
                if n > limit:
                    raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE, f"body exceeds the {limit}-byte limit")
                digest.update(chunk)
                f.write(chunk)
    except BaseException:
        os.unlink(name)
        raise
    if n == 0:
        os.unlink(name)
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, "empty body: send the file as the request body")
    return Path(name), n, digest.hexdigest()


def check_checksum(expected: str | None, actual: str) -> None:
    if expected is not None and expected.lower() != actual:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT,
                            f"checksum mismatch: the body's SHA-256 is {actual}, the request said {expected}")


def _safe_member(name: str) -> bool:
    parts = Path(name).parts
    return bool(parts) and not Path(name).is_absolute() and ".." not in parts


def _check_unpacked_size(sizes: list[int], max_bytes: int, max_members: int) -> None:
    """413 before anything is unpacked when the archive would unpack to more than the limits
    (a decompression bomb: a small upload that unpacks to terabytes)."""
    if len(sizes) > max_members:
        raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE,
                            f"archive holds {len(sizes)} members; the limit is {max_members}")
    total = sum(sizes)
    if total > max_bytes:
        raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE,
                            f"archive unpacks to {total} bytes; the limit is {max_bytes} (uncompressed)")


def _extract_checked(tar: tarfile.TarFile, members: list, dest: Path) -> None:
    """Plain files and folders only (already checked to have safe relative paths), written
    with ordinary permissions, as ``filter="data"`` would."""
    for m in members:
        target = dest / m.name
        if m.isdir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        with tar.extractfile(m) as src, open(target, "wb") as out:
            shutil.copyfileobj(src, out, 1 << 20)


# what a damaged archive raises while it is read: a client's error (422), never a 500
DAMAGED = (tarfile.TarError, zipfile.BadZipFile, zlib.error, EOFError, gzip.BadGzipFile, lzma.LZMAError,
           UnicodeDecodeError)


def _clash(names: list[str], files: set[str]) -> str | None:
    """A path that is a file in the archive and also holds other members (a folder), or None."""
    for name in names:
        parts = Path(name).parts
        for i in range(1, len(parts)):
            parent = Path(*parts[:i]).as_posix()
            if parent in files:
                return parent
    return None


def extract_archive(archive: Path, dest: Path, *, max_bytes: int = 1 << 40, max_members: int = 200_000) -> Path:
    """Unpack a .tar / .tar.gz / .zip into ``dest``; returns the folder holding the content
    (the single top-level folder when the archive has one). Sizes are checked against the
    limits from the archive's headers before a byte is written (tar headers are exact; zip
    members are read up to their declared size only). A damaged archive (truncated, corrupt,
    a file that is also a folder) is a 422 naming what is wrong."""
    try:
        return _extract(archive, dest, max_bytes=max_bytes, max_members=max_members)
    except DAMAGED as exc:
        raise HTTPException(422, f"the archive is damaged or truncated ({type(exc).__name__}: "
                                 f"{str(exc)[:200]}); create it again and upload it whole") from None


def _extract(archive: Path, dest: Path, *, max_bytes: int, max_members: int) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    if zipfile.is_zipfile(archive):
        with zipfile.ZipFile(archive) as z:
            infos = z.infolist()
            bad = [i.filename for i in infos if not _safe_member(i.filename)]
            if bad:
                raise HTTPException(422, f"archive member '{bad[0]}' has an unsafe path")
            _check_unpacked_size([i.file_size for i in infos], max_bytes, max_members)
            _refuse_clash([i.filename.rstrip("/") for i in infos], {i.filename for i in infos if not i.is_dir()})
            z.extractall(dest)
    elif tarfile.is_tarfile(archive):
        with tarfile.open(archive) as t:
            members = []
            declared = 0
            for m in t:  # streamed: a bomb's member count or size is refused before the next header is read
                members.append(m)
                declared += m.size
                if len(members) > max_members or declared > max_bytes:
                    _check_unpacked_size([m.size for m in members], max_bytes, max_members)
            bad = [m.name for m in members if not _safe_member(m.name) or not (m.isfile() or m.isdir())]
            if bad:
                raise HTTPException(422, f"archive member '{bad[0]}' is not a plain file with a safe path")
            _check_unpacked_size([m.size for m in members], max_bytes, max_members)
            _refuse_clash([m.name for m in members], {Path(m.name).as_posix() for m in members if m.isfile()})
            if hasattr(tarfile, "data_filter"):
                t.extractall(dest, members=members, filter="data")
            else:  # Python < 3.11.4 (Debian bookworm's 3.11.2): the members were checked above
                _extract_checked(t, members, dest)
    else:
        raise HTTPException(422, "the body is not a .tar, .tar.gz or .zip archive")
    entries = [p for p in dest.iterdir() if not p.name.startswith(".")]
    if len(entries) == 1 and entries[0].is_dir():
        return entries[0]
    return dest


def _refuse_clash(names: list[str], files: set[str]) -> None:
    clash = _clash(names, files)
    if clash is not None:
        raise HTTPException(422, f"archive member '{clash[:200]}' is both a file and a folder in the archive")


def remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)
