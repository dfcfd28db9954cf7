"""``generate_scan``: a complete synthetic scan directory (docs/formats.md) with exact ground truth.

Views are rendered and written one at a time (images, gt depth, gt instances, noisy masks),
so memory does not grow with the number of views.

Ground truth comes from exact ray casting against the primitives, never from the Gaussians:

- ``gt/depth/<view>.npy``: float32 [H, W] view-space z (distance along the camera's optical
  axis, not along the ray) of the first primitive surface; **+inf** where a ray hits nothing
  (never NaN). scan.json records this as ``synthetic.depth_no_surface = "inf"``.
- ``gt/instances/<view>.json``: every object with at least ``min_instance_pixels`` visible
  pixels; a parent's mask (a door) includes its nested children's pixels (its window), while
  the child has its own mask.
- ``gt/objects.json`` entries carry ``"parent"`` for nested objects, and ``"storey"``, ``"room"``
  and ``"obox"`` (world frame) for the register's evaluation (extra keys).
- ``gt/rooms.json``: the storeys and the rooms' free-floor polygons (``synthetic.rooms``).
- ``gt/test_views.txt``: every 10th timestep (seeded offset), all 8 views of it.

``resume=True`` continues an interrupted synthesis in the same folder: ``synth_progress.jsonl``
records the splat once it is written and then each view as it is finished, so a rerun with the
same arguments skips both and renders only the views not yet recorded (every view's randomness
is seeded by its index, so the result is the same as one uninterrupted run). The journal is
removed once ``synth_summary.json`` is written.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path

import numpy as np
from PIL import Image

from splatscan.progress import ProgressFn, no_progress
from splatscan.scene import Camera, MaskRecord, ScanDir, ViewMasks
from splatscan.synthetic.detector_noise import Instance, noise_config, noisy_masks, view_rng
from splatscan.synthetic.gaussians import GaussianConfig, sample_gaussians
from splatscan.synthetic.rooms import object_ground_truth, rooms_document
from splatscan.synthetic.scenes import SyntheticScene, build_scene
from splatscan.threads import ordered_map, worker_threads

TEST_EVERY = 10  # one timestep in ten is a test timestep (all 8 of its views)
GENERATOR = "splatscan-synthetic/1"
JOURNAL = "synth_progress.jsonl"


def min_instance_pixels(width: int, height: int) -> int:
    """Instances with fewer visible pixels are not ground truth (slivers nobody could label)."""
    return max(4, int(round(1.5e-4 * width * height)))


def render_view(scene: SyntheticScene, cam: Camera, rng: np.random.Generator | None = None):
    """(rgb uint8 [H, W, 3], depth float32 [H, W] view-space z with +inf where no surface,
    object id map int64 [H, W] with -1 for structure / miss)."""
    origin, dirs = cam.pixel_rays()
    hit = scene.cast_rays(origin, dirs.reshape(-1, 3))
    h, w = cam.height, cam.width
    forward = np.asarray(cam.R)[2]
    t = hit["t"]
    z = np.where(np.isfinite(t), t * (dirs.reshape(-1, 3) @ forward), np.inf).astype(np.float32).reshape(h, w)
    rgb = hit["rgb"].reshape(h, w, 3)
    if rng is not None:  # mild sensor noise
        rgb = rgb + rng.normal(0, 1.2 / 255, rgb.shape).astype(np.float32)
    img = (np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8)
    return img, z, hit["object_id"].reshape(h, w)


def instances_of(scene: SyntheticScene, obj_map: np.ndarray, min_px: int) -> list[Instance]:
    """Visible instances of one view; a parent's mask includes its nested children's pixels."""
    ids, counts = np.unique(obj_map[obj_map > 0], return_counts=True)
    labels = scene.object_labels
    children: dict[int, list[int]] = {}
    for child, parent in scene.parents.items():
        children.setdefault(parent, []).append(child)
    present = set(ids.tolist())
    out: list[Instance] = []
    for oid in sorted(present | {p for c, p in scene.parents.items() if c in present}):
        mask = obj_map == oid
        for c in children.get(oid, []):
            if c in present:
                mask |= obj_map == c
        if int(mask.sum()) >= min_px:
            out.append(Instance(int(oid), labels[int(oid)], mask))
    return out


def _test_frames(n_frames: int, seed: int) -> set[int]:
    offset = int(np.random.default_rng([int(seed), 77]).integers(0, TEST_EVERY))
    idx = set(range(min(offset, n_frames - 1), n_frames, TEST_EVERY))
    return idx or {n_frames // 2}


def generate_scan(out_dir: str | Path, preset: str = "corridor", size: str = "small", seed: int = 0,
                  noise: str = "paper", progress: ProgressFn | None = None, *, contact_sheet: bool = True,
                  overwrite: bool = False, artifacts: str = "none", rescan=None,
                  violations: str | dict | None = None, resume: bool = False) -> dict:
    """Write a synthetic scan to ``out_dir`` and return a JSON-serialisable summary.

    ``artifacts`` (none | trained | heavy, ``splatscan.synthetic.artifacts``) adds what a trained
    3DGS gets wrong to the Gaussians only: floaters, haze, doubled surfaces, oversized blobs and
    fringes; images, masks and gt/ are the true geometry's either way.

    ``rescan`` (a ``splatscan.synthetic.rescan.RescanPlan``) writes a second capture of a base
    scan's building instead: its changed scene and new trajectory, the Gaussians and cameras in
    the plan's random similarity frame, and gt/changes.json (docs/rescans.md).

    ``resume``: continue the synthesis an earlier call with the same arguments left unfinished
    in ``out_dir`` (see the module's docstring); a finished one is returned as it is."""
    from splatscan.synthetic.artifacts import artifact_spec

    progress = progress or no_progress
    cfg = noise_config(noise)
    art = artifact_spec(artifacts)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    progress(0.0, "building scene")
    scene, planted_counts, planted = _scene_to_scan(preset, size, seed, rescan, violations)
    timings["scene"] = time.perf_counter() - t_start
    meta = {"generator": GENERATOR, "preset": preset, "size": size, "seed": int(seed), "noise": cfg.name,
            "depth_no_surface": "inf", "artifacts": art.name}
    scan_name = f"synthetic-{preset}-{size}-s{seed}"
    if planted_counts:
        meta["violations"] = planted_counts
        scan_name += "-v" + "".join(f"{k[0]}{n}" for k, n in sorted(planted_counts.items()))
    if rescan is not None:
        meta["rescan_of"] = {"name": rescan.base_name, **rescan.base_meta}
        scan_name = f"synthetic-{preset}-{size}-s{rescan.base_meta['seed']}-rescan-s{seed}"
    journal = _read_journal(Path(out_dir), meta) if resume else None
    if journal is not None and journal.get("finished"):
        progress(1.0, "done (already finished)")
        return journal["finished"]
    if journal is None:
        _clear_previous(Path(out_dir), overwrite or resume)
        scan = ScanDir.create(out_dir, scan_name, scene.classes,
                              extra={"synthetic": meta}, exist_ok=overwrite or resume)
    else:
        scan = ScanDir(out_dir)
    root = scan.root
    for sub in ("images", "masks", "gt/instances", "gt/association", "gt/depth"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    if journal is not None:
        progress(0.05, f"resuming: {len(journal['views'])}/{len(scene.cameras)} views already rendered")
        splat = journal["splat"]
        return _render_views(scene, scan, cfg, meta, seed, rescan, splat, journal["views"], contact_sheet,
                             progress, t_start, timings)

    progress(0.02, "sampling Gaussians")
    splat = _write_splat(scene, scan, seed, rescan, art, timings)
    _write_ground_truth(scene, scan, seed, rescan, planted, planted_counts)
    with open(root / JOURNAL, "w") as f:
        f.write(json.dumps({"meta": meta, "splat": splat}) + "\n")
    return _render_views(scene, scan, cfg, meta, seed, rescan, splat, {}, contact_sheet, progress, t_start, timings)


def _scene_to_scan(preset: str, size: str, seed: int, rescan, violations: str | dict | None):
    """(scene, planted violation counts, planted violations): the preset's scene, the rescan
    plan's, or the preset's with ``violations`` planted (splatscan.synthetic.violations)."""
    scene = build_scene(preset, size, seed) if rescan is None else rescan.scene
    planted_counts: dict[str, int] = {}
    planted: list[dict] = []
    if violations:  # splatscan.synthetic.violations: only then is the scene changed
        from splatscan.synthetic.violations import parse_violations, plant

        planted_counts = parse_violations(violations)
        if planted_counts:
            if rescan is not None:
                from splatscan.errors import InputError

                raise InputError("--violations plants into a fresh scene, not a rescan")
            scene, planted = plant(preset, size, seed, planted_counts)
    return scene, planted_counts, planted


def _write_splat(scene: SyntheticScene, scan: ScanDir, seed: int, rescan, art, timings: dict[str, float]) -> dict:
    """Sample the Gaussians (with the artifacts ``art`` adds), write them, the COLMAP model and
    gt/gaussian_objects.npy; -> the journal's splat record."""
    from splatscan.synthetic.artifacts import add_artifacts

    t0 = time.perf_counter()
    spec = scene.size
    gcfg = GaussianConfig(spacing=spec.gaussian_spacing, floater_fraction=spec.floater_fraction)
    gaussians, g_obj = sample_gaussians(scene, gcfg, np.random.default_rng([int(seed), 5]))
    if rescan is not None:  # the new reconstruction's own frame (another SfM run)
        from splatscan.scene.transform import transform_camera, transform_gaussians

        gaussians = transform_gaussians(gaussians, rescan.frame_scale, rescan.frame_R, rescan.frame_t)
    scan.write_gaussians(gaussians)
    surface = np.flatnonzero(gaussians.opacities > 0.5)
    pick = np.random.default_rng([int(seed), 6]).choice(surface, size=min(20000, len(surface)), replace=False)
    written_cams = scene.cameras if rescan is None else [
        transform_camera(c, rescan.frame_scale, rescan.frame_R, rescan.frame_t) for c in scene.cameras]
    scan.write_cameras(written_cams, points=gaussians.means[pick],
                       colors=(gaussians.base_colors[pick] * 255).astype(np.uint8))
    artifact_counts: dict[str, int] = {}
    if art.name != "none":  # from the files just written, as bench/robustness.py does on any scan
        centres = np.array([c.center for c in scan.cameras.values()])
        gaussians, with_artifacts, artifact_counts = add_artifacts(scan.gaussians(), centres, art,
                                                                   np.random.default_rng([int(seed), 31]), g_obj)
        assert with_artifacts is not None  # given the object ids, add_artifacts extends them
        g_obj = with_artifacts
        scan.write_gaussians(gaussians)
    np.save(scan.root / "gt" / "gaussian_objects.npy", g_obj.astype(np.int32))
    timings["gaussians"] = time.perf_counter() - t0
    n_floaters = int(((g_obj == -1) & (gaussians.opacities < 0.5)).sum())
    return {"gaussians": len(gaussians), "floaters": n_floaters, "artifacts_added": artifact_counts,
            "seconds": round(timings["gaussians"], 3)}


def _write_ground_truth(scene: SyntheticScene, scan: ScanDir, seed: int, rescan, planted: list[dict],
                        planted_counts: dict[str, int]) -> None:
    """gt/objects.json, the rooms (gt/rooms.json; a rescan's gt/rooms_base_frame.json and
    gt/changes.json), gt/violations.json when violations were planted, gt/test_views.txt."""
    gt = scan.root / "gt"
    objects_doc = []
    placed = object_ground_truth(scene.objects, scene.caster.prims, scene.storeys, scene.rooms)
    for o in scene.objects:
        entry = {"id": o.id, "label": o.label}
        if o.parent is not None:
            entry["parent"] = o.parent
        entry.update(placed[o.id])  # storey, room, obox (world frame; docs/register.md)
        objects_doc.append(entry)
    (gt / "objects.json").write_text(json.dumps(objects_doc, indent=1))
    if rescan is None:
        (gt / "rooms.json").write_text(json.dumps(rooms_document(scene.storeys, scene.rooms), indent=1))
        if planted_counts:
            from splatscan.synthetic.violations import violations_document, write_violations

            write_violations(gt / "violations.json", violations_document(scene, planted, planted_counts))
    else:  # rooms and boxes are in the base's world frame, not this scan's: kept apart
        (gt / "rooms_base_frame.json").write_text(json.dumps(rooms_document(scene.storeys, scene.rooms), indent=1))
        for entry in objects_doc:
            entry["obox_base_frame"] = entry.pop("obox")
        (gt / "objects.json").write_text(json.dumps(objects_doc, indent=1))
        (gt / "changes.json").write_text(json.dumps(rescan.changes_doc(), indent=1))
    test_frames = _test_frames(len(scene.frames), seed)
    test_views = [c.name for i, c in enumerate(scene.cameras) if (i // 8) in test_frames]
    (gt / "test_views.txt").write_text("".join(v + "\n" for v in test_views))


def _render_views(scene: SyntheticScene, scan: ScanDir, cfg, meta: dict, seed: int, rescan, splat: dict,
                  done: dict[str, dict], contact_sheet: bool, progress: ProgressFn, t_start: float,
                  timings: dict) -> dict:
    """Render every view not in ``done`` (the journal's records), append each one's record to
    the journal, then write gt/boxes.json, the contact sheet and synth_summary.json."""
    root, gt = scan.root, scan.root / "gt"
    timings.setdefault("gaussians", splat["seconds"])
    test_set = set((gt / "test_views.txt").read_text().split())
    t0 = time.perf_counter()
    n = len(scene.cameras)
    records = dict(done)
    pending = [(k, cam) for k, cam in enumerate(scene.cameras) if cam.name not in records]

    def render(item):
        k, cam = item
        return _render_one(scene, scan, cfg, seed, rescan, k, cam, cam.name in test_set)

    # views side by side (splatscan.threads): each view's draws are its own, so the files are
    # those of one view after another; about half of a view's time is outside the ray caster
    with open(root / JOURNAL, "a") as journal:
        for (k, cam), record in zip(pending, ordered_map(render, pending, worker_threads()), strict=False):
            records[cam.name] = record
            journal.write(json.dumps({"view": cam.name, **record}) + "\n")
            journal.flush()
            if k % 8 == 7 or k == n - 1:
                progress(0.05 + 0.9 * (k + 1) / n, f"rendered {k + 1}/{n} views")
    boxes = {v: r["boxes"] for v, r in records.items() if "boxes" in r}
    (gt / "boxes.json").write_text(json.dumps({c.name: boxes[c.name] for c in scene.cameras if c.name in boxes}))
    stats: Counter[str] = Counter()
    seen_objects: set[int] = set()
    for r in records.values():
        stats.update(r["stats"])
        seen_objects.update(r["objects"])
    timings["views"] = time.perf_counter() - t0

    test_views = [c.name for c in scene.cameras if c.name in test_set]
    if contact_sheet:
        from splatscan.synthetic.contact_sheet import write_contact_sheet

        sheet = [c.name for c in scene.cameras if c.name in _sheet_views(scene.cameras, test_views)]
        write_contact_sheet(root / "contact_sheet.png", [_sheet_panel(scan, v) for v in sheet])
    spec = scene.size
    steps = np.linalg.norm(np.diff([f.position[:2] for f in scene.frames], axis=0), axis=1)
    per_class = Counter(o.label for o in scene.objects)
    detected = stats["gt_instances"] - stats["missed"]
    summary = {
        "scan": str(root), "name": scan.name, **meta,
        "frames": len(scene.frames), "views": n, "image_size": spec.image_size, "test_views": len(test_views),
        "objects": len(scene.objects), "objects_seen": len(seen_objects),
        "objects_per_class": {c: per_class.get(c, 0) for c in scene.classes},
        "gaussians": splat["gaussians"], "floaters": splat["floaters"], "artifacts_added": splat["artifacts_added"],
        "gt_instances": stats["gt_instances"], "masks": stats["masks"],
        "miss_rate": stats["missed"] / max(1, stats["gt_instances"]),
        "false_positive_rate": stats["false_positives"] / max(1, stats["masks"]),
        "false_positives_per_view": stats["false_positives"] / max(1, n),
        "confusion_rate": stats["confused"] / max(1, detected),
        "path_length_m": float(steps.sum()), "mean_step_m": float(steps.mean()) if len(steps) else 0.0,
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }
    summary["timings_s"]["total"] = round(time.perf_counter() - t_start, 3)
    (root / "synth_summary.json").write_text(json.dumps(summary, indent=1))
    (root / JOURNAL).unlink(missing_ok=True)
    progress(1.0, "done")
    return summary


def _render_one(scene: SyntheticScene, scan: ScanDir, cfg, seed: int, rescan, k: int, cam: Camera,
                is_test: bool) -> dict:
    """Render view ``k`` and write its files; -> its journal record (counts, objects seen, boxes)."""
    root, gt = scan.root, scan.root / "gt"
    img, depth, obj_map = render_view(scene, cam, np.random.default_rng([int(seed), 9, k]))
    Image.fromarray(img).save(root / "images" / f"{cam.name}.png", compress_level=1)
    np.save(gt / "depth" / f"{cam.name}.npy", depth if rescan is None else depth * np.float32(rescan.frame_scale))
    insts = instances_of(scene, obj_map, min_instance_pixels(cam.width, cam.height))
    gt_masks = ViewMasks(cam.name, cam.width, cam.height,
                         [MaskRecord.from_mask(i.id, i.label, i.mask) for i in insts])
    gt_masks.write(gt / "instances" / f"{cam.name}.json")
    res = noisy_masks(cam.name, insts, depth, scene.classes, cfg, view_rng(seed, cam.name, cfg.name))
    scan.write_masks(res.masks)
    record = {"objects": sorted({i.id for i in insts}),
              "stats": {"gt_instances": res.n_true, "missed": res.n_missed, "false_positives": res.n_false_positive,
                        "confused": res.n_confused, "masks": len(res.masks.masks)}}
    if is_test:
        res.association.write(gt / "association" / f"{cam.name}.json")
        record["boxes"] = [{"label": i.label, "bbox": r.bbox, "object": i.id}
                           for i, r in zip(insts, gt_masks.masks, strict=False)]
    return record


def _sheet_panel(scan: ScanDir, view: str) -> tuple:
    """A contact-sheet row read back from the files written: image, true instances, noisy masks."""
    gt = ViewMasks.read(scan.root / "gt" / "instances" / f"{view}.json", need_score=False)
    insts = [Instance(m.id, m.label, m.decode()) for m in gt.masks]
    img = np.asarray(Image.open(scan.root / "images" / f"{view}.png").convert("RGB"))
    return view, img, insts, scan.read_masks(view)


def _read_journal(root: Path, meta: dict) -> dict | None:
    """What an earlier synthesis with the same ``meta`` left in ``root``: {"splat", "views"},
    {"finished": summary} when it ended, or None when there is nothing to resume from (an empty
    folder, or one whose journal ends before the splat was written)."""
    from splatscan.errors import InputError

    if not (root / "scan.json").is_file():
        return None
    try:
        old = json.loads((root / "scan.json").read_text()).get("synthetic")
    except (OSError, json.JSONDecodeError, AttributeError):
        old = None
    if old != meta:
        raise InputError(f"{root}: --resume continues a synthesis with the same arguments, but this folder holds "
                         f"{'no synthetic scan' if old is None else 'one made with ' + json.dumps(old)}; "
                         "use another folder, or --overwrite to start again")
    if (root / "synth_summary.json").is_file() and not (root / JOURNAL).is_file():
        return {"finished": json.loads((root / "synth_summary.json").read_text())}
    if not (root / JOURNAL).is_file():
        return None
    lines = (root / JOURNAL).read_text().splitlines()
    try:
        head = json.loads(lines[0]) if lines else {}
    except json.JSONDecodeError:
        head = {}
    if "splat" not in head:
        return None
    views = {}
    for line in lines[1:]:
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:  # the line being written when the run stopped
            continue
        views[rec.pop("view")] = rec
    return {"splat": head["splat"], "views": views}


def _clear_previous(root: Path, overwrite: bool) -> None:
    """With ``overwrite``, remove what an earlier synthetic scan wrote here (only synthetic scans)."""
    import shutil

    if not overwrite or not (root / "scan.json").is_file():
        return
    try:
        doc = json.loads((root / "scan.json").read_text())
    except (OSError, json.JSONDecodeError):
        doc = {}
    if not isinstance(doc, dict) or "synthetic" not in doc:
        from splatscan.errors import InputError

        raise InputError(f"{root}: holds a scan that is not synthetic; refusing to overwrite it")
    for sub in ("images", "masks", "gt", "sparse", "depth"):
        shutil.rmtree(root / sub, ignore_errors=True)
    for f in ("gaussians.ply", "contact_sheet.png", "synth_summary.json"):
        (root / f).unlink(missing_ok=True)


def _sheet_views(cams: list[Camera], test_views: list[str], count: int = 4) -> set[str]:
    pool = test_views if len(test_views) >= count else [c.name for c in cams]
    idx = np.linspace(0, len(pool) - 1, count).round().astype(int)
    return {pool[i] for i in idx}
