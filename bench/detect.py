"""Detection throughput: views/s and peak memory, to size detection workers.

    python bench/detect.py [--views 12] [--size 128] [--full-cpu] [--gpu-batches 1,2,4,8]

- CPU, tiny random-weight OWLv2 + SAM saved and loaded like the real ones, through
  ``run_detection`` on a scan of ``--views`` blob images (``--size`` px), batch 1 and 4; each
  configuration in its own process so its peak RSS is its own.
- ``--full-cpu``: one 768x768 view through the full-size OWLv2-B/16 and SAM ViT-B architectures
  (random weights, ~30-60 s on a laptop core), stage by stage.
- CUDA, when available: the paper's OWLv2-L/14 + SAM ViT-H (random weights) on 768x768 views,
  batch sizes ``--gpu-batches``, ``--gpu-boxes`` boxes per view (the SAM decoder's load),
  views/s and peak allocated GPU memory.

Random weights make the detections meaningless but the compute the real one. Ratios are
against batch 1 measured in the same run. Writes bench/results/detect.json.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import resource
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from _results import write_json  # noqa: E402

CLASSES = ["door", "drinking fountain", "exit sign", "fire alarm", "fire extinguisher", "lamp", "television",
           "window"]  # the paper's Cory 3rd floor list
OWLV2_L14 = dict(text=dict(hidden_size=768, intermediate_size=3072, num_hidden_layers=12, num_attention_heads=12),
                 vision=dict(hidden_size=1024, intermediate_size=4096, num_hidden_layers=24, num_attention_heads=16,
                             patch_size=14, image_size=960), projection_dim=768)
OWLV2_B16 = dict(text=dict(hidden_size=512, intermediate_size=2048, num_hidden_layers=12, num_attention_heads=8),
                 vision=dict(hidden_size=768, intermediate_size=3072, num_hidden_layers=12, num_attention_heads=12,
                             patch_size=16, image_size=960), projection_dim=512)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _tiny_run(args: tuple) -> dict:
    """One run_detection of the tiny models (in a fresh process)."""
    models, views, size, batch = args
    import torch

    from splatscan.detect.run import DetectParams, run_detection
    from splatscan.detect.tiny import make_tiny_scan

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        make_tiny_scan(Path(tmp) / "scan", [(f"v{i:04d}", size, size) for i in range(views)], CLASSES)
        rss0 = _peak_rss_mb()
        t0 = time.perf_counter()
        s = run_detection(Path(tmp) / "scan", DetectParams(owlv2=models["owlv2"], sam=models["sam"], batch=batch,
                                                          box_threshold=0.2))
        total = time.perf_counter() - t0
    return {"device": "cpu", "models": "tiny", "batch": batch, "views": views, "size": size,
            "views_per_s": s["views_per_s"], "seconds_with_load": total, "masks": s["masks"],
            "peak_rss_mb": _peak_rss_mb(), "rss_before_mb": rss0}


def bench_tiny(views: int, size: int, batches=(1, 4)) -> list[dict]:
    from splatscan.detect.tiny import make_tiny_owlv2, make_tiny_sam

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        models = {"owlv2": str(make_tiny_owlv2(Path(tmp) / "owl")), "sam": str(make_tiny_sam(Path(tmp) / "sam.pth"))}
        for b in batches:  # a fresh process each, so each peak RSS is its own
            with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
                out.append(pool.submit(_tiny_run, (models, views, size, b)).result())
    return out


def full_detector(owl_dims: dict, sam_type: str, device: str, max_boxes: int):
    """Owlv2SamDetector over full-size architectures with random weights (nothing saved)."""
    import torch
    from segment_anything import sam_model_registry
    from transformers import Owlv2Config, Owlv2ForObjectDetection, Owlv2ImageProcessor, Owlv2Processor

    from splatscan.detect.classes import ClassSpec
    from splatscan.detect.owlv2_sam import Owlv2SamConfig, Owlv2SamDetector
    from splatscan.detect.tiny import tiny_clip_tokenizer

    tok = tiny_clip_tokenizer(tuple(w for c in CLASSES for w in c.split()))
    cfg = Owlv2Config(text_config={**owl_dims["text"], "max_position_embeddings": 16,
                                   "bos_token_id": tok.bos_token_id, "eos_token_id": tok.eos_token_id,
                                   "pad_token_id": tok.pad_token_id},
                      vision_config=owl_dims["vision"], projection_dim=owl_dims["projection_dim"])
    torch.manual_seed(0)
    owl = Owlv2ForObjectDetection(cfg).eval().to(device)
    side = owl_dims["vision"]["image_size"]
    proc = Owlv2Processor(image_processor=Owlv2ImageProcessor(size={"height": side, "width": side}), tokenizer=tok)
    sam = sam_model_registry[sam_type]().eval().to(device)
    specs = [ClassSpec(c, c, 0.0) for c in CLASSES]  # threshold 0 + max_boxes: a fixed SAM load per view
    return Owlv2SamDetector(proc, owl, sam, specs, Owlv2SamConfig(min_confidence=0.0, max_boxes=max_boxes,
                                                                  nms_iou=1.0))


def bench_full_cpu(max_boxes: int) -> dict:
    import numpy as np
    import torch

    from splatscan.detect.tiny import blob_image

    det = full_detector(OWLV2_B16, "vit_b", "cpu", max_boxes)
    img = blob_image(768, 768, 0)
    with torch.inference_mode():
        t0 = time.perf_counter()
        boxes = det.boxes([img])[0]
        t1 = time.perf_counter()
        feats, sizes = det.embed([img])
        t2 = time.perf_counter()
        masks, iou = det.masks(feats, sizes[0], (768, 768), boxes.xyxy)
        t3 = time.perf_counter()
    return {"device": "cpu", "models": "owlv2-B/16 + sam vit_b (random)", "batch": 1, "size": 768,
            "boxes": int(len(boxes.scores)), "owlv2_s": t1 - t0, "sam_embed_s": t2 - t1, "sam_decode_s": t3 - t2,
            "views_per_s": 1.0 / (t3 - t0), "peak_rss_mb": _peak_rss_mb(), "threads": torch.get_num_threads(),
            "mask_pixels": int(np.asarray(masks).sum())}


def bench_gpu(batches: list[int], views: int, max_boxes: int) -> list[dict]:
    import torch

    from splatscan.detect.tiny import blob_image

    det = full_detector(OWLV2_L14, "vit_h", "cuda", max_boxes)
    imgs = [blob_image(768, 768, i) for i in range(max(batches))]
    out = []
    for b in batches:
        det.detect_batch([f"w{i}" for i in range(b)], imgs[:b])  # warm-up (kernels, allocator)
        torch.cuda.synchronize()
        torch.cuda.reset_peak_memory_stats()
        n, t0 = 0, time.perf_counter()
        while n < views:
            det.detect_batch([f"v{i}" for i in range(b)], imgs[:b])
            n += b
        torch.cuda.synchronize()
        dt = time.perf_counter() - t0
        out.append({"device": torch.cuda.get_device_name(), "models": "owlv2-L/14 + sam vit_h (random)", "batch": b,
                    "size": 768, "boxes_per_view": max_boxes, "views": n, "views_per_s": n / dt,
                    "peak_gpu_mb": torch.cuda.max_memory_allocated() / 2**20})
    return out


def _table(rows: list[dict]) -> str:
    lines = [f"{'device':<22} {'models':<34} {'batch':>5} {'views/s':>9} {'vs b1':>6} {'peak MB':>9}"]
    base: dict[tuple, float] = {}
    for r in rows:
        key = (r["device"], r["models"])
        base.setdefault(key, r["views_per_s"])
        mem = r.get("peak_gpu_mb", r.get("peak_rss_mb", 0.0))
        lines.append(f"{r['device'][:22]:<22} {r['models'][:34]:<34} {r['batch']:>5} {r['views_per_s']:>9.3f} "
                     f"{r['views_per_s'] / base[key]:>6.2f} {mem:>9.0f}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, default=12, help="views per tiny-model run")
    ap.add_argument("--size", type=int, default=128, help="tiny-model view size (px)")
    ap.add_argument("--full-cpu", action="store_true", help="also time one 768 px view with OWLv2-B/16 + SAM ViT-B")
    ap.add_argument("--gpu-batches", default="1,2,4,8")
    ap.add_argument("--gpu-views", type=int, default=32)
    ap.add_argument("--gpu-boxes", type=int, default=20, help="boxes per view prompted to SAM")
    args = ap.parse_args()
    import torch

    rows = bench_tiny(args.views, args.size)
    if args.full_cpu:
        rows.append(bench_full_cpu(args.gpu_boxes))
    if torch.cuda.is_available():
        rows += bench_gpu([int(b) for b in args.gpu_batches.split(",")], args.gpu_views, args.gpu_boxes)
    else:
        print("CUDA not available: skipping the full-size OWLv2-L/14 + SAM ViT-H GPU runs", file=sys.stderr)
    out = Path(__file__).resolve().parent / "results"
    out.mkdir(parents=True, exist_ok=True)
    doc = {"bench": "detect", "torch": torch.__version__, "cpu_threads": torch.get_num_threads(), "rows": rows}
    write_json(out / "detect.json", doc, indent=1)
    print(_table(rows))


if __name__ == "__main__":
    main()
