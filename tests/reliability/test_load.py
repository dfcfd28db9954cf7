"""Load, reduced: a few small scans submitted at once to the live stack (real workers) all
complete with correct inventories. The 20-scan run with API latency is bench/load.py."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from fabricate import OBJECTS
from stack import assert_one_complete_inventory, fabricated_archive, new_scan

N_SCANS = 3


def test_scans_submitted_at_once_all_complete_with_correct_inventories(live_stack, live_api, live_auth, tmp_path):
    client, _ = live_api
    sids = [new_scan(client, live_auth, fabricated_archive(tmp_path, seed=10 + i), f"load-{i}") for i in range(N_SCANS)]

    def submit(sid):
        r = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook"}, headers=live_auth)
        assert r.status_code == 202, r.text
        return r.json()["id"]

    with ThreadPoolExecutor(N_SCANS) as pool:
        jobs = list(pool.map(submit, sids))
    for sid, job_id in zip(sids, jobs, strict=False):
        job = live_stack.wait_job(client, job_id, live_auth, timeout=120)
        assert job["status"] == "succeeded", (job["error"], job["stage_runs"])
        items = assert_one_complete_inventory(live_stack, client, sid, job_id, live_auth)
        # the fabricated objects, each found once, its centre over its true box (x, y: the
        # fabricated views all look along +z, so depth is the least constrained axis)
        assert sorted(a["label"] for a in items) == sorted(o[1] for o in OBJECTS)
        for a in items:
            _, _, lo, hi, _ = next(o for o in OBJECTS if o[1] == a["label"])
            assert all(lo[k] - 0.2 <= a["center"][k] <= hi[k] + 0.2 for k in range(2)), (a, lo, hi)


def test_worker_logs_hold_no_secrets(live_stack):
    """The workers ran every job above, holding the pepper and the S3 secret (their environment
    carries both): their logs name neither, nor any API key."""
    text = "\n".join(p.read_text() for p in live_stack.logs.values())
    assert "ready." in text  # the logs were written
    for stage in live_stack.logs:
        env = live_stack.env(stage)
        assert live_stack.settings.api_key_pepper in env.values()
        assert live_stack.settings.storage.secret_key in env.values()
    for secret in (live_stack.settings.api_key_pepper, live_stack.settings.storage.secret_key):
        assert secret not in text
    assert "ssk_" not in text
