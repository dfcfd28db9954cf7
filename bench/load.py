"""Load: N small synthetic scans (default 20) submitted at once to the full stack -- uvicorn
serving the API, PostgreSQL, the real Redis, an S3 endpoint (moto), real Celery codebook
workers -- all must complete with correct inventories; API latency is measured while they
run and compared with the same requests on the idle stack (the baseline, same process).

    python bench/load.py [--scans 20] [--workers 2] [--probe-clients 4]

Each scan is the fabricated 4-view scan of tests/services/fabricate.py (three box objects
with their masks), imported as a reconstruction; each job runs the codebook stage. Writes
bench/results/load.json and prints a table."""

from __future__ import annotations

import argparse
import socket
import statistics
import sys
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "reliability"))
sys.path.insert(0, str(ROOT / "tests" / "services"))
from _results import write_json  # noqa: E402

PG_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
REDIS_DB = 12


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))] if xs else float("nan")


def _stats(ms: list[float]) -> dict:
    return {"n": len(ms), "p50_ms": _pct(ms, 0.5), "p95_ms": _pct(ms, 0.95), "p99_ms": _pct(ms, 0.99),
            "mean_ms": statistics.fmean(ms) if ms else float("nan")}


class Prober:
    """Clients that keep issuing the inventory/job reads a dashboard makes; latency in ms."""

    def __init__(self, base: str, auth: dict, targets: list[tuple[str, str]], clients: int):
        self.base, self.auth, self.targets, self.clients = base, auth, targets, clients
        self.ms: list[float] = []
        self.errors = 0
        self.stop = threading.Event()
        self._lock = threading.Lock()

    def _loop(self, k: int) -> None:
        import httpx

        with httpx.Client(base_url=self.base, headers=self.auth, timeout=30) as c:
            i = k
            while not self.stop.is_set():
                sid, job = self.targets[i % len(self.targets)]
                path = (f"/v1/scans/{sid}", f"/v1/jobs/{job}", f"/v1/scans/{sid}/assets/summary",
                        f"/v1/scans/{sid}/assets")[i % 4] if job else f"/v1/scans/{sid}"
                t0 = time.perf_counter()
                r = c.get(path)
                dt = (time.perf_counter() - t0) * 1000
                with self._lock:
                    self.ms.append(dt)
                    self.errors += r.status_code >= 500
                i += self.clients

    def run_for(self, seconds: float | None = None) -> Prober:
        threads = [threading.Thread(target=self._loop, args=(k,), daemon=True) for k in range(self.clients)]
        for t in threads:
            t.start()
        self._threads = threads
        if seconds is not None:
            time.sleep(seconds)
            self.finish()
        return self

    def finish(self) -> None:
        self.stop.set()
        for t in self._threads:
            t.join(timeout=30)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scans", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2, help="codebook worker processes")
    ap.add_argument("--probe-clients", type=int, default=4)
    ap.add_argument("--timeout", type=float, default=900.0)
    args = ap.parse_args()

    import logging

    import httpx
    import uvicorn

    logging.getLogger("werkzeug").setLevel(logging.WARNING)  # moto's request lines

    import stack as st
    from fabricate import OBJECTS

    from services.api.app import create_app
    from splatscan.infra.db import drop_schema, make_engine, make_session_factory, migrate
    from splatscan.infra.keys import create_key
    from splatscan.infra.settings import Settings, StorageSettings

    st.ensure_redis()
    schema = f"load_{uuid.uuid4().hex[:10]}"
    engine = make_engine(PG_URL, schema)
    migrate(engine)
    sessions = make_session_factory(engine)
    moto = st.MotoS3(_free_port())
    moto.start()
    tmp = Path(__import__("tempfile").mkdtemp(prefix="splatscan-load-"))
    settings = Settings(environment="test", database_url=PG_URL, database_schema=schema,
                        storage=StorageSettings(backend="s3", endpoint=moto.endpoint, access_key="load",
                                                secret_key="load-secret", bucket=f"load-{uuid.uuid4().hex[:8]}",
                                                region="us-east-1"),
                        broker_url=f"redis://127.0.0.1:6379/{REDIS_DB}", queue_prefix=f"load-{uuid.uuid4().hex[:8]}",
                        work_dir=tmp / "api-work", api_key_pepper="load-pepper", max_upload_bytes=64 * 1024 * 1024,
                        rate_limit_per_s=10_000, rate_limit_burst=10_000)
    stack = st.Stack(settings, sessions, engine, moto, tmp)
    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(settings, sessions=sessions), host="127.0.0.1", port=port,
                                           log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    base = f"http://127.0.0.1:{port}"
    result: dict = {}
    try:
        for k in range(args.workers):
            stack.start_worker("codebook") if k == 0 else _extra_worker(stack, k)
        with sessions.begin() as s:
            _, token = create_key(s, "load-org", settings.api_key_pepper)
        auth = {"Authorization": f"Bearer {token}"}
        while True:
            try:
                if httpx.get(f"{base}/health").status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.2)
        client = httpx.Client(base_url=base, headers=auth, timeout=120)
        print(f"uploading {args.scans} scans ...", flush=True)
        sids = []
        for i in range(args.scans):
            sid = client.post("/v1/scans", json={"name": f"load-{i}", "classes": [o[1] for o in OBJECTS]}).json()["id"]
            r = client.put(f"/v1/scans/{sid}/reconstruction", content=st.fabricated_archive(tmp, seed=i))
            assert r.status_code == 200, r.text
            sids.append(sid)

        idle = Prober(base, auth, [(s, None) for s in sids], args.probe_clients).run_for(5.0)
        print(f"idle: {len(idle.ms)} requests", flush=True)

        t0 = time.monotonic()
        def submit(sid):
            t = time.perf_counter()
            r = client.post(f"/v1/scans/{sid}/jobs", json={"to_stage": "codebook"})
            return (time.perf_counter() - t) * 1000, r

        with ThreadPoolExecutor(args.scans) as pool:  # all at once
            submits = list(pool.map(submit, sids))
        submit_ms = [ms for ms, _ in submits]
        jobs = [r.json()["id"] for _, r in submits]
        assert all(r.status_code == 202 for _, r in submits), [r.text for _, r in submits if r.status_code != 202]
        loaded = Prober(base, auth, list(zip(sids, jobs, strict=False)), args.probe_clients).run_for()
        done: dict[str, dict] = {}
        while len(done) < len(jobs) and time.monotonic() - t0 < args.timeout:
            for j in jobs:
                if j not in done:
                    job = client.get(f"/v1/jobs/{j}").json()
                    if job["status"] in ("succeeded", "failed", "cancelled"):
                        done[j] = {**job, "_t": time.monotonic() - t0}
            time.sleep(0.5)
        wall = time.monotonic() - t0
        loaded.finish()

        correct = 0
        for sid, j in zip(sids, jobs, strict=False):
            if done.get(j, {}).get("status") != "succeeded":
                continue
            items = client.get(f"/v1/scans/{sid}/assets", params={"sort": "id", "limit": 100}).json()["items"]
            labels_ok = sorted(a["label"] for a in items) == sorted(o[1] for o in OBJECTS)
            summary = client.get(f"/v1/scans/{sid}/assets/summary").json()
            correct += labels_ok and summary["job_id"] == j and summary["total"] == len(OBJECTS)
        result = {
            "n_scans": args.scans, "codebook_workers": args.workers, "probe_clients": args.probe_clients,
            "succeeded": sum(d.get("status") == "succeeded" for d in done.values()), "correct_inventories": correct,
            "wall_s": wall, "scans_per_min": 60 * len(done) / wall if wall else None,
            "job_completion_s": {"p50": _pct([d["_t"] for d in done.values()], 0.5),
                                 "p95": _pct([d["_t"] for d in done.values()], 0.95),
                                 "max": max([d["_t"] for d in done.values()], default=float("nan"))},
            "submit_ms": _stats(submit_ms),
            "latency_idle": _stats(idle.ms), "latency_under_load": _stats(loaded.ms),
            "errors_5xx": idle.errors + loaded.errors,
        }
        li, ll = result["latency_idle"], result["latency_under_load"]
        result["ratio_p50"] = ll["p50_ms"] / li["p50_ms"]
        result["ratio_p95"] = ll["p95_ms"] / li["p95_ms"]
    finally:
        server.should_exit = True
        stack.stop_all()
        st.ensure_redis()
        stack.clean_redis()
        moto.stop()
        engine.dispose()
        admin = make_engine(PG_URL)
        drop_schema(admin, schema)
        admin.dispose()

    out = ROOT / "bench" / "results" / "load.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, result, indent=2)
    li, ll = result["latency_idle"], result["latency_under_load"]
    print(f"\n{result['n_scans']} scans, {args.workers} codebook worker(s): {result['succeeded']} succeeded, "
          f"{result['correct_inventories']} correct inventories, {result['wall_s']:.1f} s "
          f"({result['scans_per_min']:.1f} scans/min), 5xx: {result['errors_5xx']}")
    print(f"{'API reads':<22}{'n':>7}{'p50 ms':>10}{'p95 ms':>10}{'p99 ms':>10}")
    for name, s in (("idle (baseline)", li), ("under load", ll)):
        print(f"{name:<22}{s['n']:>7}{s['p50_ms']:>10.1f}{s['p95_ms']:>10.1f}{s['p99_ms']:>10.1f}")
    print(f"{'ratio load/idle':<22}{'':>7}{result['ratio_p50']:>10.2f}{result['ratio_p95']:>10.2f}")
    print(f"job submit (20 at once) p50 {result['submit_ms']['p50_ms']:.0f} ms, "
          f"p95 {result['submit_ms']['p95_ms']:.0f} ms; job completion p50 {result['job_completion_s']['p50']:.1f} s, "
          f"max {result['job_completion_s']['max']:.1f} s")
    print(f"wrote {out}")


def _extra_worker(stack, k: int) -> None:
    """A further codebook worker process (own work dir, unique node name)."""
    import subprocess

    env = stack.env("codebook")
    env["SPLATSCAN_WORK_DIR"] = str(stack.base / f"work-codebook-{k}")
    log = stack.base / f"codebook-{k}.log"
    stack.logs[f"codebook-{k}"] = log
    with open(log, "a") as f:
        stack.procs[f"codebook-{k}"] = subprocess.Popen(
            [sys.executable, str(ROOT / "tests" / "reliability" / "pause_worker.py"), "codebook", "--pool", "solo",
             "-n", f"codebook{k}.{stack.settings.queue_prefix}@%h"],
            cwd=ROOT, env=env, stdout=f, stderr=subprocess.STDOUT, start_new_session=True)


if __name__ == "__main__":
    main()
