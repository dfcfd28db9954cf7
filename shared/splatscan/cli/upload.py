"""`splatscan upload`: send a scan's video through the resumable multipart protocol
(POST/GET /v1/scans/{id}/video/uploads, docs/service.md) — parts in parallel, each straight to
its pre-signed URL; interrupted, the same command again sends only the parts the store does
not hold (it asks the server, which asks the store)."""

from __future__ import annotations

import hashlib
import json
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import typer

from splatscan.cli.app import app
from splatscan.hashing import file_sha256

EXIT_OK, EXIT_RETRY, EXIT_INPUT, EXIT_REFUSED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
CHUNK = 1024 * 1024
ProgressHook = Callable[[int, int], None]  # (bytes stored + bytes of parts on the way, file size)


class UploadFailed(Exception):
    """The upload stopped; ``exit_code`` says whether running the command again helps."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


@dataclass
class UploadResult:
    upload_id: str
    key: str
    size: int
    sha256: str
    bytes_sent: int       # part bytes this run handed to the network (a part cut off counts too)
    parts_sent: int
    parts_already: int    # parts the store held when this run started
    seconds: float


def _state_path(state_dir: Path, server: str, scan_id: str, video: Path) -> Path:
    st = video.stat()
    ident = f"{server.rstrip('/')}|{scan_id}|{video.resolve()}|{st.st_size}|{st.st_mtime_ns}"
    return state_dir / f"{hashlib.sha256(ident.encode()).hexdigest()[:32]}.json"


class _Api:
    """The API calls of the protocol, with its errors turned into UploadFailed."""

    def __init__(self, http, server: str, key: str, scan_id: str):
        self.http, self.scan_id = http, scan_id
        self.base = f"{server.rstrip('/')}/v1/scans/{scan_id}/video/uploads"
        self.auth = {"Authorization": f"Bearer {key}"}

    def call(self, method: str, path: str = "", body: dict | None = None, *, missing_ok: bool = False):
        import httpx

        try:
            r = self.http.request(method, self.base + path, json=body, headers=self.auth)
        except httpx.HTTPError as exc:
            raise UploadFailed(f"the server did not answer ({type(exc).__name__}: {exc}); run the same command "
                               "again to resume", EXIT_RETRY) from None
        if missing_ok and r.status_code == 404:
            return None
        if r.status_code >= 500:
            raise UploadFailed(f"the server failed ({r.status_code}): {_detail(r)}; run the command again",
                               EXIT_RETRY)
        if r.status_code >= 400:
            raise UploadFailed(f"the server refused {method} {self.base + path} ({r.status_code}): {_detail(r)}",
                               EXIT_REFUSED)
        return r.json() if r.content else None


def _detail(response) -> str:
    try:
        return str(response.json().get("detail", response.text))[:500]
    except ValueError:
        return response.text[:500]


class _Sender:
    """PUTs parts to their URLs from worker threads, counting the bytes handed to the network."""

    def __init__(self, http, video: Path, progress: ProgressHook, total: int, start: int, retries: int):
        self.http, self.video, self.progress, self.total, self.retries = http, video, progress, total, retries
        self.lock, self.stop = threading.Lock(), threading.Event()
        self.sent, self.done, self.parts_sent = 0, start, 0
        self.in_flight = 0  # bytes of parts being sent (shown, not yet stored)

    def _chunks(self, offset: int, length: int, counted: list[int]):
        """The part's bytes from the file; ``counted[0]`` says how many went out (this attempt)."""
        with open(self.video, "rb") as f:
            f.seek(offset)
            left = length
            while left > 0:
                if self.stop.is_set():
                    raise UploadFailed("stopped", EXIT_INTERRUPTED)
                chunk = f.read(min(CHUNK, left))
                if not chunk:
                    raise UploadFailed(f"{self.video} got shorter while it was uploaded", EXIT_INPUT)
                left -= len(chunk)
                counted[0] += len(chunk)
                with self.lock:
                    self.sent += len(chunk)
                    self.in_flight += len(chunk)
                    shown = self.done + self.in_flight
                self.progress(shown, self.total)
                yield chunk

    def _settle(self, counted: list[int], stored: int) -> None:
        """An attempt ended: its bytes leave ``in_flight``; ``stored`` of them now count as done."""
        with self.lock:
            self.in_flight -= counted[0]
            self.done += stored
            self.parts_sent += 1 if stored else 0
            shown = self.done + self.in_flight
        counted[0] = 0
        if stored:
            self.progress(shown, self.total)

    def _md5(self, offset: int, length: int) -> str:
        """The part's Content-MD5: the store refuses a part damaged on the way (400 BadDigest)."""
        import base64

        digest = hashlib.md5(usedforsecurity=False)
        with open(self.video, "rb") as f:
            f.seek(offset)
            left = length
            while left > 0 and (chunk := f.read(min(CHUNK, left))):
                digest.update(chunk)
                left -= len(chunk)
        return base64.b64encode(digest.digest()).decode()

    def send(self, part: dict, part_size: int) -> None:
        import httpx

        offset, length = (part["number"] - 1) * part_size, part["size"]
        md5 = self._md5(offset, length)
        headers = {"Content-Length": str(length), "Content-MD5": md5}
        counted = [0]
        for attempt in range(self.retries + 1):
            try:
                r = self.http.request(part.get("method", "PUT"), part["url"],
                                      content=self._chunks(offset, length, counted), headers=headers)
            except httpx.HTTPError as exc:
                self._settle(counted, 0)
                if attempt == self.retries:
                    raise UploadFailed(f"part {part['number']}: the network failed ({type(exc).__name__}); run the "
                                       "same command again to resume", EXIT_RETRY) from None
                time.sleep(min(2 ** attempt, 10))
                continue
            ok = r.status_code < 300 and _etag_matches(r, md5)
            self._settle(counted, length if ok else 0)
            if ok:
                return
            if r.status_code < 300:  # stored, but not the bytes that were sent: send it again
                if attempt == self.retries:
                    raise UploadFailed(f"part {part['number']}: the store's ETag does not match the part's MD5 "
                                       f"after {self.retries + 1} tries", EXIT_RETRY)
                continue
            if r.status_code == 403:
                raise _StaleUrl()
            if r.status_code >= 500 and attempt < self.retries:
                time.sleep(min(2 ** attempt, 10))
                continue
            raise UploadFailed(f"part {part['number']}: the store refused it ({r.status_code}): {r.text[:300]}",
                               EXIT_RETRY if r.status_code >= 500 else EXIT_REFUSED)


def _etag_matches(response, content_md5: str) -> bool:
    """The store's ETag of a single part is its MD5 (S3, MinIO, the local store); a store that
    answers another form (encrypted buckets) or none is trusted with Content-MD5 alone."""
    import base64

    etag = response.headers.get("etag", "").strip('"').lower()
    if len(etag) != 32 or any(c not in "0123456789abcdef" for c in etag):
        return True
    return etag == base64.b64decode(content_md5).hex()


class _StaleUrl(Exception):
    """A part URL the store no longer accepts (expired): the next GET gives fresh ones."""


def _send_batch(sender: _Sender, parts: list[dict], part_size: int, parallel: int) -> None:
    """Send ``parts``; the first failure stops the rest (raised; a stale URL as _StaleUrl, for
    the caller to fetch fresh ones)."""
    sender.stop.clear()
    pool = ThreadPoolExecutor(max_workers=parallel)
    futures = [pool.submit(sender.send, p, part_size) for p in parts]
    try:
        finished, _ = wait(futures, return_when=FIRST_EXCEPTION)
        errors = [e for e in (f.exception() for f in finished) if e is not None]
        if errors:
            raise next((e for e in errors if not isinstance(e, _StaleUrl)), errors[0])
    except BaseException:
        sender.stop.set()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def upload_video(server: str, key: str, scan_id: str, video: Path, *, parallel: int = 4,
                 part_size: int | None = None, state_dir: Path | None = None,
                 progress: ProgressHook = lambda done, total: None, retries: int = 3,
                 timeout_s: float = 120.0) -> UploadResult:
    """Upload ``video`` as the scan's video, resuming the upload this command started before
    for the same file (its id is kept in ``state_dir``; what was sent is asked of the server)."""
    import httpx

    video = Path(video)
    if not video.is_file():
        raise UploadFailed(f"{video}: no such file", EXIT_INPUT)
    state_dir = Path(state_dir or Path.home() / ".cache" / "splatscan" / "uploads")
    state_file = _state_path(state_dir, server, scan_id, video)
    size, started = video.stat().st_size, time.monotonic()
    with httpx.Client(timeout=httpx.Timeout(timeout_s, connect=15.0)) as http:
        api = _Api(http, server, key, scan_id)
        state, sha256 = _resume_or_create(api, state_file, video, size, part_size)
        already = len(state["parts_done"])
        sender = _Sender(http, video, progress, size, sum(p["size"] for p in state["parts_done"]), retries)
        progress(sender.done, size)
        stale_batches = 0
        while state["parts"]:
            try:
                _send_batch(sender, state["parts"], state["part_size"], max(1, parallel))
            except _StaleUrl:
                stale_batches += 1
                if stale_batches > 3:
                    raise UploadFailed("the store keeps refusing the part URLs (403): check the server's clock "
                                       "and its public object-store endpoint", EXIT_REFUSED) from None
            state = api.call("GET", f"/{state['upload_id']}")
        done = api.call("POST", f"/{state['upload_id']}/complete")
    state_file.unlink(missing_ok=True)
    return UploadResult(state["upload_id"], done["key"], size, sha256, sender.sent, sender.parts_sent, already,
                        time.monotonic() - started)


def _resume_or_create(api: _Api, state_file: Path, video: Path, size: int, part_size: int | None):
    """The upload's state from the server: the one in ``state_file`` if the server still has
    it, else a new upload (the file's SHA-256 computed first, for ingestion to check)."""
    if state_file.is_file():
        saved = json.loads(state_file.read_text())
        state = api.call("GET", f"/{saved['upload_id']}", missing_ok=True)
        if state is not None:
            return state, saved["sha256"]
    sha256 = file_sha256(video)
    body = {"filename": video.name, "size": size, "sha256": sha256}
    if part_size:
        body["part_size"] = part_size
    state = api.call("POST", "", body)
    state_file.parent.mkdir(parents=True, exist_ok=True)
    state_file.write_text(json.dumps({"upload_id": state["upload_id"], "sha256": sha256}))
    return state, sha256


@app.command()
def upload(video: Path = typer.Argument(..., help="the 360° video file"),
           server: str = typer.Option(..., "--server", help="the API's base URL, e.g. http://127.0.0.1:8000"),
           key: str = typer.Option(..., "--key", envvar="SPLATSCAN_API_KEY", help="an API key (or SPLATSCAN_API_KEY)"),
           scan: str = typer.Option(..., "--scan", help="the scan's id"),
           parallel: int = typer.Option(4, "--parallel", min=1, max=32, help="parts sent at once"),
           part_size_mib: int = typer.Option(None, "--part-size-mib", min=5, help="MiB per part (default: the "
                                             "server's choice); fixed when the upload starts"),
           state_dir: Path = typer.Option(None, "--state-dir", help="where the upload ids of unfinished uploads "
                                          "are kept (default ~/.cache/splatscan/uploads)")) -> None:
    """Upload a scan's video in parts, resumable: after Ctrl-C or a dropped network the same
    command continues with the parts the store does not hold yet. Exit codes: 0 uploaded;
    1 network or server failure (run it again to resume); 2 bad input (no such file);
    3 refused by the server (key, scan, size limit, file type: running it again will not help);
    130 interrupted (run it again to resume)."""
    from rich.progress import BarColumn, DownloadColumn, Progress, TextColumn, TimeRemainingColumn, TransferSpeedColumn

    columns = (TextColumn("[bold]{task.description}"), BarColumn(), DownloadColumn(), TransferSpeedColumn(),
               TimeRemainingColumn())
    try:
        with Progress(*columns, transient=False) as bar:
            task = bar.add_task(video.name, total=video.stat().st_size if video.is_file() else None)
            result = upload_video(server, key, scan, video, parallel=parallel, state_dir=state_dir,
                                  part_size=part_size_mib * 1024 * 1024 if part_size_mib else None,
                                  progress=lambda done, total: bar.update(task, completed=done, total=total))
    except UploadFailed as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(exc.exit_code) from None
    except KeyboardInterrupt:
        typer.echo("interrupted: run the same command again to resume", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    typer.echo(f"uploaded {result.key}: {result.size} bytes, sha256 {result.sha256}; sent {result.bytes_sent} "
               f"bytes in {result.parts_sent} part(s) this run ({result.parts_already} already stored) in "
               f"{result.seconds:.1f} s")
