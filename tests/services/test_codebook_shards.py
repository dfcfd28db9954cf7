"""A sharded codebook through real Celery workers (two codebook workers, Redis, PostgreSQL, an
S3 endpoint): the shards run as a group on the codebook queue, the chord's callback merges
them, and the inventory equals the embedded sharded run on the same scan."""

from __future__ import annotations

import io
import json
import shutil
import sys
import tarfile
import uuid
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "reliability"))

import stack as stack_mod  # noqa: E402
from fabricate import make_scan  # noqa: E402
from fixtures import new_key  # noqa: E402

TEST_TIMEOUT_S = 600
pytestmark = pytest.mark.timeout(TEST_TIMEOUT_S)
N_VIEWS = 8
WORKERS = ("codebook-a", "codebook-b")
# No redelivery while this module runs, however slow the machine: an unacknowledged task comes
# back only after the visibility timeout, here longer than the tests may take. (With a shorter
# one, a shard still running is delivered again and runs a second time beside the first; a
# finished one is reused, test_a_finished_shard_is_reused_for_the_same_inputs.)
VISIBILITY_S = 2 * TEST_TIMEOUT_S


@pytest.fixture(scope="module")
def shard_stack(tmp_path_factory):
    """PostgreSQL (a schema of its own), Redis (a queue prefix of its own), moto's S3 and two
    codebook worker processes with their own work folders; all stopped and removed at the end."""
    with stack_mod.own_stack(tmp_path_factory.mktemp("shard-stack"), "shard", visibility_timeout_s=VISIBILITY_S) as st:
        for name in WORKERS:
            st.start_worker("codebook", name=name, env={"SPLATSCAN_WORK_DIR": str(st.base / f"work-{name}")},
                            command=[sys.executable, "-m", "splatscan", "worker", "--stage", "codebook",
                                     "--pool", "solo", "-n", f"{name}.{st.settings.queue_prefix}@%h"])
        yield st


@pytest.fixture(scope="module")
def client(shard_stack):
    from fastapi.testclient import TestClient

    from services.api.app import create_app

    with TestClient(create_app(shard_stack.settings, sessions=shard_stack.sessions)) as c:
        yield c


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    root = tmp_path_factory.mktemp("shard-scan") / "scan"
    make_scan(root, n_views=N_VIEWS, seed=3)
    return root


def _result(client, sid: str, auth: dict) -> tuple[dict, dict]:
    res = client.get(f"/v1/scans/{sid}/result", headers=auth)
    assert res.status_code == 200, res.text
    with tarfile.open(fileobj=io.BytesIO(res.content)) as t:
        doc = json.load(t.extractfile("result/codebook.json"))
        sets = dict(np.load(io.BytesIO(t.extractfile("result/object_gaussians.npz").read())))
    return doc, sets


def _objects(doc: dict) -> list[dict]:
    return [{k: o[k] for k in ("id", "label", "n_masks", "n_gaussians", "center", "bbox_min", "bbox_max",
                               "confidence")} for o in doc["objects"]]


def test_celery_shards_give_the_embedded_sharded_codebook(shard_stack, client, scan, tmp_path, monkeypatch):
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.infra.storage import make_storage

    auth = new_key(shard_stack.sessions, f"org-{uuid.uuid4().hex[:6]}", pepper=shard_stack.settings.api_key_pepper)
    sid = stack_mod.new_scan(client, auth, stack_mod.tar_gz(scan), "sharded")
    r = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook", "params": {"codebook": {"shards": 2}}},
                    headers=auth)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    job = shard_stack.wait_job(client, job_id, auth, timeout=300)
    assert job["status"] == "succeeded", (job["error"], job["stage_runs"], shard_stack.log_tail())
    got, got_sets = _result(client, sid, auth)
    stack_mod.assert_one_complete_inventory(shard_stack, client, sid, job_id, auth)

    monkeypatch.setenv("SPLATSCAN_CODEBOOK__SHARD_PROCESSES", "2")
    local = tmp_path / "local"
    shutil.copytree(scan, local)
    run_codebook(local, tmp_path / "embedded", CodebookParams(shards=2))  # as the stage: detections for every view
    want = json.loads((tmp_path / "embedded" / "codebook.json").read_text())
    want_sets = dict(np.load(tmp_path / "embedded" / "object_gaussians.npz"))
    assert want["objects"] and _objects(got) == _objects(want)
    assert got_sets.keys() == want_sets.keys()
    for key in want_sets:
        np.testing.assert_array_equal(got_sets[key], want_sets[key])
    layout = {k: want["choices"]["shards"][k] for k in ("k", "margin_stations", "views_per_shard", "shared_views")}
    assert {k: got["choices"]["shards"][k] for k in layout} == layout and layout["k"] == 2
    lines = [line for name in WORKERS for line in shard_stack.logs[name].read_text().splitlines()]
    done = [line for line in lines if job_id in line and " succeeded in " in line]
    for i in range(2):  # each shard ran (to the end, once: no redelivery within VISIBILITY_S)
        assert len([x for x in done if f"splatscan.codebook.shard[{job_id}-codebook-shard{i}]" in x]) == 1, lines[-40:]
    assert len([x for x in done if "splatscan.codebook.merge[" in x]) == 1, lines[-40:]
    storage = make_storage(shard_stack.settings)
    assert not [o.key for o in storage.list(f"scans/{sid}/results/{job_id}/shards/")]  # the partials are gone


def test_more_shards_than_camera_positions_fail_the_job_readably(shard_stack, client, scan):
    auth = new_key(shard_stack.sessions, f"org-{uuid.uuid4().hex[:6]}", pepper=shard_stack.settings.api_key_pepper)
    sid = stack_mod.new_scan(client, auth, stack_mod.tar_gz(scan), "too-many")
    r = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook", "params": {"codebook": {"shards": 9}}},
                    headers=auth)
    assert r.status_code == 202, r.text
    job = shard_stack.wait_job(client, r.json()["id"], auth, timeout=120)
    assert job["status"] == "failed"
    assert "9 shards asked for but the scan has only 8 camera positions" in job["error"], job["error"]


def test_a_finished_shard_is_reused_for_the_same_inputs(tmp_path):
    """What a redelivered shard task finds: its done.json, written after its files, for the same
    inputs (the task then returns the stored summary and computes nothing); other inputs, a
    missing file or a torn done.json run the shard again."""
    from services.codebook.tasks import DONE_FILE, finished_shard, record_finished_shard, shard_inputs
    from splatscan.codebook.build import CodebookParams
    from splatscan.infra.storage import LocalStorage

    storage = LocalStorage(tmp_path / "store")
    prefix = "scans/s1/results/j1/shards/0"
    inputs = shard_inputs("s1", "j1", 0, 2, CodebookParams(shards=2))
    summary = {"shard": 0, "n_shards": 2, "views": 4, "depth_files": ["depth/v0.npy"]}
    assert finished_shard(storage, prefix, inputs) is None  # never ran
    for rel in ("partial.npz", "scan/depth/v0.npy"):
        f = tmp_path / rel.replace("/", "_")
        f.write_bytes(b"x")
        storage.put_file(f"{prefix}/{rel}", f)
    assert finished_shard(storage, prefix, inputs) is None  # its files, but not finished
    record_finished_shard(storage, prefix, inputs, summary)
    assert finished_shard(storage, prefix, inputs) == summary
    other_params = CodebookParams(shards=2, tau_overlap=0.3)
    assert finished_shard(storage, prefix, shard_inputs("s1", "j1", 0, 2, other_params)) is None
    assert finished_shard(storage, prefix, shard_inputs("s1", "j1", 0, 4, CodebookParams(shards=4))) is None
    storage.delete(f"{prefix}/scan/depth/v0.npy")
    assert finished_shard(storage, prefix, inputs) is None  # a file it names is gone
    torn = tmp_path / "torn.json"
    torn.write_text('{"inputs": ')
    storage.put_file(f"{prefix}/{DONE_FILE}", torn)
    assert finished_shard(storage, prefix, inputs) is None
