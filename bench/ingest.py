"""Ingestion throughput: panoramas per second from an equirect MP4 to 8 pinhole views.

    python bench/ingest.py [--frames 50] [--width 1024]

The baseline, measured in the same process, is PyAV decoding alone (every frame to RGB).
Writes bench/results/ingest.json."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT / "shared"))
sys.path.insert(0, str(ROOT / "bench"))


def decode_only(path: Path) -> tuple[int, float]:
    import av

    t = time.perf_counter()
    n = 0
    with av.open(str(path)) as c:
        for frame in c.decode(c.streams.video[0]):
            frame.to_ndarray(format="rgb24")
            n += 1
    return n, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--width", type=int, default=1024)
    args = ap.parse_args()
    from _capture_data import corridor_video

    from splatscan.capture.ingest import IngestParams, run_ingestion

    video, _ = corridor_video(args.frames, args.width)
    n, dt = decode_only(video)
    rows = [{"case": "PyAV decode only (baseline)", "frames": n, "seconds": dt, "frames_per_s": n / dt}]
    for size, fmt in ((args.width // 4, "png"), (768, "png"), (768, "jpg")):
        tmp = Path(tempfile.mkdtemp(prefix="bench_ingest_"))
        try:
            s = run_ingestion(video, tmp / "scan", IngestParams(fps=3.0, size=size, image_format=fmt))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        rows.append({"case": f"ingest 8 views {size}px {fmt}", "frames": s["frames"], "seconds": s["seconds"],
                     "frames_per_s": s["frames_per_s"]})
    base = rows[0]["frames_per_s"]
    for r in rows:
        r["ratio_vs_decode"] = r["frames_per_s"] / base
    out = {"video": str(video), "panorama": [args.width, args.width // 2], "rows": rows}
    res = ROOT / "bench" / "results" / "ingest.json"
    res.parent.mkdir(parents=True, exist_ok=True)
    res.write_text(json.dumps(out, indent=1))
    print(f"{'case':34s} {'frames':>6s} {'s':>8s} {'frames/s':>9s} {'x decode':>9s}")
    for r in rows:
        print(f"{r['case']:34s} {r['frames']:6d} {r['seconds']:8.2f} {r['frames_per_s']:9.2f} "
              f"{r['ratio_vs_decode']:9.3f}")


if __name__ == "__main__":
    main()
