"""One object-store interface: a local folder (embedded mode) or MinIO/S3 through ``minio``.

Objects are addressed by '/'-separated keys. Reads and writes stream (files are never read
into memory whole); ``put_tree``/``get_tree`` copy a directory under a key prefix."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, timedelta
from pathlib import Path
from typing import BinaryIO, Protocol, cast

from splatscan.errors import InputError

CHUNK = 1024 * 1024


class TransientStorageError(RuntimeError):
    """The object store did not answer (connection refused, timeout, 5xx): worth a retry."""


@dataclass(frozen=True)
class ObjectInfo:
    key: str
    size: int
    etag: str | None = None


def check_key(key: str) -> str:
    parts = key.split("/")
    if not key or key.startswith("/") or any(p in ("", ".", "..") for p in parts):
        raise InputError(f"object key '{key}' is not a relative path of plain segments")
    return key


class ReadStream(Protocol):
    """What ``put_stream`` reads from: any object with ``read(n) -> bytes`` (a file, a response, parts
    read one after the other)."""

    def read(self, size: int = -1, /) -> bytes: ...


class Storage(Protocol):
    def put_stream(self, key: str, stream: ReadStream, length: int = -1) -> None: ...
    def put_file(self, key: str, path: Path) -> None: ...
    def open(self, key: str) -> BinaryIO: ...
    def get_file(self, key: str, path: Path) -> None: ...
    def stat(self, key: str) -> ObjectInfo | None: ...
    def list(self, prefix: str) -> Iterator[ObjectInfo]: ...
    def delete(self, key: str) -> None: ...
    def delete_prefix(self, prefix: str) -> int: ...
    def presigned_post(self, key: str, expires_s: int, max_bytes: int) -> dict | None: ...


class LocalStorage:
    """Objects as files under ``root`` (key 'a/b.png' → root/a/b.png)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        return self.root / check_key(key)

    def put_stream(self, key: str, stream: ReadStream, length: int = -1) -> None:
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
        try:
            with open(tmp, "wb") as f:
                shutil.copyfileobj(stream, f, CHUNK)
        except BaseException:  # a stream that failed half-way leaves no temporary file
            tmp.unlink(missing_ok=True)
            raise
        tmp.replace(path)  # readers never see a half-written object

    def put_file(self, key: str, path: Path) -> None:
        with open(path, "rb") as f:
            self.put_stream(key, f)

    def open(self, key: str) -> BinaryIO:
        try:
            return open(self._path(key), "rb")
        except FileNotFoundError:
            raise KeyError(key) from None

    def get_file(self, key: str, path: Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with self.open(key) as src, open(path, "wb") as dst:
            shutil.copyfileobj(src, dst, CHUNK)

    def stat(self, key: str) -> ObjectInfo | None:
        p = self._path(key)
        return ObjectInfo(key, p.stat().st_size) if p.is_file() else None

    def list(self, prefix: str) -> Iterator[ObjectInfo]:
        base = self.root / prefix.rstrip("/") if prefix else self.root
        if not base.is_dir():
            return
        for p in sorted(base.rglob("*")):
            if p.is_file() and not p.name.startswith("."):
                yield ObjectInfo(p.relative_to(self.root).as_posix(), p.stat().st_size)

    def delete(self, key: str) -> None:
        self._path(key).unlink(missing_ok=True)

    def delete_prefix(self, prefix: str) -> int:
        n = 0
        for info in list(self.list(prefix)):
            self._path(info.key).unlink(missing_ok=True)
            n += 1
        return n

    def presigned_post(self, key: str, expires_s: int, max_bytes: int) -> dict | None:
        return None  # a folder has no URL; the API's streamed upload serves this backend


class S3Storage:
    """MinIO / S3 through the ``minio`` client. Uploads of unknown length go multipart."""

    PART = 16 * 1024 * 1024

    def __init__(self, endpoint: str, access_key: str, secret_key: str, bucket: str, *,
                 secure: bool = False, region: str | None = None, public_endpoint: str | None = None,
                 create_bucket: bool = True):
        from minio import Minio

        self.bucket = bucket
        import urllib3

        http = urllib3.PoolManager(timeout=urllib3.Timeout(connect=10, read=300), maxsize=16,
                                   retries=urllib3.Retry(total=3, backoff_factor=0.2,
                                                         status_forcelist=[500, 502, 503, 504]))
        self.client = Minio(endpoint, access_key=access_key, secret_key=secret_key, secure=secure,
                            region=region, http_client=http)
        self.public = (Minio(public_endpoint, access_key=access_key, secret_key=secret_key,
                             secure=secure, region=region or "us-east-1") if public_endpoint else self.client)
        if create_bucket:
            self._call(self._ensure_bucket)

    def _ensure_bucket(self) -> None:
        if not self.client.bucket_exists(self.bucket):
            self.client.make_bucket(self.bucket)

    @staticmethod
    def _call(fn, *args, **kwargs):
        import urllib3
        from minio.error import S3Error, ServerError

        try:
            return fn(*args, **kwargs)
        except (urllib3.exceptions.HTTPError, ServerError, ConnectionError, TimeoutError) as exc:
            raise TransientStorageError(f"object store unreachable: {exc}") from exc
        except S3Error as exc:
            if exc.code in ("NoSuchKey", "NoSuchObject"):
                raise KeyError(exc.object_name) from None
            raise

    def put_stream(self, key: str, stream: ReadStream, length: int = -1) -> None:
        self._call(self.client.put_object, self.bucket, check_key(key), stream, length,
                   part_size=self.PART if length < 0 else 0)

    def put_file(self, key: str, path: Path) -> None:
        self._call(self.client.fput_object, self.bucket, check_key(key), str(path))

    def open(self, key: str) -> BinaryIO:
        resp = self._call(self.client.get_object, self.bucket, check_key(key))
        # file-like enough for the callers (read, close, with, iteration), not an io class
        return cast(BinaryIO, _ReleasingStream(resp))

    def get_file(self, key: str, path: Path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._call(self.client.fget_object, self.bucket, check_key(key), str(path))

    def stat(self, key: str) -> ObjectInfo | None:
        from minio.error import S3Error

        try:
            st = self._call(self.client.stat_object, self.bucket, check_key(key))
        except (KeyError, S3Error):
            return None
        return ObjectInfo(key, st.size, st.etag)

    def list(self, prefix: str) -> Iterator[ObjectInfo]:
        prefix = prefix.rstrip("/") + "/" if prefix else ""
        objs = self._call(lambda: list(self.client.list_objects(self.bucket, prefix=prefix, recursive=True)))
        for o in sorted(objs, key=lambda o: o.object_name):
            yield ObjectInfo(o.object_name, o.size, o.etag)

    def delete(self, key: str) -> None:
        self._call(self.client.remove_object, self.bucket, check_key(key))

    def delete_prefix(self, prefix: str) -> int:
        from minio.deleteobjects import DeleteObject

        keys = [DeleteObject(o.key) for o in self.list(prefix)]
        if keys:
            errors = self._call(lambda: list(self.client.remove_objects(self.bucket, keys)))
            if errors:
                raise RuntimeError(f"could not delete {len(errors)} object(s) under {prefix}: {errors[0]}")
        return len(keys)

    def presigned_post(self, key: str, expires_s: int, max_bytes: int) -> dict | None:
        """A browser-style POST upload of exactly ``key``, at most ``max_bytes`` long: the
        store refuses a larger body (the size range is signed into the policy, which a
        pre-signed PUT cannot carry). Returns {"url", "fields"}: POST the fields and then the
        file as multipart/form-data."""
        from datetime import datetime

        from minio.datatypes import PostPolicy

        policy = PostPolicy(self.bucket, datetime.now(UTC) + timedelta(seconds=expires_s))
        policy.add_equals_condition("key", check_key(key))
        policy.add_content_length_range_condition(1, max_bytes)
        fields = self._call(self.public.presigned_post_policy, policy)
        base = self.public._base_url
        scheme = "https" if base.is_https else "http"
        return {"url": f"{scheme}://{base.host}/{self.bucket}", "fields": {**fields, "key": key}}


class _ReleasingStream:
    """A file-like wrapper over urllib3's response that releases the connection on close."""

    def __init__(self, resp):
        self._resp = resp

    def read(self, n: int = -1) -> bytes:
        return self._resp.read(None if n is None or n < 0 else n)

    def close(self) -> None:
        self._resp.close()
        self._resp.release_conn()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __iter__(self):
        while chunk := self.read(CHUNK):
            yield chunk


def put_tree(storage: Storage, prefix: str, root: Path, *, only: set[str] | None = None) -> int:
    """Upload every file under ``root`` to ``prefix/<relative path>`` (or just ``only``)."""
    n = 0
    for p in sorted(Path(root).rglob("*")):
        rel = p.relative_to(root).as_posix()
        if p.is_file() and (only is None or rel in only):
            storage.put_file(f"{prefix.rstrip('/')}/{rel}", p)
            n += 1
    return n


def get_tree(storage: Storage, prefix: str, root: Path, *, skip: tuple[str, ...] = ()) -> int:
    """Download every object under ``prefix`` into ``root``, skipping files already there with
    the same size (a worker's local copy of a scan is a cache) and those whose relative path
    starts with one of ``skip``."""
    prefix = prefix.rstrip("/") + "/"
    n = 0
    for info in storage.list(prefix):
        rel = info.key[len(prefix):]
        if skip and rel.startswith(skip):
            continue
        dst = Path(root) / check_key(rel)
        if dst.is_file() and dst.stat().st_size == info.size:
            continue
        storage.get_file(info.key, dst)
        n += 1
    return n


def make_storage(settings) -> Storage:
    s = settings.storage
    if s.backend == "local":
        return LocalStorage(s.root)
    return S3Storage(s.endpoint, s.access_key, s.secret_key, s.bucket, secure=s.secure,
                     region=s.region, public_endpoint=s.public_endpoint)
