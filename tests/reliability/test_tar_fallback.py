"""Archive imports on a Python without tarfile's extraction filters (Debian bookworm's
3.11.2, the base of the images built here): the checked members are unpacked by hand."""

import io
import tarfile

import pytest
from fastapi import HTTPException


def _archive(tmp_path, members):
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as t:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            t.addfile(info, io.BytesIO(data))
    path = tmp_path / "a.tar.gz"
    path.write_bytes(buf.getvalue())
    return path


def test_unpacking_without_extraction_filters(tmp_path, monkeypatch):
    from services.api.uploads import extract_archive

    monkeypatch.delattr(tarfile, "data_filter")
    root = extract_archive(_archive(tmp_path, [("scan/a/b.txt", b"hello"), ("scan/c.bin", b"\0" * 10)]),
                           tmp_path / "out")
    assert (root / "a" / "b.txt").read_bytes() == b"hello" and (root / "c.bin").stat().st_size == 10
    with pytest.raises(HTTPException):
        extract_archive(_archive(tmp_path, [("../evil", b"x")]), tmp_path / "out2")
    assert not (tmp_path / "evil").exists()
