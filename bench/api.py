"""Inventory-query throughput and latency of the API: a scan with 10,000 assets in
PostgreSQL (loopback), uvicorn serving ``services.api.app:app``, 32 concurrent clients.

    python bench/api.py [--assets 10000] [--clients 32] [--seconds 15] [--workers 1 2]
                        [--server-tree OLD_CHECKOUT] [--out PATH]

Queries mix the inventory's filters: label, minimum confidence, 3D box, each sort order and
cursor pages (limit 50). The baseline, measured in the same run, is GET /health (no
database). The database is ANALYZEd after seeding (as autovacuum would soon do), and the
clients are plain keep-alive HTTP/1.1 connections (see HttpConnection). ``--server-tree``
serves an older checkout (e.g. ``git archive`` of a commit) for before/after runs under the
same conditions; ``SPLATSCAN_API_ASYNC_READS=false`` serves the inventory through worker threads
instead of the async engine. Each worker count is one run. "per-conn req" is the fewest and
most requests one client connection completed: with several uvicorn workers the kernel hands
a burst of new connections to whichever worker accepts first, so some workers serve more
connections than others, which shows as skew there and as a longer latency tail.
Targets: p99 < 100 ms and >= 300 requests/s. Writes bench/results/api.json."""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from urllib.parse import urlencode

import numpy as np
from _results import write_json  # noqa: E402

ROOT = Path(__file__).parents[1]
PG_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
CLASSES = ["door", "window", "fire extinguisher", "exit sign", "lamp", "fire alarm", "television", "chair"]


def seed_database(schema: str, n_assets: int) -> tuple[str, str]:
    """A scan with ``n_assets`` assets (and two sightings each). Returns (scan id, API key)."""
    from sqlalchemy import insert, text

    from splatscan.infra.db import Asset, Job, Observation, Scan, make_engine, make_session_factory, migrate
    from splatscan.infra.keys import create_key

    engine = make_engine(PG_URL, schema)
    migrate(engine)
    rng = np.random.default_rng(0)
    with make_session_factory(engine).begin() as s:
        key, token = create_key(s, "bench", "bench-pepper")
        scan = Scan(org_id=key.org_id, name="bench", classes=CLASSES)
        s.add(scan)
        s.flush()
        job = Job(scan_id=scan.id, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        centre = rng.uniform([0, 0, 0], [200, 100, 3], (n_assets, 3))
        half = rng.uniform(0.05, 1.0, (n_assets, 3))
        rows = [dict(scan_id=scan.id, job_id=job.id, object_id=i + 1, label=CLASSES[i % len(CLASSES)],
                     confidence=float(rng.uniform(0, 3)), label_scores={}, n_masks=3, n_gaussians=500,
                     cx=c[0], cy=c[1], cz=c[2], min_x=c[0] - h[0], min_y=c[1] - h[1], min_z=c[2] - h[2],
                     max_x=c[0] + h[0], max_y=c[1] + h[1], max_z=c[2] + h[2])
                for i, (c, h) in enumerate(zip(centre.tolist(), half.tolist(), strict=False))]
        s.execute(insert(Asset), rows)
        ids = [r[0] for r in s.execute(Asset.__table__.select().with_only_columns(Asset.id)
                                       .where(Asset.scan_id == scan.id))]
        s.execute(insert(Observation), [dict(asset_id=a, view=f"f{k:04d}_c{k % 8}", x=10.0, y=20.0, w=30.0, h=40.0,
                                             score=0.8, source="mask") for a in ids for k in (a % 97, a % 89)])
        scan.inventory_job_id = job.id
        sid = scan.id
    with engine.begin() as conn:  # what autovacuum does soon after a bulk import: plans need row counts
        conn.execute(text("ANALYZE"))
    engine.dispose()
    return sid, token


def queries(sid: str, rng: random.Random):
    """An endless mix of inventory queries (path, params)."""
    base = f"/v1/scans/{sid}/assets"
    while True:
        k = rng.randrange(6)
        sort = rng.choice(["-confidence", "confidence", "id", "label"])
        if k == 0:
            yield base, {"limit": 50, "sort": sort}
        elif k == 1:
            yield base, {"limit": 50, "label": rng.choice(CLASSES), "sort": "-confidence"}
        elif k == 2:
            yield base, {"limit": 50, "min_confidence": round(rng.uniform(0, 2.5), 2)}
        elif k == 3:
            x, y = rng.uniform(0, 180), rng.uniform(0, 80)
            yield base, {"limit": 50, "box": f"{x},{y},0,{x + 20},{y + 20},3"}
        elif k == 4:
            yield base, {"limit": 50, "label": rng.choice(CLASSES), "min_confidence": 1.0, "sort": "id"}
        else:
            yield f"{base}/{rng.randrange(1, 10001)}", {}


class HttpConnection:
    """One keep-alive HTTP/1.1 connection, GET only. The load generator shares two cores with
    the server: a general client (httpx) spends more CPU per request than the API route does,
    which would measure the client. This one only frames requests and responses."""

    def __init__(self, host: str, port: int, headers: dict[str, str]):
        self.host, self.port = host, port
        self.head = "".join(f"{k}: {v}\r\n" for k, v in {"Host": f"{host}:{port}", **headers}.items())
        self.reader = self.writer = None

    async def get(self, path: str, params: dict) -> tuple[int, dict, bytes]:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        target = f"{path}?{urlencode(params, doseq=True)}" if params else path
        self.writer.write(f"GET {target} HTTP/1.1\r\n{self.head}\r\n".encode())
        head = (await self.reader.readuntil(b"\r\n\r\n")).decode("latin-1").split("\r\n")
        status = int(head[0].split()[1])
        headers = {k.strip().lower(): v.strip() for k, _, v in (h.partition(":") for h in head[1:] if h)}
        if headers.get("transfer-encoding", "").lower() == "chunked":
            body = b""
            while size := int((await self.reader.readuntil(b"\r\n")).split(b";")[0], 16):
                body += (await self.reader.readexactly(size + 2))[:-2]
            await self.reader.readuntil(b"\r\n")
        else:
            body = await self.reader.readexactly(int(headers.get("content-length", 0)))
        if headers.get("connection", "").lower() == "close":
            await self.close()
        return status, headers, body

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.reader = self.writer = None


async def load(url: str, headers: dict, make_queries, clients: int, seconds: float, follow_cursor: bool):
    host, port = url.split("//")[1].split(":")
    latencies: list[float] = []
    per_client = [0] * clients  # requests each connection completed: a skew shows uneven serving
    errors = 0
    deadline = time.perf_counter() + seconds

    async def client(i: int):
        nonlocal errors
        gen = make_queries(random.Random(i))
        c = HttpConnection(host, int(port), headers)
        try:
            while time.perf_counter() < deadline:
                path, params = next(gen)
                t0 = time.perf_counter()
                status, hdrs, body = await c.get(path, params)
                latencies.append(time.perf_counter() - t0)
                per_client[i] += 1
                if status != 200:
                    errors += 1
                elif follow_cursor and path.endswith("/assets"):
                    cur = json.loads(body).get("next_cursor")
                    if cur and random.random() < 0.5:  # a second page through the cursor
                        t0 = time.perf_counter()
                        status, _, _ = await c.get(path, {**params, "cursor": cur})
                        latencies.append(time.perf_counter() - t0)
                        errors += status != 200
        finally:
            await c.close()

    t0 = time.perf_counter()
    await asyncio.gather(*(client(i) for i in range(clients)))
    wall = time.perf_counter() - t0
    lat = np.array(latencies) * 1000
    return {"requests": len(lat), "errors": errors, "seconds": wall, "rps": len(lat) / wall,
            "p50_ms": float(np.percentile(lat, 50)), "p90_ms": float(np.percentile(lat, 90)),
            "p99_ms": float(np.percentile(lat, 99)), "max_ms": float(lat.max()),
            "mean_ms": float(lat.mean()), "client_requests_min": min(per_client),
            "client_requests_max": max(per_client)}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_up(url: str, timeout: float = 60) -> None:
    import httpx

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/health", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            time.sleep(0.3)
    raise RuntimeError("uvicorn did not come up")


def serve_and_load(args, env: dict, workers: int, sid: str, token: str) -> dict:
    """One uvicorn with ``workers`` processes: the /health baseline, then the inventory mix."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    server = subprocess.Popen([sys.executable, "-m", "uvicorn", "services.api.app:app", "--host", "127.0.0.1",
                               "--port", str(port), "--workers", str(workers), "--log-level", "warning",
                               "--no-access-log", "--loop", "uvloop", "--http", "httptools"],
                              cwd=args.server_tree, env=env)
    try:
        wait_up(url)
        headers = {"Authorization": f"Bearer {token}"}
        asyncio.run(load(url, headers, lambda r: queries(sid, r), args.clients, 2.0, True))  # warm up
        health = asyncio.run(load(url, {}, lambda r: iter(lambda: ("/health", {}), None), args.clients,
                                  args.seconds / 3, False))
        inv = asyncio.run(load(url, headers, lambda r: queries(sid, r), args.clients, args.seconds, True))
    finally:
        server.terminate()
        server.wait(timeout=20)
    return {"uvicorn_workers": workers, "inventory": inv, "baseline_health": health,
            "ratio_rps_vs_health": inv["rps"] / health["rps"],
            "meets_targets": inv["p99_ms"] < 100 and inv["rps"] >= 300 and inv["errors"] == 0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--assets", type=int, default=10_000)
    ap.add_argument("--clients", type=int, default=32)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                    help="uvicorn worker process counts, one run each")
    ap.add_argument("--server-tree", type=Path, default=ROOT,
                    help="serve the API from this source tree (an older checkout, for before/after runs)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "api.json")
    args = ap.parse_args()

    from splatscan.infra.db import drop_schema, make_engine

    schema = f"bench_{uuid.uuid4().hex[:8]}"
    sid, token = seed_database(schema, args.assets)
    tmp = tempfile.mkdtemp(prefix="bench-api-")
    env = {**os.environ, "SPLATSCAN_DATABASE_URL": PG_URL, "SPLATSCAN_DATABASE_SCHEMA": schema,
           "SPLATSCAN_API_KEY_PEPPER": "bench-pepper", "SPLATSCAN_STORAGE__ROOT": f"{tmp}/objects",
           "SPLATSCAN_WORK_DIR": f"{tmp}/work",
           "PYTHONPATH": os.pathsep.join([str(args.server_tree), str(args.server_tree / "shared")]),
           # the per-key rate limit (services/api/middleware.py) would cap one key at 20 req/s:
           # this measures the query path, so it is lifted
           "SPLATSCAN_RATE_LIMIT_PER_S": "1000000", "SPLATSCAN_RATE_LIMIT_BURST": "1000000"}
    runs = []
    try:
        for workers in args.workers:
            runs.append(serve_and_load(args, env, workers, sid, token))
    finally:
        admin = make_engine(PG_URL)
        drop_schema(admin, schema)
        admin.dispose()
    result = {"server_tree": str(args.server_tree), "assets": args.assets, "clients": args.clients,
              "cpus": os.cpu_count(), "load_average_1m": os.getloadavg()[0], "runs": runs,
              "targets": {"p99_ms": 100, "rps": 300}}
    out = args.out
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, result, indent=1)
    print(f"{'workers':>7} {'query':<20}{'req/s':>8}{'p50 ms':>8}{'p90 ms':>8}{'p99 ms':>8}{'max ms':>8}"
          f"{'per-conn req':>14}{'errors':>7}")
    for run in runs:
        for name, r in (("GET /health (base)", run["baseline_health"]), ("inventory queries", run["inventory"])):
            print(f"{run['uvicorn_workers']:>7} {name:<20}{r['rps']:>8.0f}{r['p50_ms']:>8.1f}{r['p90_ms']:>8.1f}"
                  f"{r['p99_ms']:>8.1f}{r['max_ms']:>8.1f}{r['client_requests_min']:>7}-{r['client_requests_max']:<6}"
                  f"{r['errors']:>7}")
        print(f"{'':>8}targets p99 < 100 ms and >= 300 req/s: {'met' if run['meets_targets'] else 'NOT met'} "
              f"(inventory/health throughput {run['ratio_rps_vs_health']:.2f})")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
