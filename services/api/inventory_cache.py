"""What an API process keeps of inventories: rendered asset-list pages (an inventory job's
assets never change, so a page is keyed by its job and query) and which job is each scan's
current inventory. The latter is trusted only while the process listens to the broker
(``revocations.listen``): a codebook job that publishes, a register that places a job's
assets, a comparison that marks them, or a deleted scan, is announced there and dropped here;
without the broker every request asks the database. Pages and held inventories are also keyed
by the scan's register token (``scans.register_token``), so a register publish or a recorded
comparison never leaves a stale one in use."""

from __future__ import annotations

import asyncio
from collections import OrderedDict

MISSING = object()


class InventoryCache:
    def __init__(self, max_bytes: int = 64 * 1024 * 1024, max_index_rows: int = 4_000_000):
        self.max_bytes, self.max_index_rows = max_bytes, max_index_rows
        self.listening = False
        self._indexes: OrderedDict[tuple, object] = OrderedDict()  # (scan, job) -> InventoryIndex
        self._index_rows = 0
        self._locks: dict[tuple, asyncio.Lock] = {}
        self._too_large: set[tuple] = set()
        self._current: dict[str, str | None] = {}
        self._generation: dict[str, int] = {}
        self._pages: OrderedDict[tuple, tuple[bytes, str, str | None]] = OrderedDict()  # body, etag, next URL
        self._bytes = 0

    def current_job(self, scan_id: str):
        """The scan's current (inventory job, register token) (each None: none), or MISSING when
        not known."""
        return self._current.get(scan_id, MISSING) if self.listening else MISSING

    def generation(self, scan_id: str) -> int:
        return self._generation.get(scan_id, 0)

    def set_current(self, scan_id: str, job_id, generation: int) -> None:
        """Remember what the database said, unless an announcement came in since it was asked."""
        if self.listening and self._generation.get(scan_id, 0) == generation:
            self._current[scan_id] = job_id

    def page(self, key: tuple) -> tuple[bytes, str, str | None] | None:
        hit = self._pages.get(key)
        if hit is not None:
            self._pages.move_to_end(key)
        return hit

    def put_page(self, key: tuple, body: bytes, etag: str, next_url: str | None = None) -> None:
        if len(body) > self.max_bytes // 16:
            return
        old = self._pages.pop(key, None)
        if old is not None:
            self._bytes -= len(old[0])
        self._pages[key] = (body, etag, next_url)
        self._bytes += len(body)
        while self._bytes > self.max_bytes:
            _, (b, *_) = self._pages.popitem(last=False)
            self._bytes -= len(b)

    def index(self, scan_id: str, job_id: str):
        hit = self._indexes.get((scan_id, job_id))
        if hit is not None:
            self._indexes.move_to_end((scan_id, job_id))
        return hit

    def too_large(self, scan_id: str, job_id: str) -> bool:
        return (scan_id, job_id) in self._too_large

    def loading(self, scan_id: str, job_id: str) -> asyncio.Lock:
        """One load per inventory at a time (concurrent first requests wait for it)."""
        return self._locks.setdefault((scan_id, job_id), asyncio.Lock())

    def put_index(self, scan_id: str, job_id: str, index) -> None:
        """Hold an inventory (a job's, so it never goes stale); the least recently used go
        when the process holds more than ``max_index_rows`` rows."""
        key = (scan_id, job_id)
        if index.size > self.max_index_rows // 4:
            self._too_large.add(key)
            return
        old = self._indexes.pop(key, None)  # one loaded before a register publish
        if old is not None:
            self._index_rows -= old.size
        self._indexes[key] = index
        self._index_rows += index.size
        while self._index_rows > self.max_index_rows:
            _, old = self._indexes.popitem(last=False)
            self._index_rows -= old.size
        self._locks.pop(key, None)

    def drop_scan(self, scan_id: str) -> None:
        """The scan's current inventory changed, or the scan is gone."""
        self._generation[scan_id] = self._generation.get(scan_id, 0) + 1
        self._current.pop(scan_id, None)
        for key in [k for k in self._pages if k[0] == scan_id]:
            self._bytes -= len(self._pages.pop(key)[0])
        for key in [k for k in self._indexes if k[0] == scan_id]:  # a deleted scan's
            self._index_rows -= self._indexes.pop(key).size

    def clear(self) -> None:
        for scan_id in list(self._current):
            self._generation[scan_id] = self._generation.get(scan_id, 0) + 1
        self._current.clear()
        self._pages.clear()
        self._bytes = 0
