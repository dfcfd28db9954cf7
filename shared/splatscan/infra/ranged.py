"""An object in the store read as a seekable file, in ranges, through a small block cache.

The ingestion stage decodes the uploaded video straight from the store with this (PyAV
opens any seekable file object): a worker's disk never holds the video, and its memory
holds at most ``cache_blocks`` blocks of it. The whole object's SHA-256 is computed on the
way: every block read in order from the start extends the hash, and ``sha256()`` reads
only what decoding skipped (an MP4's index at the end read first, say, is read in order
later anyway)."""

from __future__ import annotations

import hashlib
import io
from collections import OrderedDict
from pathlib import PurePosixPath
from typing import BinaryIO, cast

from splatscan.infra.storage import S3Storage, Storage

BLOCK = 8 * 1024 * 1024
CACHE_BLOCKS = 4


def read_range(storage: Storage, key: str, offset: int, length: int) -> bytes:
    """``length`` bytes of object ``key`` from ``offset`` (fewer at its end): an HTTP range
    request on S3, a seek on the local store."""
    if isinstance(storage, S3Storage):
        def get() -> bytes:
            resp = storage.client.get_object(storage.bucket, key, offset=offset, length=length)
            try:
                return resp.read()
            finally:
                resp.close()
                resp.release_conn()
        return storage._call(get)
    with storage.open(key) as f:  # the local store's objects are files
        f.seek(offset)
        return f.read(length)


class StoreVideo:
    """A video in the object store, as ingestion's ``VideoSource`` takes it: ``name`` (for
    messages and the scan's record), ``size`` and ``open()`` → a seekable file object. Kept
    counters: ``bytes_read`` from the store and ``requests``, for benchmarks."""

    def __init__(self, storage: Storage, key: str, size: int, *, block: int = BLOCK, cache_blocks: int = CACHE_BLOCKS):
        self.storage, self.key, self.size = storage, key, size
        self.name = PurePosixPath(key).name
        self.block, self.cache_blocks = block, max(1, cache_blocks)
        self._hash, self._hashed = hashlib.sha256(), 0
        self.bytes_read, self.requests = 0, 0

    def __str__(self) -> str:
        return self.key

    def open(self) -> BinaryIO:
        # a RangedFile: a seekable io.RawIOBase, the binary file object StreamedVideo.open() promises
        return cast(BinaryIO, RangedFile(self))

    def _fetch(self, index: int) -> bytes:
        start = index * self.block
        data = read_range(self.storage, self.key, start, min(self.block, self.size - start))
        self.bytes_read += len(data)
        self.requests += 1
        if start == self._hashed:  # the next bytes in order: the whole-file hash grows
            self._hash.update(data)
            self._hashed += len(data)
        return data

    def sha256(self) -> str:
        """The object's SHA-256: what was read in order during decoding, plus the rest now."""
        while self._hashed < self.size:
            if not self._fetch(self._hashed // self.block):
                raise OSError(f"{self.key}: the object ended at {self._hashed} bytes, expected {self.size}")
        return self._hash.hexdigest()


class RangedFile(io.RawIOBase):
    """A read-only, seekable view of a ``StoreVideo`` holding at most its ``cache_blocks``
    blocks in memory (least recently used dropped first)."""

    def __init__(self, video: StoreVideo):
        super().__init__()
        self.video, self.pos = video, 0
        self._blocks: OrderedDict[int, bytes] = OrderedDict()

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self.pos

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        base = {io.SEEK_SET: 0, io.SEEK_CUR: self.pos, io.SEEK_END: self.video.size}.get(whence)
        if base is None:
            raise ValueError(f"seek: whence {whence} is not 0, 1 or 2")
        if base + offset < 0:
            raise ValueError(f"seek: position {base + offset} is before the start")
        self.pos = base + offset
        return self.pos

    def _block(self, index: int) -> bytes:
        if index in self._blocks:
            self._blocks.move_to_end(index)
            return self._blocks[index]
        data = self.video._fetch(index)
        self._blocks[index] = data
        while len(self._blocks) > self.video.cache_blocks:
            self._blocks.popitem(last=False)
        return data

    def readinto(self, buffer) -> int:
        view = memoryview(buffer).cast("B")
        n, size, block = 0, self.video.size, self.video.block
        while n < len(view) and self.pos < size:
            index, within = divmod(self.pos, block)
            data = self._block(index)
            take = min(len(view) - n, len(data) - within)
            if take <= 0:
                break
            view[n:n + take] = data[within:within + take]
            n += take
            self.pos += take
        return n

    def close(self) -> None:
        self._blocks.clear()
        super().close()
