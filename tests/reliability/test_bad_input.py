"""Bad input: each answered with a 4xx whose message says what is wrong, nothing stored
half-way, and another organisation's / another scan's data untouched."""

from __future__ import annotations

import dataclasses
import io
import json
import tarfile
import uuid
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from fixtures import RecordingEnqueuer
from stack import tar_gz

W = 64  # video frames W x W/2


def _video(path: Path, w: int, h: int, n: int = 4) -> bytes:
    from splatscan.capture.synthetic_video import write_video

    rng = np.random.default_rng(0)
    write_video([rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)], path, fps=3.0)
    return path.read_bytes()


@pytest.fixture
def client(settings, sessions):
    from services.api.app import create_app

    app = create_app(settings, enqueuer=RecordingEnqueuer(), sessions=sessions)
    return TestClient(app), app


def _scan(client, auth, name="s", classes=("door", "window", "fire extinguisher")) -> str:
    r = client.post("/v1/scans", json={"name": name, "classes": list(classes)}, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _stored(app, sid) -> list[str]:
    return [o.key for o in app.state.storage.list(f"scans/{sid}")]


# -- videos -------------------------------------------------------------------------------------

def test_bad_videos_are_refused_before_anything_is_stored(client, auth, tmp_path, settings):
    client, app = client
    good = _video(tmp_path / "good.mp4", W, W // 2)
    other = _scan(client, auth, "other")
    assert client.put(f"/v1/scans/{other}/video", content=good, headers=auth).status_code == 200
    other_before = (client.get(f"/v1/scans/{other}", headers=auth).json(), _stored(app, other))
    cases = {
        "truncated": (good[: len(good) * 6 // 10], 422, "not a readable video"),
        "not a video": (b"this is a text file, not an MP4\n" * 50, 422, "not a readable video"),
        "wrong aspect ratio": (_video(tmp_path / "4x3.mp4", W, 48), 422, "not a 2:1 equirectangular"),
        "empty": (b"", 422, "empty body"),
        "oversized": (b"\0" * (settings.max_upload_bytes + 1), 413, "limit"),
    }
    for name, (body, code, words) in cases.items():
        sid = _scan(client, auth, name)
        r = client.put(f"/v1/scans/{sid}/video", params={"filename": "flight.mp4"}, content=body, headers=auth)
        assert r.status_code == code, (name, r.status_code, r.text)
        detail = r.json()["detail"]
        assert words in detail, (name, detail)
        assert "/tmp" not in detail and "upload-" not in detail, f"{name}: the message leaks a server path: {detail}"
        assert client.get(f"/v1/scans/{sid}", headers=auth).json()["video_bytes"] is None, name
        assert _stored(app, sid) == [], name
    assert (client.get(f"/v1/scans/{other}", headers=auth).json(), _stored(app, other)) == other_before
    assert not list((settings.work_dir / "uploads").glob("upload-*"))
    r = client.put(f"/v1/scans/{other}/video", params={"filename": "notes.txt"}, content=good, headers=auth)
    assert r.status_code == 422 and "expected a video" in r.json()["detail"]


# -- reconstruction archives --------------------------------------------------------------------

def _ply_rewrite(path: Path, *, edit=None, drop: str | None = None, byte_order: str = "<") -> None:
    from plyfile import PlyData, PlyElement

    v = PlyData.read(str(path))["vertex"].data.copy()
    if edit is not None:
        edit(v)
    if drop is not None:
        from numpy.lib import recfunctions

        v = recfunctions.drop_fields(v, drop, usemask=False)
    v = v.astype(v.dtype.newbyteorder(byte_order))
    PlyData([PlyElement.describe(v, "vertex")], byte_order=byte_order).write(str(path))


def _mask_edit(root: Path, fn) -> None:
    p = root / "masks" / "v00.json"
    doc = json.loads(p.read_text())
    fn(doc)
    p.write_text(json.dumps(doc))


def _nan(v):
    v["x"][0] = np.nan


def _inf(v):
    v["opacity"][3] = np.inf


def _traversal_cameras(root: Path) -> None:
    from fabricate import cameras

    from splatscan.scene import ScanDir

    cams = [dataclasses.replace(c, name=f"../../etc/{c.name}", image_name=f"../../etc/{c.name}.png")
            for c in cameras(4)]
    ScanDir(root).write_cameras(cams)


def _bad_rle(doc):
    doc["masks"][0]["rle"]["counts"] = "!!not-an-rle-string"


def _bad_size(doc):
    doc["masks"][0]["rle"]["size"] = [3, 3]


def _unknown_label(doc):
    doc["masks"][0]["label"] = "unicorn"


ARCHIVE_CASES = {
    "PLY with NaN": (lambda r: _ply_rewrite(r / "gaussians.ply", edit=_nan), ["gaussians.ply", "NaN"]),
    "PLY with Inf": (lambda r: _ply_rewrite(r / "gaussians.ply", edit=_inf), ["gaussians.ply", "NaN/Inf"]),
    "PLY missing a property": (lambda r: _ply_rewrite(r / "gaussians.ply", drop="opacity"),
                               ["gaussians.ply", "opacity"]),
    "PLY big-endian": (lambda r: _ply_rewrite(r / "gaussians.ply", byte_order=">"), ["gaussians.ply", "big-endian"]),
    "PLY not a PLY": (lambda r: (r / "gaussians.ply").write_bytes(b"ply\nformat garbage\n"), ["gaussians.ply"]),
    "COLMAP model missing images": (lambda r: (r / "sparse" / "0" / "images.bin").unlink(), ["sparse", "images"]),
    "mask with a bad RLE": (lambda r: _mask_edit(r, _bad_rle), ["v00.json", "rle"]),
    "mask with a bad size": (lambda r: _mask_edit(r, _bad_size), ["v00.json", "size"]),
    "mask with an unknown label": (lambda r: _mask_edit(r, _unknown_label), ["v00.json", "unicorn"]),
    "mask of a view not in the model": (lambda r: (r / "masks" / "v00.json").rename(r / "masks" / "ghost.json"),
                                        ["ghost"]),
    "view names that leave the scan": (_traversal_cameras, ["../../etc"]),
}


def _tar_with(members: dict[str, bytes], *, symlink: tuple[str, str] | None = None) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for name, data in members.items():
            ti = tarfile.TarInfo(name)
            ti.size = len(data)
            tar.addfile(ti, io.BytesIO(data))
        if symlink:
            ti = tarfile.TarInfo(symlink[0])
            ti.type, ti.linkname = tarfile.SYMTYPE, symlink[1]
            tar.addfile(ti)
    return buf.getvalue()


def test_bad_reconstruction_archives_are_refused_with_a_clear_message(client, auth, tmp_path):
    from fabricate import make_scan

    client, app = client
    good_root = tmp_path / "good"
    make_scan(good_root)
    other = _scan(client, auth, "other")
    assert client.put(f"/v1/scans/{other}/reconstruction", content=tar_gz(good_root), headers=auth).status_code == 200
    other_before = (client.get(f"/v1/scans/{other}", headers=auth).json(), _stored(app, other))
    bodies = {}
    for name, (mutate, words) in ARCHIVE_CASES.items():
        root = tmp_path / uuid.uuid4().hex[:8]
        make_scan(root)
        mutate(root)
        bodies[name] = (tar_gz(root), words)
    ply = (good_root / "gaussians.ply").read_bytes()
    bodies["archive member with '..'"] = (_tar_with({"scan/gaussians.ply": ply, "scan/../evil.txt": b"x"}),
                                          ["safe path", "evil.txt"])
    bodies["archive member with an absolute path"] = (_tar_with({"/etc/evil.txt": b"x"}), ["/etc/evil.txt"])
    bodies["archive with a symlink"] = (_tar_with({"scan/a.txt": b"x"}, symlink=("scan/link", "/etc/passwd")),
                                        ["link"])
    bodies["not an archive"] = (b"just some bytes", ["not a .tar"])
    for name, (body, words) in bodies.items():
        sid = _scan(client, auth, name[:60])
        r = client.put(f"/v1/scans/{sid}/reconstruction", content=body, headers=auth)
        assert r.status_code == 422, (name, r.status_code, r.text[:500])
        detail = r.json()["detail"]
        for w in words:
            assert w in detail, (name, w, detail)
        assert "/tmp" not in detail and "import-" not in detail, f"{name}: the message leaks a server path: {detail}"
        scan = client.get(f"/v1/scans/{sid}", headers=auth).json()
        assert not scan["has_reconstruction"] and not scan["has_masks"], name
        assert _stored(app, sid) == [], (name, _stored(app, sid))
    assert (client.get(f"/v1/scans/{other}", headers=auth).json(), _stored(app, other)) == other_before


# -- class lists --------------------------------------------------------------------------------

@pytest.mark.parametrize("classes, words", [
    ([], "non-empty"),
    ([f"class {i}" for i in range(300)], "at most 256"),
    (["door", "window", "door"], "appears twice"),
    (["x" * 65], "at most 64 characters"),
    (["door\u202eroolf"], "printable"),       # a right-to-left override hiding the real name
    (["fire\x00alarm"], "printable"),
    ([" door"], "surrounding spaces"),
    (["door", 3], "valid string"),
    ("door", "list"),
])
def test_bad_class_lists_are_refused(client, auth, classes, words):
    client, _ = client
    before = client.get("/v1/scans", headers=auth).json()["items"]
    r = client.post("/v1/scans", json={"name": "c", "classes": classes}, headers=auth)
    assert r.status_code == 422, r.text
    assert words in r.text, r.text
    assert client.get("/v1/scans", headers=auth).json()["items"] == before


def test_printable_non_ascii_class_names_are_kept_exactly(client, auth):
    """Deliberate: class names are prompts in any language ('Feuerlöscher'), so printable
    non-ASCII is accepted; only unprintable characters are refused (above)."""
    client, _ = client
    classes = ["Feuerlöscher", "porte coupe-feu", "消火器"]
    r = client.post("/v1/scans", json={"name": "ü-scan", "classes": classes}, headers=auth)
    assert r.status_code == 201, r.text
    assert client.get(f"/v1/scans/{r.json()['id']}", headers=auth).json()["classes"] == classes


# -- query parameters ---------------------------------------------------------------------------

@pytest.mark.parametrize("params, words", [
    ({"box": "1,2,3"}, "box"), ({"box": "a,b,c,d,e,f"}, "box"), ({"box": "1,1,1,0,0,0"}, "min <= max"),
    ({"box": "nan,0,0,1,1,1"}, "finite"), ({"box": "0,0,0,inf,1,1"}, "finite"), ({"box": ""}, "box"),
    ({"min_confidence": "abc"}, "min_confidence"), ({"min_confidence": "nan"}, "min_confidence"),
    ({"min_confidence": "inf"}, "min_confidence"), ({"sort": "bogus"}, "sort"), ({"limit": "0"}, "limit"),
    ({"limit": "1000000"}, "limit"), ({"limit": "ten"}, "limit"), ({"cursor": "!!!"}, "cursor"),
    ({"cursor": "WzEsMl0"}, None),  # a well-formed cursor: fine
    ({"cursor": "eyJhIjoxfQ"}, "cursor"),  # base64 of a JSON object, not a cursor
    ({"change": "teleported"}, "'unchanged', 'moved', 'added', 'relabelled' or 'unverified'"),
    ({"change": "removed"}, "query.change"),  # a removed asset is the baseline's: GET …/comparisons/{cid}
])
def test_malformed_filter_and_box_parameters_are_422(client, auth, params, words):
    client, _ = client
    sid = _scan(client, auth)
    r = client.get(f"/v1/scans/{sid}/assets", headers=auth, params=params)
    if words is None:
        assert r.status_code == 200, r.text
        return
    assert r.status_code == 422, (params, r.status_code, r.text)
    assert words in r.text, r.text


def test_a_decompression_bomb_is_refused_with_413_and_nothing_stored(client, auth, tmp_path, settings):
    """A small archive that unpacks past the limit is refused from its headers, before a byte
    is unpacked (before: unpacked whole onto the server's disk)."""
    import io
    import tarfile

    client, app = client
    sid = _scan(client, auth, "bomb")
    app.state.settings = settings.model_copy(update={"max_archive_bytes": 8 * 1024 * 1024, "max_archive_members": 50})
    try:
        buf = io.BytesIO()
        with tarfile.open(fileobj=buf, mode="w:gz") as t:
            info = tarfile.TarInfo("scan/gaussians.ply")
            info.size = 64 * 1024 * 1024
            t.addfile(info, io.BytesIO(b"\0" * info.size))
        assert len(buf.getvalue()) < 200_000
        r = client.put(f"/v1/scans/{sid}/reconstruction", content=buf.getvalue(), headers=auth)
        assert r.status_code == 413 and "unpacks to 67108864 bytes" in r.json()["detail"], r.text
        many = io.BytesIO()
        with tarfile.open(fileobj=many, mode="w:gz") as t:
            for i in range(60):
                t.addfile(tarfile.TarInfo(f"scan/f{i}"), io.BytesIO(b""))
        r = client.put(f"/v1/scans/{sid}/reconstruction", content=many.getvalue(), headers=auth)
        assert r.status_code == 413 and "members" in r.json()["detail"]
        assert list(app.state.storage.list(f"scans/{sid}")) == []
        assert not any((settings.work_dir / "uploads").rglob("*")) if (settings.work_dir / "uploads").exists() else True
    finally:
        app.state.settings = settings


def test_the_import_checks_a_ply_without_loading_it(tmp_path):
    """validate_ply walks a memory map in chunks: its peak allocation is a small fraction of the
    file (read_ply, which the import used, holds all of it)."""
    import tracemalloc

    import numpy as np

    from splatscan.errors import FormatError
    from splatscan.scene import GaussianScene
    from splatscan.scene.gaussians import validate_ply, write_ply

    n = 400_000
    rng = np.random.default_rng(0)
    scene = GaussianScene(means=rng.normal(size=(n, 3)).astype(np.float32),
                          quats=np.tile([1, 0, 0, 0], (n, 1)).astype(np.float32),
                          log_scales=np.full((n, 3), -3, np.float32), opacity_logits=np.zeros(n, np.float32),
                          sh=np.zeros((n, 1, 3), np.float32))
    path = tmp_path / "g.ply"
    write_ply(scene, path)
    size = path.stat().st_size
    tracemalloc.start()
    assert validate_ply(path) == n
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < size / 4, (peak, size)
    scene.means[n - 5, 1] = np.nan
    write_ply(scene, path)
    with pytest.raises(FormatError, match=f"first at row {n - 5}"):
        validate_ply(path)


def _lying_tar() -> bytes:
    """1.5 kB of gzip whose tar header declares a 100 GiB member (and holds 1 kB of it)."""
    import gzip

    info = tarfile.TarInfo("scan/gaussians.ply")
    info.size = 100 << 30
    return gzip.compress(info.tobuf(format=tarfile.GNU_FORMAT) + b"\0" * 1024)


def _truncated_tar(tmp_path) -> bytes:
    import fabricate

    whole = tar_gz(fabricate.make_scan(tmp_path / "whole").root)
    return whole[: len(whole) // 2]


def _clashing_tar() -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as t:
        for name in ("scan/sparse", "scan/sparse/0/cameras.bin"):  # "sparse" a file and a folder
            info = tarfile.TarInfo(name)
            info.size = 3
            t.addfile(info, io.BytesIO(b"abc"))
    return buf.getvalue()


def _corrupt_zip() -> bytes:
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("scan/gaussians.ply", np.random.default_rng(0).integers(0, 255, 20000, dtype=np.uint8).tobytes())
    data = bytearray(buf.getvalue())
    for i in range(200, 400):  # inside the compressed member; the directory at the end is intact
        data[i] ^= 0x5A
    return bytes(data)


@pytest.mark.parametrize("kind", ["lying size", "truncated", "file/folder clash", "corrupt zip"])
def test_malformed_archives_are_a_4xx_problem_not_a_500(client, auth, tmp_path, settings, kind):
    client, app = client
    sid = _scan(client, auth, "broken")
    body = {"lying size": _lying_tar, "truncated": lambda: _truncated_tar(tmp_path),
            "file/folder clash": _clashing_tar, "corrupt zip": _corrupt_zip}[kind]()
    r = client.put(f"/v1/scans/{sid}/reconstruction", content=body, headers=auth)
    assert r.status_code == (413 if kind == "lying size" else 422), (kind, r.status_code, r.text)
    assert r.headers["content-type"].startswith("application/problem+json")
    detail = r.json()["detail"]
    assert str(settings.work_dir) not in detail and "/tmp" not in detail, detail
    if kind == "file/folder clash":
        assert "sparse" in detail and "file and a folder" in detail, detail
    assert _stored(app, sid) == []


# -- bounded answers, problem+json for every refused body ----------------------------------------

def test_huge_inputs_are_not_echoed_whole(client, auth):
    client, app = client
    r = client.post("/v1/scans", json={"name": "big", "classes": ["x" * 900_000]}, headers=auth)
    assert r.status_code == 422 and len(r.content) < 10_000, len(r.content)
    assert "characters" in r.json()["detail"]  # says how much was left out
    sid = _scan(client, auth, "v")
    r = client.put(f"/v1/scans/{sid}/video", params={"filename": "v" * 60_000 + ".mp4"}, content=b"x", headers=auth)
    assert r.status_code == 422 and len(r.content) < 10_000, len(r.content)
    r = client.get(f"/v1/scans/{'a' * 60_000}", headers=auth)
    assert r.status_code in (404, 414, 422) and len(r.content) < 10_000, (r.status_code, len(r.content))


def test_refused_bodies_are_problems(client, auth):
    client, app = client
    r = client.post("/v1/scans", json={"name": "n", "classes": ["door"], "clases": ["window"]}, headers=auth)
    assert r.status_code == 422 and "clases" in r.text, r.text  # a misspelt field, as webhooks refuse it
    sid = _scan(client, auth, "j")
    r = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook", "param": {}}, headers=auth)
    assert r.status_code == 422 and "param" in r.text, r.text

    def chunks():  # no Content-Length: the limit is found while the body streams in
        yield b'{"name": "n", "classes": ["door"], "pad": "'
        for _ in range(20):
            yield b"x" * 65536
        yield b'"}'

    r = client.post("/v1/scans", content=chunks(), headers={**auth, "Content-Type": "application/json"})
    assert r.status_code == 413, (r.status_code, r.text[:300])
    assert r.headers["content-type"].startswith("application/problem+json")
