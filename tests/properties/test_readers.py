"""The readers of every file format on random valid and corrupted files: a valid file reads; a
corrupted one (truncated, bytes replaced, a JSON field replaced by another value or deleted, an
array of another shape or type) either still reads or is refused with a FormatError naming the
file — never another exception (a traceback instead of a message the user can act on)."""

from __future__ import annotations

import io
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from splatscan.errors import FormatError
from tests.properties.budget import examples


@dataclass(frozen=True)
class Reader:
    name: str
    file: str  # relative to the folder the maker fills
    kind: str  # "json", "yaml", "npz", "bytes"
    make: Callable[[Path], None]  # writes a valid file (and what the reader needs beside it)
    read: Callable[[Path], object]  # reads the folder


def _gaussians(n: int = 5, seed: int = 0):
    from splatscan.scene import GaussianScene

    rng = np.random.default_rng(seed)
    return GaussianScene(rng.normal(size=(n, 3)), rng.normal(size=(n, 4)), rng.normal(size=(n, 3)) - 3,
                         rng.normal(size=n), rng.normal(size=(n, 1, 3)))


def _make_ply(d: Path) -> None:
    from splatscan.scene import write_ply

    write_ply(_gaussians(), d / "gaussians.ply")


def _read_ply(d: Path):
    from splatscan.scene import read_ply

    return read_ply(d / "gaussians.ply")


def _view_masks():
    from splatscan.scene import MaskRecord, ViewMasks

    m = np.zeros((12, 16), bool)
    m[2:8, 3:9] = True
    return ViewMasks("f0000_c0", 16, 12, [MaskRecord.from_mask(1, "door", m, 0.7),
                                          MaskRecord.from_mask(2, "window", m[::-1], 0.4)])


def _make_masks(d: Path) -> None:
    _view_masks().write(d / "masks.json")


def _read_masks(d: Path):
    from splatscan.scene import ViewMasks

    return ViewMasks.read(d / "masks.json", classes=["door", "window"], expect_size=(16, 12))


def _make_scan(d: Path) -> None:
    from splatscan.scene import Camera, ScanDir

    scan = ScanDir.create(d, "tiny", ["door", "window"], exist_ok=True)
    scan.write_cameras([Camera(f"f{i:04d}_c0", 16, 12, 20.0, 20.0, 8, 6, np.eye(3), np.array([0.1 * i, 0, 0]))
                        for i in range(2)], points=np.zeros((2, 3)))


def _read_scan(d: Path):
    from splatscan.scene import ScanDir

    scan = ScanDir(d)
    return scan.name, scan.classes, scan.view_names


def _make_codebook(d: Path) -> None:
    obj = {"id": 1, "label": "door", "confidence": 0.8, "label_scores": {"door": 1.2}, "n_masks": 3,
           "n_gaussians": 4, "center": [0.0, 0.0, 1.0], "bbox_min": [-0.5, -0.1, 0.0], "bbox_max": [0.5, 0.1, 2.0]}
    (d / "codebook.json").write_text(json.dumps({"format": "splatscan-codebook/1", "objects": [obj]}))
    (d / "detections.json").write_text(json.dumps({"f0000_c0": [{"label": "door", "bbox": [1, 2, 3, 4],
                                                                 "score": 0.9, "object": 1}]}))


def _read_inventory(d: Path):
    from splatscan.inventory import read_inventory

    return read_inventory(d)


def _make_object_gaussians(d: Path) -> None:
    np.savez(d / "object_gaussians.npz", **{"1": np.array([0, 1, 2], np.int64), "2": np.array([3], np.int64)})


def _read_object_gaussians(d: Path):
    from splatscan.register.geometry import read_object_gaussians

    return read_object_gaussians(d, n_gaussians=5)


def _make_changes(d: Path) -> None:
    from splatscan.compare.run import CHANGES_FORMAT

    (d / "changes.json").write_text(json.dumps({
        "format": CHANGES_FORMAT, "transform": {"R": np.eye(3).tolist(), "t": [0, 0, 0], "s": 1.0},
        "base": {"scan": "b"}, "new": {"scan": "n"},
        "changes": [{"class": "moved", "base_id": 1, "new_id": 2, "asset_id": 1, "label": "door",
                     "follows": None, "part_of": None}]}))


def _read_changes(d: Path):
    from splatscan.compare.run import read_changes

    return read_changes(d)


def _make_rules(d: Path) -> None:
    from splatscan.checks.rules import builtin_path

    (d / "rules.yaml").write_text(builtin_path("nfpa10").read_text())


def _read_rules(d: Path):
    from splatscan.checks.rules import read_rule_file

    return read_rule_file(d / "rules.yaml")


def _make_classes(d: Path) -> None:
    (d / "classes.json").write_text(json.dumps(["door", "window", "fire extinguisher"]))


def _read_classes(d: Path):
    from splatscan.capture.classes import read_classes_file

    return read_classes_file(d / "classes.json")


def _make_partial(d: Path) -> None:
    from splatscan.codebook.objects import MaskEntry
    from splatscan.codebook.shards import write_partial

    entries = [MaskEntry("f0000_c0", 1, "door", 0.7, 2.0, np.array([0, 1, 2], np.int32), {"size": [12, 16],
                         "counts": "abc"}, np.array([3], np.int32)),
               MaskEntry("f0001_c0", 4, "window", 0.5, float("nan"), np.array([4], np.int32))]
    write_partial(d / "partial.npz", {"shard": 0, "n_shards": 2}, ("f0000_c0", "f0001_c0"), entries)


def _read_partial(d: Path):
    from splatscan.codebook.shards import read_partial

    return read_partial(d / "partial.npz")


def _make_depth(d: Path) -> None:
    _make_scan(d)
    from splatscan.scene import ScanDir

    ScanDir(d).write_depth("f0000_c0", np.full((12, 16), 2.0, np.float32))


def _read_depth(d: Path):
    from splatscan.scene import ScanDir

    return ScanDir(d).read_depth("f0000_c0")


READERS = [
    Reader("ply", "gaussians.ply", "bytes", _make_ply, _read_ply),
    Reader("masks", "masks.json", "json", _make_masks, _read_masks),
    Reader("scan.json", "scan.json", "json", _make_scan, _read_scan),
    Reader("codebook", "codebook.json", "json", _make_codebook, _read_inventory),
    Reader("detections", "detections.json", "json", _make_codebook, _read_inventory),
    Reader("object_gaussians", "object_gaussians.npz", "npz", _make_object_gaussians, _read_object_gaussians),
    Reader("changes", "changes.json", "json", _make_changes, _read_changes),
    Reader("rules", "rules.yaml", "yaml", _make_rules, _read_rules),
    Reader("classes", "classes.json", "json", _make_classes, _read_classes),
    Reader("partial", "partial.npz", "npz", _make_partial, _read_partial),
    Reader("depth", "depth/f0000_c0.npy", "bytes", _make_depth, _read_depth),
]

# -------------------------------------------------------------------------------- corruptions
json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 3) | st.integers() | st.floats(allow_nan=False)
    | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=6)


def _paths(doc, prefix=()):
    """Every place in a JSON document: (key, key, ...) tuples."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


def _set(doc, path, value, delete=False):
    if not path:
        return value
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    if delete:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return doc


@st.composite
def byte_corruptions(draw, data: bytes) -> bytes:
    how = draw(st.sampled_from(("truncate", "replace", "insert", "empty")))
    if how == "empty" or not data:
        return b""
    at = draw(st.integers(0, len(data) - 1))
    if how == "truncate":
        return data[:at]
    junk = draw(st.binary(min_size=1, max_size=16))
    if how == "insert":
        return data[:at] + junk + data[at:]
    return data[:at] + junk + data[at + len(junk):]


@st.composite
def tree_corruptions(draw, doc):
    doc = json.loads(json.dumps(doc))  # a copy, JSON-normalised
    path = draw(st.sampled_from(list(_paths(doc))))
    delete = bool(path) and draw(st.booleans())
    return _set(doc, path, None if delete else draw(json_values), delete)


@st.composite
def npz_corruptions(draw, data: bytes) -> bytes:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    key = draw(st.sampled_from(sorted(arrays)))
    how = draw(st.sampled_from(("delete", "dtype", "shape", "values")))
    a = arrays[key]
    if how == "delete":
        del arrays[key]
    elif how == "dtype":
        arrays[key] = a.astype(draw(st.sampled_from((np.float32, np.int8, np.bool_, np.uint8))))
    elif how == "shape":
        arrays[key] = np.zeros(draw(st.sampled_from(((), (0,), (2, 2), (7,)))), a.dtype)
    else:
        arrays[key] = np.asarray(draw(st.lists(st.integers(-5, 10 ** 6), min_size=0, max_size=6)), np.int64)
    out = io.BytesIO()
    np.savez(out, **arrays)
    return out.getvalue()


@st.composite
def corrupted(draw, reader: Reader, valid: bytes) -> bytes:
    if reader.kind == "npz" and draw(st.booleans()):
        return draw(npz_corruptions(valid))
    if reader.kind in ("json", "yaml") and draw(st.booleans()):
        doc = json.loads(valid) if reader.kind == "json" else yaml.safe_load(valid)
        doc = draw(tree_corruptions(doc))
        return (json.dumps(doc) if reader.kind == "json" else yaml.safe_dump(doc)).encode()
    return draw(byte_corruptions(valid))


def _read_or_refuse(reader: Reader, folder: Path) -> None:
    try:
        reader.read(folder)
    except FormatError as exc:
        assert exc.path, "a FormatError names the file"


def _name(r) -> str:
    return r.name if isinstance(r, Reader) else r.values[0].name


VALID = [r if isinstance(r, Reader) else r.values[0] for r in READERS]


@pytest.mark.parametrize("reader", VALID, ids=_name)
def test_a_valid_file_reads(reader, tmp_path):
    reader.make(tmp_path)
    reader.read(tmp_path)


@pytest.mark.parametrize("reader", READERS, ids=_name)
@settings(max_examples=examples(60), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_corrupted_file_reads_or_is_refused_with_a_format_error(reader, tmp_path_factory, data):
    folder = tmp_path_factory.mktemp(reader.name)
    reader.make(folder)
    path = folder / reader.file
    path.write_bytes(data.draw(corrupted(reader, path.read_bytes()), label="file"))
    _read_or_refuse(reader, folder)


def _codebook_with(**changes) -> bytes:
    d = {"id": 1, "label": "door", "center": [0, 0, 1], "bbox_min": [0, 0, 0], "bbox_max": [1, 1, 2], **changes}
    return json.dumps({"format": "splatscan-codebook/1", "objects": [d]}).encode()


def _partial_with(**arrays) -> bytes:
    """The valid partial with some of its arrays replaced."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        _make_partial(Path(d))
        with np.load(Path(d) / "partial.npz") as z:
            data = {k: z[k] for k in z.files}
    out = io.BytesIO()
    np.savez(out, **{**data, **arrays})
    return out.getvalue()


BY_NAME = {r.name: r for r in VALID}
# what hypothesis found (each raised TypeError, AttributeError, IndexError or UnicodeDecodeError)
FOUND = [
    ("codebook", _codebook_with(label_scores=True)),
    ("codebook", _codebook_with(label_scores={"door": None})),
    ("codebook", _codebook_with(confidence=None)),
    ("codebook", _codebook_with(n_masks=None)),
    ("detections", b'{"f0000_c0": null}'),
    ("detections", b'{"f0000_c0": [null]}'),
    ("detections", b'{"f0000_c0": [{"label": "door", "bbox": [null, 2, 3, 4], "score": 0.9, "object": 1}]}'),
    ("detections", b'\x80"f0000_c0": []}'),
    ("rules", b"\x80 NFPA 10 (2022)\nruleset: nfpa10\n"),
    ("partial", _partial_with(e_off=np.zeros((), np.int64))),
    ("partial", _partial_with(e_off=np.array([0.5, 1.5, 2.5]))),
    ("partial", _partial_with(e_view=np.array([7, 7], np.int32))),
    ("partial", _partial_with(r_blob=np.frombuffer(b"\xff" * 40, np.uint8))),
    ("partial", _partial_with(meta=np.frombuffer(b"[1, 2]", np.uint8))),
]


@pytest.mark.parametrize("name, content", FOUND, ids=[f"{n}-{k}" for k, (n, _) in enumerate(FOUND)])
def test_files_hypothesis_found_are_refused_with_a_format_error(name, content, tmp_path):
    reader = BY_NAME[name]
    reader.make(tmp_path)
    (tmp_path / reader.file).write_bytes(content)
    with pytest.raises(FormatError) as err:
        reader.read(tmp_path)
    assert reader.file.split("/")[-1] in err.value.path
