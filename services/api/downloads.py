"""Download responses: RFC 6266 ``Content-Disposition`` (any file name, ASCII fallback plus
``filename*``), strong ETags with ``If-None-Match`` → 304, the caching an immutable inventory
allows, and archives streamed as they are built (bounded memory)."""

from __future__ import annotations

import hashlib
import queue
import re
import tarfile
import threading
import unicodedata
from collections.abc import Iterable, Iterator
from urllib.parse import quote

from fastapi import Request
from fastapi.responses import Response

IMMUTABLE = "private, max-age=31536000, immutable"  # a named job's inventory never changes
REVALIDATE = "private, no-cache"                    # "the latest": ask again, a 304 is cheap


def content_disposition(filename: str) -> str:
    """``attachment`` with an ASCII ``filename`` (accents folded, the rest '_') and the exact
    name as UTF-8 in ``filename*`` (RFC 6266 / 8187)."""
    folded = unicodedata.normalize("NFKD", filename).encode("ascii", "ignore").decode()
    ascii_name = re.sub(r'[^A-Za-z0-9._ -]', "_", folded).strip() or "download"
    return f"attachment; filename=\"{ascii_name}\"; filename*=UTF-8''{quote(filename, safe='')}"


def etag_of(body: bytes) -> str:
    return '"' + hashlib.blake2b(body, digest_size=16).hexdigest() + '"'


def _matches(request: Request, etag: str) -> bool:
    header = request.headers.get("if-none-match")
    if not header:
        return False
    return header.strip() == "*" or etag in [t.strip().removeprefix("W/") for t in header.split(",")]


def cached(request: Request, body: bytes, media_type: str, *, immutable: bool,
           headers: dict[str, str] | None = None, etag: str | None = None) -> Response:
    """``body`` with a strong ETag (``etag`` when the caller knows it), or 304 when the client
    holds it already."""
    etag = etag or etag_of(body)
    hdrs = {"ETag": etag, "Cache-Control": IMMUTABLE if immutable else REVALIDATE, **(headers or {})}
    if _matches(request, etag):
        return Response(status_code=304, headers={k: v for k, v in hdrs.items() if k != "Content-Disposition"})
    return Response(body, media_type=media_type, headers=hdrs)


class _Pipe:
    """A file-like sink that hands what is written to a bounded queue (the response reads it)."""

    def __init__(self, q: queue.Queue):
        self.q = q

    def write(self, data: bytes) -> int:
        if data:
            self.q.put(bytes(data))
        return len(data)

    def flush(self) -> None:
        pass


def stream_tar_gz(members: Iterable[tuple[str, int, object]], chunk_queue: int = 16) -> Iterator[bytes]:
    """A .tar.gz of ``members`` — (archive name, size, opener returning a readable) — produced
    on a thread while the client reads: at most ``chunk_queue`` pieces in memory."""
    q: queue.Queue = queue.Queue(maxsize=chunk_queue)
    done = object()
    failure: list[BaseException] = []

    def produce():
        try:
            with tarfile.open(fileobj=_Pipe(q), mode="w|gz") as tar:
                for name, size, opener in members:
                    info = tarfile.TarInfo(name)
                    info.size = size
                    with opener() as f:
                        tar.addfile(info, f)
        except BaseException as exc:  # surfaced to the reader: the download is cut, not silently short
            failure.append(exc)
        finally:
            q.put(done)

    threading.Thread(target=produce, name="tar-stream", daemon=True).start()
    while (piece := q.get()) is not done:
        yield piece
    if failure:
        raise failure[0]
