"""The paper's evaluation on synthetic scans (``splatscan bench paper``): for each fresh seed,
generate a scan, build ours, GAGA and every ablation, score them and the per-view detector
baseline, and write Tables 4-7 (markdown + JSON), the temporal F1 plot and qualitative PNGs."""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatscan.evaluate.tables import ABLATION_STEPS, ablation_key, paper_tables
from splatscan.progress import ProgressFn, no_progress


@dataclass(frozen=True)
class PaperBenchParams:
    preset: str = "corridor"
    size: str = "medium"
    seeds: tuple[int, ...] = (0, 1, 2)
    ablations: tuple[str, ...] = ABLATION_STEPS
    with_gaga: bool = True
    n_qualitative_views: int = 3
    noise: str = "paper"  # the synthetic detector's strength: clean | paper | harsh
    warmup: bool = True  # an untimed codebook build before the timed ones (numba JIT)
    # extra runs of ours with other codebook parameters: (name, {key: value}), on the same scans
    variants: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = ()
    # the codebook preset every run starts from ("paper": the paper's method exactly), and
    # overrides for all of them (ours, its ablations and variants; GAGA takes only "clean")
    codebook_preset: str = "paper"
    codebook_set: tuple[tuple[str, str], ...] = ()

    def to_dict(self) -> dict:
        return {"preset": self.preset, "size": self.size, "seeds": list(self.seeds),
                "ablations": list(self.ablations), "with_gaga": self.with_gaga,
                "noise": self.noise, "variants": {name: dict(kv) for name, kv in self.variants},
                "codebook_preset": self.codebook_preset, "codebook_set": dict(self.codebook_set)}

    def codebook_params(self, method: str, without: tuple[str, ...] = (), overrides: dict | None = None):
        """One run's codebook parameters. All runs share the scan's depth/, so GAGA renders
        it the way ours does: with the preset's cleaning (documented in the tables' notes)."""
        from splatscan.codebook.build import CodebookParams

        base = CodebookParams.from_preset(self.codebook_preset)
        sets = dict(self.codebook_set)
        if method == "gaga":
            sets = {"clean": sets.get("clean", "on" if base.cleans else "off")}
        else:
            sets.update(overrides or {})
        return CodebookParams.from_overrides(
            CodebookParams.from_preset(self.codebook_preset, method=method, without=tuple(without)), **sets)


def synthesize(scan_root: Path, preset: str, size: str, seed: int, noise: str = "paper") -> dict:
    """A fresh synthetic scan with gt/ (splatscan.synthetic)."""
    from splatscan.synthetic import generate_scan

    return generate_scan(scan_root, preset=preset, size=size, seed=seed, noise=noise, contact_sheet=False) or {}


def build_codebook(scan_root: Path, out_root: Path, params) -> dict:
    from splatscan.codebook.build import run_codebook
    from splatscan.scene import ScanDir

    return run_codebook(scan_root, out_root, params, detection_views=ScanDir(scan_root).detection_views()) or {}


def parse_variant(text: str) -> tuple[str, tuple[tuple[str, str], ...]]:
    """'NAME:key=value,key=value' -> (NAME, ((key, value), ...)); the values are checked."""
    from splatscan.codebook.build import CodebookParams
    from splatscan.errors import InputError

    name, sep, rest = text.partition(":")
    name = name.strip()
    pairs = [p.strip() for p in rest.split(",") if p.strip()]
    if not sep or not name or not pairs or any("=" not in p for p in pairs):
        raise InputError(f"--variant '{text}': write NAME:key=value[,key=value...], e.g. "
                         "sep:separate_in_view=on")
    if name in RESERVED_RUN_NAMES or name.startswith("ours-without-"):
        raise InputError(f"--variant '{text}': the name '{name}' is taken by a built-in run")
    kv = tuple((k.strip(), v.strip()) for k, v in (p.split("=", 1) for p in pairs))
    CodebookParams.from_overrides(None, **dict(kv))  # refuse unknown keys and bad values before any work
    return name, kv


RESERVED_RUN_NAMES = ("ours", "gaga", "per-view", "figures", "warmup", "scan")


class PeakRSS:
    """Peak resident memory of this process while the block runs (sampled /proc/self/statm)."""

    def __init__(self, interval: float = 0.05):
        self.interval = interval
        self.peak_mib: float | None = None
        self._stop = threading.Event()

    @staticmethod
    def _rss_mib() -> float | None:
        try:
            import os

            with open("/proc/self/statm") as f:
                return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
        except (OSError, ValueError, IndexError):
            return None

    def _watch(self) -> None:
        while not self._stop.wait(self.interval):
            r = self._rss_mib()
            if r is not None:
                self.peak_mib = max(self.peak_mib or 0.0, r)

    def __enter__(self) -> PeakRSS:
        self.peak_mib = self._rss_mib()
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        r = self._rss_mib()
        if r is not None and self.peak_mib is not None:
            self.peak_mib = max(self.peak_mib, r)


def prepare_depth(scan_root: Path, params) -> int:
    """Render the median depth every codebook run needs once (as ``params``, a CodebookParams,
    asks for it), so that the methods' runtimes compare association and merging with depth given."""
    from splatscan.codebook.build import ensure_depth
    from splatscan.scene import ScanDir
    from splatscan.scene.cleaning import CleanParams

    scan = ScanDir(scan_root)
    views = sorted(set(v for v in scan.view_names if scan.has_masks(v)) | set(scan.detection_views()))
    return ensure_depth(scan, views, min_opacity=params.depth_min_opacity,
                        clean=CleanParams() if params.cleans else None)


def _timed(fn, *args) -> tuple[dict, float]:
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def run_paper_bench(out_dir: str | Path, params: PaperBenchParams = PaperBenchParams(),
                    progress: ProgressFn = no_progress, *, log=print) -> dict:
    """Runs everything; writes OUT_DIR/paper.md, paper.json, temporal_f1_seed<k>.png,
    qualitative_*_seed<k>.png; returns the JSON document."""
    from splatscan.evaluate.run import run_evaluation, run_per_view_evaluation

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    methods: list[tuple[str, str, tuple[str, ...], dict[str, str]]] = [("ours", "ours", (), {})]
    if params.with_gaga:
        methods.append(("gaga", "gaga", (), {}))
    methods += [(name, "ours", (), dict(kv)) for name, kv in params.variants]
    methods += [(ablation_key(s), "ours", (s,), {}) for s in params.ablations]
    runs: list[dict] = []
    synth_info: list[dict] = []
    n_steps = len(params.seeds) * (len(methods) + 2)
    step = 0
    for seed in params.seeds:
        seed_dir = out_dir / f"seed{seed}"
        scan_root = seed_dir / "scan"
        if scan_root.exists():
            import shutil

            shutil.rmtree(scan_root)  # a fresh scan every run
        progress(step / n_steps, f"seed {seed}: synthesizing")
        info, t_synth = _timed(synthesize, scan_root, params.preset, params.size, seed, params.noise)
        synth_info.append({"seed": seed, "time_s": t_synth, "summary": _jsonable(info)})
        n_depth, t_depth = _timed(prepare_depth, scan_root, params.codebook_params("ours"))
        synth_info[-1].update(depth_s=t_depth, depth_views=n_depth)
        log(f"seed {seed}: synthetic scan in {t_synth:.1f} s, median depth of {n_depth} views in {t_depth:.1f} s")
        step += 1
        if seed == params.seeds[0] and params.warmup:
            # one untimed build first, so that no method's runtime carries the JIT compilation
            _, t_warm = _timed(build_codebook, scan_root, seed_dir / "warmup", params.codebook_params("ours"))
            synth_info[-1]["warmup_s"] = t_warm
        per_seed: dict[str, dict] = {}
        for name, method, without, overrides in methods:
            progress(step / n_steps, f"seed {seed}: {name}")
            res_dir = seed_dir / name
            with PeakRSS() as rss:
                summary, runtime = _timed(build_codebook, scan_root, res_dir,
                                          params.codebook_params(method, without, overrides))
            metrics = run_evaluation(scan_root, res_dir, plot=False)
            per_seed[name] = {"metrics": metrics, "runtime_s": runtime, "peak_rss_mib": rss.peak_mib,
                              "summary": _jsonable(summary)}
            a = metrics["association"]["pooled"]
            log(f"seed {seed}: {name:28s} F1 {a['f1']:.3f}  mIoU {a['miou']:.3f}  ids "
                f"{metrics['association']['unique_ids']['predicted']}/{metrics['association']['unique_ids']['ground_truth']}"
                f"  mAP {metrics['detection']['map50'] or 0:.3f}  mLAMR {metrics['detection']['mlamr'] or 1:.3f}"
                f"  {runtime:.1f} s")
            step += 1
        progress(step / n_steps, f"seed {seed}: per-view baseline")
        pv = run_per_view_evaluation(scan_root)
        per_seed["per-view"] = {"metrics": pv, "runtime_s": None}
        log(f"seed {seed}: per-view baseline        mAP {pv['detection']['map50'] or 0:.3f}  "
            f"mLAMR {pv['detection']['mlamr'] or 1:.3f}")
        step += 1
        runs.append(per_seed)
        figures = _figures(scan_root, seed_dir, per_seed, out_dir, seed, params)
        # relative to OUT_DIR, so that paper.md's links survive moving or committing the folder
        per_seed["figures"] = {k: (str(Path(v).relative_to(out_dir)) if k != "qualitative_error" else v)
                               for k, v in figures.items()}
    tables = paper_tables([{k: v for k, v in r.items() if k != "figures"} for r in runs],
                          variants=tuple(name for name, _ in params.variants))
    ratios = _ratios(runs)
    doc = {"format": "splatscan-paper-bench/1", "params": params.to_dict(), "synthetic": synth_info,
           "tables": {k: v["json"] for k, v in tables.items()},
           "ratios": ratios,
           "runs": [{k: _slim(v) for k, v in r.items()} for r in runs]}
    (out_dir / "paper.json").write_text(json.dumps(doc, indent=1))
    (out_dir / "paper.md").write_text(render_markdown(tables, params, ratios, runs, synth_info))
    progress(1.0, "done")
    return doc


def _ratios(runs: list[dict]) -> dict:
    """Ours against the baselines measured in the same run, per seed."""
    out = []
    for r in runs:
        ours, gaga, pv = r.get("ours"), r.get("gaga"), r.get("per-view")
        row = {}
        if ours and gaga:
            fo, fg = ours["metrics"]["association"]["pooled"]["f1"], gaga["metrics"]["association"]["pooled"]["f1"]
            row["f1_ours_over_gaga"] = fo / fg if fg else None
            row["runtime_gaga_over_ours"] = gaga["runtime_s"] / ours["runtime_s"] if ours["runtime_s"] else None
        if ours and pv:
            mo, mp = ours["metrics"]["detection"]["map50"], pv["metrics"]["detection"]["map50"]
            row["map50_ours_minus_per_view"] = (mo - mp) if mo is not None and mp is not None else None
        out.append(row)
    return {"per_seed": out}


def _slim(run):
    """A run record without the bulky per-id lists (matches, unmatched ids)."""
    if not isinstance(run, dict) or "metrics" not in run:
        return run
    m = dict(run["metrics"])
    if "association" in m:
        m["association"] = {k: v for k, v in m["association"].items() if k != "matches"}
        if isinstance(m["association"].get("errors"), dict):
            m["association"]["errors"] = {k: v for k, v in m["association"]["errors"].items()
                                          if k not in ("unmatched_gt", "unmatched_predicted")}
    return {**run, "metrics": m}


def _jsonable(x):
    try:
        json.dumps(x)
        return x
    except TypeError:
        return str(x)


def render_markdown(tables: dict, params: PaperBenchParams, ratios: dict, runs: list[dict],
                    synth: list[dict]) -> str:
    n = len(params.seeds)
    spread = f"mean ± sample std over {n} seeds {list(params.seeds)}" if n > 1 else f"seed {params.seeds[0]}"
    parts = [f"# Paper evaluation — synthetic {params.preset}, size {params.size}", "",
             f"Values in %, {spread}. Association IoU is pooled over all test views' pixels with one global "
             "Hungarian matching (IoU > 0.5). Detection: VOC all-point AP@0.5, Dollár LAMR over all test views.", "",
             *([("Variants (ours with other codebook parameters, same scans and depth): "
                 + "; ".join(f"{name} = " + ", ".join(f"{k}={v}" for k, v in kv) for name, kv in params.variants)),
                ""] if params.variants else []),
             "## Table 4 — 2D mask association", "", tables["table4_association"]["markdown"], "",
             "Runtime: the codebook stage's wall time with median depth already rendered; the shared "
             "depth pass took " + ", ".join(f"{d.get('depth_s', 0):.1f} s" for d in synth) + " (per seed).", "",
             "GAGA's per-view-mean IoU variant (eval.py):", "", tables["table4_association_gaga_iou"]["markdown"], "",
             "Diagnostic: pooled, but unmatched predicted ids with >= 50 % of their pixels outside every "
             "ground-truth mask (objects of false-positive masks) left out of |P|:", "",
             tables["table4_association_ignoring_off_gt"]["markdown"], "",
             "## Table 5 — unique ids in the association test views", "", tables["table5_unique_ids"]["markdown"], "",
             "Why ids are unmatched (counts; merged = most of an object under one larger id, split = an "
             "object spread over ids lying inside it, missed = most of it under no id; off-GT = an id of "
             "false-positive masks):", "", tables["association_errors"]["markdown"], "",
             "## Table 6 — object detection", "", tables["table6_detection"]["markdown"], "",
             "## Table 7 — pipeline ablation", "", tables["table7_ablation"]["markdown"], "",
             "## Ratios against the baselines (same run)", ""]
    for seed, r in zip(params.seeds, ratios["per_seed"], strict=False):
        parts.append(f"- seed {seed}: " + ", ".join(f"{k} = {v:.2f}" if isinstance(v, float) else f"{k} = {v}"
                                                     for k, v in r.items()))
    parts += ["", "## Figures", ""]
    for seed, r in zip(params.seeds, runs, strict=False):
        for name, path in (r.get("figures") or {}).items():
            parts.append(f"- seed {seed}, {name}: `{path}`")
    return "\n".join(parts) + "\n"


def _figures(scan_root: Path, seed_dir: Path, runs: dict, out_dir: Path, seed: int,
             params: PaperBenchParams) -> dict:
    """Temporal F1 plot (ours vs GAGA) and qualitative mask / box panels for one seed."""
    from splatscan.evaluate.plots import plot_temporal

    figs = {}
    series = {k: runs[k]["metrics"]["association"]["temporal_f1"] for k in ("ours", "gaga") if k in runs}
    full = {k: runs[k]["metrics"]["association"]["pooled"]["f1"] for k in series}
    figs["temporal_f1"] = str(plot_temporal(series, full, out_dir / f"temporal_f1_seed{seed}.png",
                                            title=f"Temporal F1 — {params.preset} seed {seed}"))
    try:
        figs.update(_qualitative(scan_root, seed_dir, runs, out_dir, seed, params.n_qualitative_views))
        figs.update(_error_figures(scan_root, seed_dir, runs, out_dir, seed))
    except Exception as exc:  # figures are a by-product: report, do not lose the tables
        figs["qualitative_error"] = f"{type(exc).__name__}: {exc}"
    return figs


def _error_figures(scan_root: Path, seed_dir: Path, runs: dict, out_dir: Path, seed: int) -> dict:
    """Where ours and GAGA go wrong (evaluate/error_figure.py), one figure each."""
    from splatscan.evaluate.run import error_figure
    from splatscan.scene import ScanDir

    scan = ScanDir(scan_root)
    figs = {}
    for name in ("ours", "gaga"):
        errors = (runs.get(name) or {}).get("metrics", {}).get("association", {}).get("errors")
        if errors is None:
            continue
        path = error_figure(scan, seed_dir / name, errors, out_dir / f"association_errors_{name}_seed{seed}.png")
        if path is not None:
            figs[f"association_errors_{name}"] = str(path)
    return figs


def _qualitative(scan_root: Path, seed_dir: Path, runs: dict, out_dir: Path, seed: int, k: int) -> dict:
    from splatscan.evaluate.detection import best_f1_threshold, boxes_from_json
    from splatscan.evaluate.plots import colour_masks, draw_boxes, save_panels
    from splatscan.evaluate.run import gt_boxes, per_view_boxes
    from splatscan.scene import ScanDir, ViewMasks

    scan = ScanDir(scan_root)
    pos = {v: i for i, v in enumerate(scan.view_names)}
    test = sorted(scan.gt.test_views, key=pos.__getitem__)
    # from each of k stretches of the sequence (early ... late), the view with most GT objects
    counts = {v: len(scan.gt.association(v).masks) for v in test}
    views = [max(chunk, key=lambda v: counts[v]) for chunk in np.array_split(np.array(test, dtype=object),
                                                                               min(k, len(test))) if len(chunk)]

    def read(path, v):
        cam = scan.cameras[v]
        return ViewMasks.read(path, classes=scan.classes, need_score=False, expect_view=v,
                              expect_size=(cam.width, cam.height), unique_ids=False)

    mask_panels, box_panels = [], []
    gtb = gt_boxes(scan)
    pvb = per_view_boxes(scan, views)
    det_path = seed_dir / "ours" / "detections.json"
    oursb = boxes_from_json(json.loads(det_path.read_text()), det_path, classes=scan.classes, need_score=True)
    cut_pv = best_f1_threshold(test, per_view_boxes(scan, test), gtb)
    cut_ours = best_f1_threshold(test, oursb, gtb)
    for v in views:
        img = scan.image_rgb(v)
        mask_panels.append((f"ground truth {v}", colour_masks(scan.gt.association(v), img)))
        for name in ("ours", "gaga"):
            if name in runs:
                # predicted ids coloured like their matched ground-truth object, unmatched ones apart
                id_map = {p: g for g, p, _ in runs[name]["metrics"]["association"]["matches"]}
                mask_panels.append((f"{name} {v}", colour_masks(read(seed_dir / name / "masks" / f"{v}.json", v), img,
                                                                id_map=id_map)))
        canvas = img if img is not None else np.full((scan.cameras[v].height, scan.cameras[v].width, 3), 40, np.uint8)
        box_panels.append((f"ground truth {v}", draw_boxes(canvas, [_B(b.label, b.bbox, 1.0) for b in gtb.get(v, [])],
                                                           (0, 255, 0), with_score=False)))
        box_panels.append((f"per-view {v} (score >= {cut_pv:.2f})",
                           draw_boxes(canvas, [b for b in pvb.get(v, []) if b.score >= cut_pv], (255, 160, 0))))
        box_panels.append((f"ours {v} (score >= {cut_ours:.2f})",
                           draw_boxes(canvas, [b for b in oursb.get(v, []) if b.score >= cut_ours], (255, 0, 255))))
    ncols = 1 + sum(n in runs for n in ("ours", "gaga"))
    return {"qualitative_masks": str(save_panels(mask_panels, out_dir / f"qualitative_masks_seed{seed}.png",
                                                 ncols=ncols)),
            "qualitative_boxes": str(save_panels(box_panels, out_dir / f"qualitative_boxes_seed{seed}.png", ncols=3))}


@dataclass(frozen=True)
class _B:
    label: str
    bbox: tuple
    score: float


def parse_seeds(text: str) -> tuple[int, ...]:
    from splatscan.errors import InputError

    try:
        seeds = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError as exc:
        raise InputError(f"--seeds: '{text}' is not a comma-separated list of integers") from exc
    if not seeds or len(set(seeds)) != len(seeds):
        raise InputError(f"--seeds: '{text}' must list distinct integers, e.g. 0,1,2")
    return seeds

