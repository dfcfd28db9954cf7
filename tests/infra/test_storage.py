import hashlib
import io

import pytest

from splatscan.errors import InputError
from splatscan.infra.storage import LocalStorage, S3Storage, TransientStorageError, get_tree, put_tree


@pytest.fixture(params=["local", "s3"])
def storage(request, tmp_path):
    if request.param == "local":
        return LocalStorage(tmp_path / "objects")
    s = request.getfixturevalue("s3_settings")
    return S3Storage(s.endpoint, s.access_key, s.secret_key, s.bucket, region=s.region)


class Chunks(io.RawIOBase):
    """A stream of unknown length that is never materialised: n chunks of pseudo-random bytes."""

    def __init__(self, n: int, size: int = 1 << 20):
        self.left, self.size, self.sha = n, size, hashlib.sha256()

    def readable(self):
        return True

    def readinto(self, buf):
        if self.left == 0:
            return 0
        chunk = hashlib.sha512(str(self.left).encode()).digest() * (min(len(buf), self.size) // 64)
        self.left -= 1
        self.sha.update(chunk)
        buf[:len(chunk)] = chunk
        return len(chunk)


def test_round_trip_stat_list_delete(storage, tmp_path):
    storage.put_stream("a/b/c.txt", io.BytesIO(b"hello"), 5)
    assert storage.stat("a/b/c.txt").size == 5 and storage.stat("a/none") is None
    with storage.open("a/b/c.txt") as f:
        assert f.read() == b"hello"
    storage.get_file("a/b/c.txt", tmp_path / "x" / "c.txt")
    assert (tmp_path / "x" / "c.txt").read_bytes() == b"hello"
    storage.put_stream("a/d.bin", io.BytesIO(b"12"), 2)
    assert [o.key for o in storage.list("a")] == ["a/b/c.txt", "a/d.bin"]
    assert storage.delete_prefix("a/b") == 1
    assert [o.key for o in storage.list("a")] == ["a/d.bin"]
    with pytest.raises(KeyError):
        storage.open("a/b/c.txt")


def test_streamed_upload_of_unknown_length(storage, tmp_path):
    src = Chunks(3)  # 3 MiB, multipart on S3 when the part size is small
    if isinstance(storage, S3Storage):
        storage.PART = 5 * 1024 * 1024
    storage.put_stream("big/video.mp4", src)
    digest = hashlib.sha256()
    with storage.open("big/video.mp4") as f:
        while chunk := f.read(65536):
            digest.update(chunk)
    assert digest.hexdigest() == src.sha.hexdigest()
    assert storage.stat("big/video.mp4").size == 3 * (1 << 20)


def test_trees_and_unsafe_keys(storage, tmp_path):
    root = tmp_path / "tree"
    (root / "images").mkdir(parents=True)
    (root / "images" / "v0.png").write_bytes(b"png")
    (root / "scan.json").write_text("{}")
    assert put_tree(storage, "scans/1/scan", root) == 2
    assert get_tree(storage, "scans/1/scan", tmp_path / "copy") == 2
    assert get_tree(storage, "scans/1/scan", tmp_path / "copy") == 0  # cached: same sizes
    assert (tmp_path / "copy" / "images" / "v0.png").read_bytes() == b"png"
    for bad in ("../x", "/abs", "a//b", ""):
        with pytest.raises(InputError):
            storage.stat(bad) if isinstance(storage, LocalStorage) else storage.put_stream(bad, io.BytesIO(b""), 0)


def test_presigned_post_accepts_an_upload(s3_settings):
    import httpx

    s = s3_settings
    storage = S3Storage(s.endpoint, s.access_key, s.secret_key, s.bucket, region=s.region)
    post = storage.presigned_post("scans/9/source/video.mp4", 600, 1024)
    r = httpx.post(post["url"], data=post["fields"], files={"file": ("v.mp4", b"video-bytes")})
    assert r.status_code in (200, 201, 204), r.text
    assert storage.stat("scans/9/source/video.mp4").size == len(b"video-bytes")
    assert LocalStorage.presigned_post(None, "k", 1, 1) is None


def test_unreachable_endpoint_is_transient():
    with pytest.raises(TransientStorageError):
        S3Storage("127.0.0.1:9", "a", "b", "bucket", region="us-east-1")
