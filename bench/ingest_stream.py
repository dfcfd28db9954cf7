"""The ingestion worker's peak disk and memory against the video's size: the video decoded
straight from the object store in ranges (``splatscan.infra.ranged.StoreVideo``, as the worker
does) against the older way, a local copy of the whole object first, in the same run.

    python bench/ingest_stream.py [--size-mib 1024] [--frames 24] [--view-size 256] [--out PATH]

The video: the synthetic textured room (``capture.synthetic_video``), ``--frames`` frames at
1024x512, grown to ``--size-mib`` with a trailing ``free`` box (``pad_mp4``: bytes every reader
skips; the checksum reads them all, the decoder only the stream), kept in a local folder store.
Each case runs in a child process: its peak RSS (``wait4``), and the peak size of its work
folder (sampled every 0.1 s) next to what it leaves there (the views). Writes
bench/results/ingest_stream.json and prints a table."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "shared"))
sys.path.insert(0, str(ROOT / "bench"))
MiB = 1024 * 1024
KEY = "scans/bench/source/video.mp4"


def _tree_bytes(root: Path) -> int:
    total = 0
    for dirpath, _, files in os.walk(root):
        for f in files:
            try:
                total += os.lstat(os.path.join(dirpath, f)).st_size
            except FileNotFoundError:
                pass
    return total


def child(store: str, work: str, mode: str, view_size: int) -> None:
    """One ingestion: ``stream`` (ranges from the store) or ``copy`` (the whole object first)."""
    from splatscan.capture.ingest import IngestParams, run_ingestion
    from splatscan.infra.ranged import StoreVideo
    from splatscan.infra.storage import LocalStorage

    storage = LocalStorage(store)
    size = storage.stat(KEY).size
    work_dir = Path(work)
    params = IngestParams(fps=3.0, size=view_size, image_format="jpg")
    t0 = time.perf_counter()
    if mode == "stream":
        source = StoreVideo(storage, KEY, size)
        summary = run_ingestion(source, work_dir / "scan", params)
        digest = source.sha256()
        read = source.bytes_read
    else:
        local = work_dir / "video.mp4"
        storage.get_file(KEY, local)
        summary = run_ingestion(local, work_dir / "scan", params)
        from splatscan.hashing import file_sha256

        digest, read = file_sha256(local), size
    print(json.dumps({"seconds": round(time.perf_counter() - t0, 2), "frames": summary.get("frames"),
                      "views": summary.get("views"), "sha256": digest, "bytes_read": read}))


def run_case(store: Path, mode: str, view_size: int) -> dict:
    work = Path(tempfile.mkdtemp(prefix=f"ingest-{mode}-"))
    proc = subprocess.Popen([sys.executable, __file__, "--child", mode, "--store", str(store), "--work", str(work),
                             "--view-size", str(view_size)], stdout=subprocess.PIPE, text=True)
    peak, done = 0, threading.Event()

    def sample() -> None:
        nonlocal peak
        while not done.is_set():
            peak = max(peak, _tree_bytes(work))
            time.sleep(0.1)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    _, status, usage = os.wait4(proc.pid, 0)
    done.set()
    sampler.join()
    out = proc.stdout.read() if proc.stdout else ""
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{mode}: the child failed ({proc.returncode})")
    result = json.loads(out.strip().splitlines()[-1])
    left = _tree_bytes(work / "scan")
    shutil.rmtree(work, ignore_errors=True)
    return {"mode": mode, **result, "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
            "peak_work_disk_mib": round(peak / MiB, 1), "views_disk_mib": round(left / MiB, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size-mib", type=int, default=1024)
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--view-size", type=int, default=256)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "ingest_stream.json")
    ap.add_argument("--child", choices=("stream", "copy"))
    ap.add_argument("--store")
    ap.add_argument("--work")
    args = ap.parse_args()
    if args.child:
        child(args.store, args.work, args.child, args.view_size)
        return
    from _results import write_json

    from splatscan.capture.synthetic_video import TexturedRoom, make_synthetic_video, pad_mp4
    from splatscan.hashing import file_sha256
    from splatscan.infra.storage import LocalStorage

    tmp = Path(tempfile.mkdtemp(prefix="ingest-stream-"))
    try:
        video = tmp / "room.mp4"
        make_synthetic_video(TexturedRoom(n_frames=args.frames, seed=1), video, width=1024, fps=3.0)
        stream_bytes = video.stat().st_size
        pad_mp4(video, args.size_mib * MiB)
        sha = file_sha256(video)
        store = tmp / "store"
        LocalStorage(store).put_file(KEY, video)
        video.unlink()
        rows = [run_case(store, mode, args.view_size) for mode in ("copy", "stream")]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for r in rows:
        r["sha256_matches"] = r.pop("sha256") == sha
        r["peak_disk_over_video"] = round(r["peak_work_disk_mib"] / args.size_mib, 3)
    copy, stream = rows
    doc = {"benchmark": "ingest_stream", "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "cpus": os.cpu_count(), "video_mib": args.size_mib, "video_stream_mib": round(stream_bytes / MiB, 2),
           "frames": args.frames, "view_size": args.view_size, "rows": rows,
           "ratios_stream_over_copy": {k: round(stream[k] / max(copy[k], 1e-9), 3)
                                       for k in ("peak_work_disk_mib", "peak_rss_mib", "seconds")},
           "note": ("the video is a real synthetic 360° video grown to its size with a trailing free box (read by "
                    "the checksum, skipped by the decoder); peak disk is the worker's work folder, views included")}
    write_json(args.out, doc)
    print(f"{'mode':8} {'s':>7} {'peak RSS MiB':>13} {'peak disk MiB':>14} {'views MiB':>10} {'disk/video':>11} sha")
    for r in rows:
        print(f"{r['mode']:8} {r['seconds']:7.1f} {r['peak_rss_mib']:13.1f} {r['peak_work_disk_mib']:14.1f} "
              f"{r['views_disk_mib']:10.1f} {r['peak_disk_over_video']:11.3f} {r['sha256_matches']}")


if __name__ == "__main__":
    main()
