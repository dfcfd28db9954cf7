"""Resumable multipart uploads into the object store, one interface for both backends.

S3/MinIO: a native multipart upload; each part goes straight to the store through a
pre-signed ``PUT`` URL (``uploadId`` and ``partNumber`` signed into it), the store lists what
it holds and completes the object. Local folder (``splatscan serve``): parts are files under
``uploads/<scan>/<upload>/`` written by the API's part route, concatenated on completion.

An upload's own record (key, size, part size, expiry) is a small JSON object at
``uploads/<scan>/<upload>.json``; it is deleted when the upload completes or is aborted, and
``sweep_expired`` aborts the ones left past their expiry."""

from __future__ import annotations

import hashlib
import json
import math
import time
import uuid
from collections.abc import AsyncIterator, Iterator
from dataclasses import asdict, dataclass
from datetime import timedelta
from typing import BinaryIO

from splatscan.errors import InputError
from splatscan.infra.storage import CHUNK, LocalStorage, ObjectInfo, S3Storage, Storage, check_key

MIN_PART = 5 * 1024 * 1024          # S3's smallest part (all but the last)
MAX_PART = 5 * 1024**3              # S3's largest part
MAX_PARTS = 10_000                  # S3's most parts in one upload
DEFAULT_PART = 16 * 1024 * 1024
UPLOADS_PREFIX = "uploads"


@dataclass(frozen=True)
class UploadRecord:
    upload_id: str
    scan_id: str
    key: str
    filename: str
    size: int
    part_size: int
    sha256: str | None
    created_at: float
    expires_at: float
    store_upload_id: str | None = None  # S3's UploadId (None on the local store)

    @property
    def part_count(self) -> int:
        return max(1, math.ceil(self.size / self.part_size))

    def part_length(self, number: int) -> int:
        """The exact byte count of part ``number`` (1-based): the last one holds the rest."""
        if number < self.part_count:
            return self.part_size
        return self.size - self.part_size * (self.part_count - 1)


@dataclass(frozen=True)
class PartInfo:
    number: int
    size: int
    etag: str


def choose_part_size(size: int, requested: int | None, default: int = DEFAULT_PART) -> int:
    """The part size for a ``size``-byte upload: ``requested`` if it is within S3's rules,
    else ``default`` (the server's setting), grown until the upload needs at most 10 000 parts."""
    if size <= 0:
        raise InputError("size: must be at least 1 byte")
    if requested is not None:
        if not MIN_PART <= requested <= MAX_PART:
            raise InputError(f"part_size: {requested} bytes is outside S3's limits ({MIN_PART}–{MAX_PART}); "
                             "leave it out for the server's choice")
        if math.ceil(size / requested) > MAX_PARTS:
            raise InputError(f"part_size: {requested} bytes makes {math.ceil(size / requested)} parts; the limit "
                             f"is {MAX_PARTS}: use at least {math.ceil(size / MAX_PARTS)} bytes")
        return requested
    part = min(max(default, MIN_PART), MAX_PART)
    while math.ceil(size / part) > MAX_PARTS:
        part *= 2
    if part > MAX_PART:
        raise InputError(f"size: {size} bytes does not fit {MAX_PARTS} parts of at most {MAX_PART} bytes")
    return part


def record_key(scan_id: str, upload_id: str) -> str:
    return f"{UPLOADS_PREFIX}/{scan_id}/{upload_id}.json"


def _part_key(record: UploadRecord, number: int) -> str:
    return f"{UPLOADS_PREFIX}/{record.scan_id}/{record.upload_id}/part-{number:05d}"


def _write_record(storage: Storage, record: UploadRecord) -> None:
    import io

    body = json.dumps(asdict(record)).encode()
    storage.put_stream(record_key(record.scan_id, record.upload_id), io.BytesIO(body), len(body))


def read_record(storage: Storage, scan_id: str, upload_id: str) -> UploadRecord | None:
    """The upload's record, or None when there is none (unknown, completed or aborted)."""
    try:
        uuid.UUID(upload_id)
    except ValueError:
        return None
    try:
        with storage.open(record_key(scan_id, upload_id)) as f:
            return UploadRecord(**json.loads(f.read()))
    except KeyError:
        return None


def new_upload_id() -> str:
    return str(uuid.uuid4())


def create(storage: Storage, scan_id: str, key: str, filename: str, size: int, part_size: int,
           sha256: str | None, expiry_s: int, upload_id: str | None = None) -> UploadRecord:
    check_key(key)
    store_id = None
    if isinstance(storage, S3Storage):
        store_id = storage._call(storage.client._create_multipart_upload, storage.bucket, key, {})
    now = time.time()
    record = UploadRecord(upload_id or new_upload_id(), scan_id, key, filename, size, part_size, sha256, now,
                          now + expiry_s, store_id)
    _write_record(storage, record)
    return record


def presigned_part_url(storage: Storage, record: UploadRecord, number: int, expires_s: int) -> str | None:
    """A pre-signed PUT URL for one part (S3), or None where the API receives the part."""
    if not isinstance(storage, S3Storage):
        return None
    return storage._call(storage.public.get_presigned_url, "PUT", storage.bucket, record.key,
                         timedelta(seconds=expires_s),
                         extra_query_params={"uploadId": record.store_upload_id, "partNumber": str(number)})


def parts_done(storage: Storage, record: UploadRecord) -> list[PartInfo]:
    """The parts the store holds, by number (a part of the wrong length is left out: it is
    sent again)."""
    if isinstance(storage, S3Storage):
        found = _s3_parts(storage, record)
    else:
        found = [PartInfo(n, info.size, _local_etag(storage, record, n)) for n, info in _local_parts(storage, record)]
    return [p for p in sorted(found, key=lambda p: p.number)
            if 1 <= p.number <= record.part_count and p.size == record.part_length(p.number)]


def _s3_parts(storage: S3Storage, record: UploadRecord) -> list[PartInfo]:
    parts, marker = [], None
    while True:
        result = storage._call(storage.client._list_parts, storage.bucket, record.key, record.store_upload_id,
                               max_parts=1000, part_number_marker=marker)
        parts += [PartInfo(p.part_number, p.size, (p.etag or "").strip('"')) for p in result.parts]
        if not result.is_truncated:
            return parts
        marker = str(result.next_part_number_marker)


def _local_parts(storage: Storage, record: UploadRecord) -> Iterator[tuple[int, ObjectInfo]]:
    prefix = f"{UPLOADS_PREFIX}/{record.scan_id}/{record.upload_id}/"
    for info in storage.list(prefix):
        name = info.key[len(prefix):]
        if name.startswith("part-") and name[5:].isdigit() and not name.endswith(".md5"):
            yield int(name[5:]), info


def _local_etag(storage: Storage, record: UploadRecord, number: int) -> str:
    try:
        with storage.open(_part_key(record, number) + ".md5") as f:
            return f.read().decode().strip()
    except KeyError:
        return ""


async def receive_local_part(storage: LocalStorage, record: UploadRecord, number: int,
                             chunks: AsyncIterator[bytes], content_md5: str | None = None) -> PartInfo:
    """Store one part received by the API (local store), written as its chunks arrive (as the
    streamed video PUT is). Sending a part again replaces it atomically. Raises InputError when
    the bytes are not the part's exact length, or do not match ``content_md5`` (base64, as the
    Content-MD5 header and S3 have it); nothing is stored then."""
    import base64
    import io

    expected, n = record.part_length(number), 0
    digest = hashlib.md5(usedforsecurity=False)
    incoming = storage._path(f"{_part_key(record, number)}.incoming-{uuid.uuid4().hex}")  # senders never clash
    incoming.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(incoming, "wb") as f:
            async for chunk in chunks:
                n += len(chunk)
                if n > expected:
                    break
                digest.update(chunk)
                f.write(chunk)
        if n != expected:
            raise InputError(f"part {number}: {n if n <= expected else 'more than ' + str(expected)} bytes "
                             f"received, expected exactly {expected}")
        if content_md5 is not None and base64.b64encode(digest.digest()).decode() != content_md5.strip():
            raise InputError(f"part {number}: its bytes do not match the Content-MD5 header (damaged on the way); "
                             "send the part again")
    except BaseException:
        incoming.unlink(missing_ok=True)
        raise
    incoming.replace(storage._path(_part_key(record, number)))
    etag = digest.hexdigest()
    storage.put_stream(_part_key(record, number) + ".md5", io.BytesIO(etag.encode()))
    return PartInfo(number, expected, etag)


class MissingParts(InputError):
    """Completion asked for while parts are missing."""

    def __init__(self, missing: list[int]):
        shown = ", ".join(map(str, missing[:20])) + (" …" if len(missing) > 20 else "")
        super().__init__(f"{len(missing)} part(s) not uploaded yet: {shown}; GET the upload for their URLs")
        self.missing = missing


def complete(storage: Storage, record: UploadRecord) -> int:
    """Assemble the object at ``record.key`` from every part; returns its size. The upload's
    parts and record are removed."""
    done = parts_done(storage, record)
    missing = sorted(set(range(1, record.part_count + 1)) - {p.number for p in done})
    if missing:
        raise MissingParts(missing)
    if isinstance(storage, S3Storage):
        from minio.datatypes import Part

        storage._call(storage.client._complete_multipart_upload, storage.bucket, record.key,
                      record.store_upload_id, [Part(p.number, p.etag) for p in done])
    else:
        storage.put_stream(record.key, _Concatenated(storage, [_part_key(record, p.number) for p in done]))
        storage.delete_prefix(f"{UPLOADS_PREFIX}/{record.scan_id}/{record.upload_id}")
    storage.delete(record_key(record.scan_id, record.upload_id))
    return record.size


class _Concatenated:
    """The parts read one after the other, as one stream."""

    def __init__(self, storage: Storage, keys: list[str]):
        self.storage, self.keys = storage, list(keys)
        self.current: BinaryIO | None = None

    def read(self, size: int = -1) -> bytes:
        size = size if size and size > 0 else CHUNK
        while True:
            if self.current is None:
                if not self.keys:
                    return b""
                self.current = self.storage.open(self.keys.pop(0))
            chunk = self.current.read(size)
            if chunk:
                return chunk
            self.current.close()
            self.current = None


def abort(storage: Storage, record: UploadRecord) -> None:
    """Free the parts and forget the upload (sending it again is harmless)."""
    if isinstance(storage, S3Storage):
        from minio.error import S3Error

        try:
            storage._call(storage.client._abort_multipart_upload, storage.bucket, record.key, record.store_upload_id)
        except S3Error as exc:
            if exc.code != "NoSuchUpload":
                raise
    else:
        storage.delete_prefix(f"{UPLOADS_PREFIX}/{record.scan_id}/{record.upload_id}")
    storage.delete(record_key(record.scan_id, record.upload_id))


def sweep_expired(storage: Storage, now: float | None = None, scan_id: str | None = None) -> list[str]:
    """Abort every upload past its expiry (of one scan, or all); returns their ids."""
    now = time.time() if now is None else now
    prefix = f"{UPLOADS_PREFIX}/{scan_id}" if scan_id else UPLOADS_PREFIX
    swept = []
    for info in list(storage.list(prefix)):
        parts = info.key.split("/")
        if len(parts) != 3 or not parts[2].endswith(".json"):
            continue
        record = read_record(storage, parts[1], parts[2][:-5])
        if record is not None and record.expires_at <= now:
            abort(storage, record)
            swept.append(record.upload_id)
    return swept
