"""Throughput of the resumable video upload (`splatscan upload`'s client, POST/GET
/v1/scans/{id}/video/uploads) against a single PUT of the same file, on loopback, for both
stores: moto's S3 server (parts to pre-signed URLs; the single PUT is one pre-signed PUT of
the whole object) and the local folder store (parts through the API's signed part route;
the single PUT is the API's streamed `PUT /v1/scans/{id}/video`, timed until its answer —
a generated file is not a video, so the answer is the probe's 422, a few milliseconds after
the last byte). Also the resume: the client cut off at 60 % and run again; what it sent.

    python bench/upload.py [--size-mib 1024] [--part-mib 16] [--parallel 1 4] [--out PATH]

Needs PostgreSQL on 127.0.0.1:5432 (database `test`, a schema of its own, dropped after).
Writes bench/results/upload.json and prints a table."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT / "tests" / "services"))
MiB = 1024 * 1024


class _Cut(Exception):
    pass


def _serve(app):
    import uvicorn
    from fixtures import free_port

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", lifespan="on"))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.05)
    return server, f"http://127.0.0.1:{port}"


def _generate(path: Path, size: int) -> str:
    digest = hashlib.sha256()
    with open(path, "wb") as f:
        left = size
        while left:
            chunk = os.urandom(min(16 * MiB, left))
            digest.update(chunk)
            f.write(chunk)
            left -= len(chunk)
    return digest.hexdigest()


def _new_scan(url: str, auth: dict) -> str:
    import httpx

    return httpx.post(f"{url}/v1/scans", json={"name": "bench", "classes": ["door"]}, headers=auth).json()["id"]


def _single_put(app, url: str, auth: dict, video: Path, backend: str) -> dict:
    import httpx

    sid = _new_scan(url, auth)
    size = video.stat().st_size
    with open(video, "rb") as f:
        start = time.monotonic()
        if backend == "s3":
            storage = app.state.storage
            from datetime import timedelta

            put_url = storage.public.get_presigned_url("PUT", storage.bucket, f"scans/{sid}/source/single.mp4",
                                                       timedelta(hours=1))
            r = httpx.put(put_url, content=f, headers={"Content-Length": str(size)}, timeout=600)
        else:
            r = httpx.put(f"{url}/v1/scans/{sid}/video", content=f, headers={**auth, "Content-Length": str(size)},
                          timeout=600)
        seconds = time.monotonic() - start
    return {"path": "single PUT", "parallel": 1, "status": r.status_code, "seconds": round(seconds, 2),
            "MiB_per_s": round(size / MiB / seconds, 1)}


def _resumable(url: str, token: str, auth: dict, video: Path, part: int, parallel: int, state: Path) -> dict:
    from splatscan.cli.upload import upload_video

    sid = _new_scan(url, auth)
    result = upload_video(url, token, sid, video, parallel=parallel, part_size=part, state_dir=state)
    size = video.stat().st_size
    return {"path": "resumable", "parallel": parallel, "seconds": round(result.seconds, 2),
            "MiB_per_s": round(size / MiB / result.seconds, 1), "parts": result.parts_sent,
            "note": "seconds include the client's SHA-256 of the file (the sha256 row)"}


def _resume(app, url: str, token: str, auth: dict, video: Path, part: int, parallel: int, state: Path,
            sha: str) -> dict:
    from splatscan.cli.upload import upload_video

    sid = _new_scan(url, auth)

    def cut(done: int, total: int) -> None:
        if done >= 0.6 * total:
            raise _Cut

    try:
        upload_video(url, token, sid, video, parallel=parallel, part_size=part, state_dir=state, progress=cut)
    except _Cut:
        pass
    result = upload_video(url, token, sid, video, parallel=parallel, part_size=part, state_dir=state)
    digest = hashlib.sha256()
    with app.state.storage.open(result.key) as f:
        while chunk := f.read(8 * MiB):
            digest.update(chunk)
    size = video.stat().st_size
    return {"path": "resumed at 60 %", "parallel": parallel, "parts_stored_at_resume": result.parts_already,
            "bytes_sent_after_resume": result.bytes_sent,
            "fraction_sent_after_resume": round(result.bytes_sent / size, 3),
            "limit_fraction": round(0.45 + part / size, 3), "sha256_identical": digest.hexdigest() == sha}


def _run_backend(backend: str, args, settings, sessions, video: Path, sha: str, tmp: Path) -> list[dict]:
    from fixtures import RecordingEnqueuer, new_key

    from services.api.app import create_app

    update = {"max_upload_bytes": 64 * 1024 * MiB}
    if backend == "s3":
        from fixtures import free_port
        from moto.server import ThreadedMotoServer

        from splatscan.infra.settings import StorageSettings

        port = free_port()
        moto = ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
        moto.start()
        update["storage"] = StorageSettings(backend="s3", endpoint=f"127.0.0.1:{port}", access_key="testing",
                                            secret_key="testing", bucket="bench-upload", region="us-east-1")
    else:
        update["storage"] = settings.storage.model_copy(update={"root": tmp / "objects"})
    app = create_app(settings.model_copy(update=update), enqueuer=RecordingEnqueuer(), sessions=sessions)
    server, url = _serve(app)
    auth = new_key(sessions, f"bench-{uuid.uuid4().hex[:6]}", pepper=settings.api_key_pepper)
    token = auth["Authorization"].split()[1]
    part = args.part_mib * MiB
    from splatscan.hashing import file_sha256

    start = time.monotonic()
    file_sha256(video)
    hashing = time.monotonic() - start
    rows = [_single_put(app, url, auth, video, backend),
            {"path": "sha256 (client)", "parallel": 1, "seconds": round(hashing, 2),
             "MiB_per_s": round(video.stat().st_size / MiB / hashing, 1)}]
    for n in args.parallel:
        rows.append(_resumable(url, token, auth, video, part, n, tmp / f"state-{backend}-{n}"))
    rows.append(_resume(app, url, token, auth, video, part, max(args.parallel), tmp / f"state-{backend}-r", sha))
    server.should_exit = True
    if backend == "s3":
        moto.stop()
    return [{"store": backend, **r} for r in rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size-mib", type=int, default=1024)
    ap.add_argument("--part-mib", type=int, default=16)
    ap.add_argument("--parallel", type=int, nargs="+", default=[1, 4])
    ap.add_argument("--stores", nargs="+", default=["local", "s3"], choices=["local", "s3"])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "upload.json")
    args = ap.parse_args()

    from fixtures import PG_URL, drop_test_schema

    from splatscan.infra.db import make_engine, make_session_factory, migrate
    from splatscan.infra.settings import Settings, StorageSettings

    schema = f"bench_{uuid.uuid4().hex[:8]}"
    engine = make_engine(PG_URL, schema)
    migrate(engine)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-upload-") as d:
        tmp = Path(d)
        settings = Settings(environment="test", database_url=PG_URL, database_schema=schema,
                            storage=StorageSettings(backend="local", root=tmp / "objects"), work_dir=tmp / "work",
                            api_key_pepper="bench-pepper-0123456789", rate_limit_per_s=1000, rate_limit_burst=1000)
        video = tmp / "site.mp4"
        sha = _generate(video, args.size_mib * MiB)
        try:
            for backend in args.stores:
                rows += _run_backend(backend, args, settings, make_session_factory(engine), video, sha, tmp)
        finally:
            drop_test_schema(engine, schema)
    out = {"size_bytes": args.size_mib * MiB, "part_bytes": args.part_mib * MiB, "cpus": os.cpu_count(),
           "loopback": True, "rows": rows,
           "note": "2-core machine shared with other work; moto keeps objects in memory (single-threaded server)"}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"{'store':6} {'path':18} {'par':>3} {'s':>8} {'MiB/s':>7}  other")
    for r in rows:
        other = {k: v for k, v in r.items() if k not in ("store", "path", "parallel", "seconds", "MiB_per_s")}
        print(f"{r['store']:6} {r['path']:18} {r['parallel']:>3} {r.get('seconds', ''):>8} "
              f"{r.get('MiB_per_s', ''):>7}  {other}")


if __name__ == "__main__":
    main()
