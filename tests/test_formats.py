"""Every JSON file the library writes validates against its schema (shared/splatscan/schemas),
every versioned format string in the library has a schema and is documented in
docs/formats.md, and the schemas catch a missing or mistyped required field.

One module-scoped run makes the files: a tiny synthetic corridor with planted violations
(simulated detector masks), the codebook, the register, the checks and the evaluation on it;
a synthetic re-scan of it with its codebook, the comparison and the change evaluation; depth
rendered for one view; a 360° video ingested; a shard's result; an object-store manifest."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest

jsonschema = pytest.importorskip("jsonschema")

from splatscan import schemas  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
LIBRARY = REPO / "shared" / "splatscan"
FORMATS_DOC = REPO / "docs" / "formats.md"
FORMAT_STRING = re.compile(r"splatscan-[a-z0-9]+(?:-[a-z0-9]+)*/[0-9]+")
# versioned strings that name no file of their own (documented all the same)
NOT_FILE_FORMATS = {"splatscan-synthetic/1": "the generator id inside scan.json's synthetic block"}

# (glob under the fixture's root, kind): each glob must match at least one file
FILES = [
    ("base/scan.json", "scan"), ("new/scan.json", "scan"), ("ingested/scan.json", "scan"),
    ("base/masks/*.json", "masks"), ("new/masks/*.json", "masks"),
    ("base-out/masks/*.json", "masks"), ("new-out/masks/*.json", "masks"),
    ("base/gt/instances/*.json", "gt-masks"), ("base/gt/association/*.json", "gt-masks"),
    ("base/gt/objects.json", "gt-objects"), ("new/gt/objects.json", "gt-objects"),
    ("base/gt/boxes.json", "gt-boxes"),
    ("base/gt/rooms.json", "rooms"), ("new/gt/rooms_base_frame.json", "rooms"),
    ("base/gt/violations.json", "violations"), ("new/gt/changes.json", "changes-gt"),
    ("base/synth_summary.json", "synth-summary"),
    ("new/depth/render.json", "depth"),
    ("base-out/codebook.json", "codebook"), ("new-out/codebook.json", "codebook"),
    ("base-out/detections.json", "detections"),
    ("base-out/metrics.json", "metrics"), ("per-view-metrics.json", "metrics"),
    ("base-out/register/register.json", "register"),
    ("base-out/checks.json", "checks"),
    ("cmp/changes.json", "changes"), ("cmp/metrics.json", "change-metrics"),
    ("shard/meta.json", "codebook-shard"),
    ("store/manifest.json", "manifest"),
]


def _synthesize_and_run(root: Path) -> None:
    from splatscan.checks.run import run_checks
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.compare.params import CompareParams
    from splatscan.compare.run import run_comparison
    from splatscan.evaluate.changes import run_change_evaluation
    from splatscan.evaluate.run import run_evaluation, run_per_view_evaluation
    from splatscan.register.run import run_register
    from splatscan.render.depth_files import render_depth_files
    from splatscan.scene import ScanDir
    from splatscan.synthetic.generate import generate_scan
    from splatscan.synthetic.rescan import parse_changes, plan_rescan

    base, new = root / "base", root / "new"
    generate_scan(base, "corridor", "tiny", seed=1, contact_sheet=False, violations="mounting=1,sign=1")
    run_codebook(base, root / "base-out", CodebookParams(), detection_views=ScanDir(base).detection_views())
    run_register(base, root / "base-out")
    run_checks(base, root / "base-out")
    run_evaluation(base, root / "base-out", plot=False)
    (root / "per-view-metrics.json").write_text(json.dumps(run_per_view_evaluation(base)))
    plan = plan_rescan(base, parse_changes("moved=1,removed=1,added=1"), seed=7)
    generate_scan(new, "corridor", "tiny", seed=7, contact_sheet=False, rescan=plan)
    run_codebook(new, root / "new-out", CodebookParams(), detection_views=ScanDir(new).detection_views())
    run_comparison(base, root / "base-out", new, root / "new-out", root / "cmp", CompareParams(ransac_trials=1))
    run_change_evaluation(new, root / "cmp")
    scan = ScanDir(new)
    render_depth_files(scan, views=scan.view_names[:1], backend="cpu")


def _ingest_a_video(root: Path) -> None:
    """A 360° video of four frames ingested with a drone mask: scan.json's capture and rig."""
    import numpy as np
    from PIL import Image

    from splatscan.capture.ingest import IngestParams, run_ingestion
    from splatscan.capture.synthetic_video import write_video

    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (64, 128, 3), dtype=np.uint8) for _ in range(4)]
    video = write_video(frames, root / "pano.mp4", fps=2, crf=0)
    drone = np.zeros((64, 128), np.uint8)
    drone[56:] = 255
    Image.fromarray(drone).save(root / "drone.png")
    run_ingestion(video, root / "ingested", IngestParams(fps=2, size=32, drone_mask=str(root / "drone.png"),
                                                         name="pano", classes=("door",)))


def _write_small_records(root: Path) -> None:
    """The writers whose files live outside a scan: a shard's result and a manifest."""
    import numpy as np

    from splatscan.codebook.shards import write_partial
    from splatscan.infra.scanstore import stage_files, switch
    from splatscan.infra.storage import LocalStorage

    write_partial(root / "shard" / "part.npz", {"masks": 0}, ("f0000_c0",), [])
    meta = bytes(np.load(root / "shard" / "part.npz")["meta"]).decode()
    (root / "shard" / "meta.json").write_text(meta)
    (root / "files").mkdir()
    (root / "files" / "scan.json").write_text("{}")
    storage = LocalStorage(root / "store" / "objects")
    switch(storage, stage_files(storage, "scan-1", root / "files", {"scan.json"}))
    from splatscan.infra.layout import manifest_key

    with storage.open(manifest_key("scan-1")) as f:
        (root / "store" / "manifest.json").write_bytes(f.read())


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("formats")
    _synthesize_and_run(root)
    _ingest_a_video(root)
    _write_small_records(root)
    return root


def _docs(root: Path, pattern: str) -> list[tuple[Path, object]]:
    paths = sorted(root.glob(pattern))
    assert paths, f"no file matches {pattern}: the writer did not run or moved its output"
    return [(p, json.loads(p.read_text())) for p in paths]


@pytest.mark.parametrize(("pattern", "kind"), FILES, ids=[p for p, _ in FILES])
def test_every_written_file_validates_against_its_schema(written, pattern, kind):
    for path, doc in _docs(written, pattern):
        assert not schemas.errors(doc, kind), f"{path}: " + "; ".join(schemas.errors(doc, kind)[:5])
        if schemas.KINDS[kind] is not None:
            assert doc["format"] == schemas.KINDS[kind]


def test_a_sam_config_validates(tmp_path):
    pytest.importorskip("segment_anything")  # the gpu extra
    from splatscan.detect.tiny import make_tiny_sam

    checkpoint = make_tiny_sam(tmp_path / "tiny_sam.pth")
    doc = schemas.validate_file(checkpoint.with_suffix(".json"))
    assert doc["format"] == schemas.KINDS["sam-config"]
    for key in schemas.schema("sam-config")["required"]:
        assert schemas.errors({k: v for k, v in doc.items() if k != key}, "sam-config"), key
    assert schemas.errors({**doc, "encoder_dim": 8}, "sam-config")  # the reader refuses unknown keys


def test_the_committed_paper_benchmarks_validate():
    """`splatscan bench paper` takes minutes: the paper.json files it wrote into bench/results."""
    results = [p for p in sorted((REPO / "bench" / "results").glob("paper*.json"))
               if json.loads(p.read_text()).get("format") == schemas.KINDS["paper-bench"]]
    if not results:
        pytest.skip("bench/results holds no paper.json of `splatscan bench paper`")
    for path in results:
        schemas.validate_file(path)


def _one_doc_per_kind(root: Path) -> dict[str, object]:
    out = {}
    for pattern, kind in FILES:
        out.setdefault(kind, _docs(root, pattern)[0][1])
    return out


def _required_paths(schema: dict) -> list[tuple[str, ...]]:
    """The required keys of the top level and of the objects one level down."""
    paths = [(k,) for k in schema.get("required", [])]
    for key, sub in schema.get("properties", {}).items():
        paths += [(key, k) for k in sub.get("required", []) if key in schema.get("required", [])]
    return paths


def test_the_schemas_catch_a_missing_or_mistyped_required_field(written):
    for kind, doc in _one_doc_per_kind(written).items():
        schema = schemas.schema(kind)
        if schema.get("type") != "object":
            continue
        for keys in _required_paths(schema):
            broken = copy.deepcopy(doc)
            *parents, last = keys
            target = broken
            for k in parents:
                target = target[k]
            del target[last]
            assert schemas.errors(broken, kind), f"{kind}: dropping {'.'.join(keys)} is not caught"
            target[last] = object()  # no JSON type: every typed field refuses it
            assert schemas.errors(broken, kind), f"{kind}: a non-JSON {'.'.join(keys)} is not caught"
        if schemas.KINDS[kind]:
            assert schemas.errors({**doc, "format": schemas.KINDS[kind][:-1] + "99"}, kind)


def test_validate_names_the_file_and_the_field(written):
    from splatscan.errors import FormatError

    doc = json.loads((written / "base-out" / "codebook.json").read_text())
    doc["objects"][0]["center"] = [0.0, 1.0]
    with pytest.raises(FormatError) as exc:
        schemas.validate(doc, "codebook", path="OUT/codebook.json")
    assert exc.value.field == "objects[0].center" and "OUT/codebook.json" in str(exc.value)
    register = schemas.validate_file(written / "base-out" / "register" / "register.json")
    assert register["format"] == "splatscan-register/1"


def _library_format_strings() -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for path in sorted(LIBRARY.rglob("*.py")):
        for n, line in enumerate(path.read_text().splitlines(), start=1):
            for fmt in FORMAT_STRING.findall(line):
                found.setdefault(fmt, []).append(f"{path.relative_to(REPO)}:{n}")
    return found


def test_every_format_the_library_writes_has_a_schema_and_is_documented():
    found = _library_format_strings()
    assert len(found) >= 15, sorted(found)
    documented = FORMATS_DOC.read_text()
    with_schema = {v for v in schemas.KINDS.values() if v}
    for fmt, where in found.items():
        assert fmt in with_schema or fmt in NOT_FILE_FORMATS, (
            f"{fmt} (written at {where[0]}) has no schema: add shared/splatscan/schemas/<kind>.schema.json "
            "and its kind to splatscan.schemas.KINDS")
        assert f"`{fmt}`" in documented, f"{fmt} (written at {where[0]}) is not documented in docs/formats.md"
    assert not with_schema - set(found), f"schemas for formats nothing writes: {sorted(with_schema - set(found))}"


def test_every_schema_file_is_a_known_kind_with_its_format_and_documented():
    documented = FORMATS_DOC.read_text()
    files = {p.name[: -len(".schema.json")] for p in schemas.SCHEMA_DIR.glob("*.schema.json")}
    assert files == set(schemas.KINDS) | {schemas.COMMON}
    for kind, fmt in schemas.KINDS.items():
        schema = schemas.schema(kind)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        assert schema["$id"] == schemas.ID_PREFIX + kind
        jsonschema.Draft202012Validator.check_schema(schema)
        if fmt is not None:
            assert schema["properties"]["format"] == {"const": fmt} and "format" in schema["required"]
        assert f"{kind}.schema.json" in documented, f"docs/formats.md does not name {kind}.schema.json"
