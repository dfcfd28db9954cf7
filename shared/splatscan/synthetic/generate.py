"""``generate_scan``: a complete synthetic scan directory (FORMATS.md) with exact ground truth.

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

TEST_EVERY = 10  # one timestep in ten is a test timestep (all 8 of its views)
GENERATOR = "splatscan-synthetic/1"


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
                  violations: str | dict | None = None) -> dict:
    """Write a synthetic scan to ``out_dir`` and return a JSON-serialisable summary.

    ``artifacts`` (none | trained | heavy, ``splatscan.synthetic.artifacts``) adds what a trained
    3DGS gets wrong to the Gaussians only: floaters, haze, doubled surfaces, oversized blobs and
    fringes; images, masks and gt/ are the true geometry's either way.

    ``rescan`` (a ``splatscan.synthetic.rescan.RescanPlan``) writes a second capture of a base
    scan's building instead: its changed scene and new trajectory, the Gaussians and cameras in
    the plan's random similarity frame, and gt/changes.json (docs/rescans.md)."""
    from splatscan.synthetic.artifacts import add_artifacts, artifact_spec

    progress = progress or no_progress
    cfg = noise_config(noise)
    art = artifact_spec(artifacts)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    progress(0.0, "building scene")
    scene = build_scene(preset, size, seed) if rescan is None else rescan.scene
    planted_counts, planted = {}, []
    if violations:  # splatscan.synthetic.violations: only then is the scene changed
        from splatscan.synthetic.violations import parse_violations, plant

        planted_counts = parse_violations(violations)
        if planted_counts:
            if rescan is not None:
                from splatscan.errors import InputError

                raise InputError("--violations plants into a fresh scene, not a rescan")
            scene, planted = plant(preset, size, seed, planted_counts)
    timings["scene"] = time.perf_counter() - t_start
    _clear_previous(Path(out_dir), overwrite)
    meta = {"generator": GENERATOR, "preset": preset, "size": size, "seed": int(seed), "noise": cfg.name,
            "depth_no_surface": "inf", "artifacts": art.name}
    scan_name = f"synthetic-{preset}-{size}-s{seed}"
    if planted_counts:
        meta["violations"] = planted_counts
        scan_name += "-v" + "".join(f"{k[0]}{n}" for k, n in sorted(planted_counts.items()))
    if rescan is not None:
        meta["rescan_of"] = {"name": rescan.base_name, **rescan.base_meta}
        scan_name = f"synthetic-{preset}-{size}-s{rescan.base_meta['seed']}-rescan-s{seed}"
    scan = ScanDir.create(out_dir, scan_name, scene.classes,
                          extra={"synthetic": meta}, exist_ok=overwrite)
    root = scan.root
    gt = root / "gt"
    for sub in ("images", "masks", "gt/instances", "gt/association", "gt/depth"):
        (root / sub).mkdir(parents=True, exist_ok=True)

    progress(0.02, "sampling Gaussians")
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
    artifact_counts = {}
    if art.name != "none":  # from the files just written, as bench/robustness.py does on any scan
        centres = np.array([c.center for c in scan.cameras.values()])
        gaussians, g_obj, artifact_counts = add_artifacts(scan.gaussians(), centres, art,
                                                          np.random.default_rng([int(seed), 31]), g_obj)
        scan.write_gaussians(gaussians)
    np.save(gt / "gaussian_objects.npy", g_obj.astype(np.int32))
    timings["gaussians"] = time.perf_counter() - t0
    n_gaussians = len(gaussians)
    n_floaters = int(((g_obj == -1) & (gaussians.opacities < 0.5)).sum())
    del gaussians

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
    test_set = set(test_views)

    t0 = time.perf_counter()
    boxes: dict[str, list[dict]] = {}
    stats = Counter()
    seen_objects: set[int] = set()
    sheet_views = _sheet_views(scene.cameras, test_views)
    sheet_panels = []
    n = len(scene.cameras)
    for k, cam in enumerate(scene.cameras):
        img, depth, obj_map = render_view(scene, cam, np.random.default_rng([int(seed), 9, k]))
        Image.fromarray(img).save(root / "images" / f"{cam.name}.png", compress_level=1)
        np.save(gt / "depth" / f"{cam.name}.npy", depth if rescan is None else depth * np.float32(rescan.frame_scale))
        insts = instances_of(scene, obj_map, min_instance_pixels(cam.width, cam.height))
        gt_masks = ViewMasks(cam.name, cam.width, cam.height,
                             [MaskRecord.from_mask(i.id, i.label, i.mask) for i in insts])
        gt_masks.write(gt / "instances" / f"{cam.name}.json")
        res = noisy_masks(cam.name, insts, depth, scene.classes, cfg, view_rng(seed, cam.name, cfg.name))
        scan.write_masks(res.masks)
        if cam.name in test_set:
            res.association.write(gt / "association" / f"{cam.name}.json")
            boxes[cam.name] = [{"label": i.label, "bbox": r.bbox, "object": i.id}
                               for i, r in zip(insts, gt_masks.masks)]
        if cam.name in sheet_views:
            sheet_panels.append((cam.name, img, insts, res.masks))
        seen_objects.update(i.id for i in insts)
        stats["gt_instances"] += res.n_true
        stats["missed"] += res.n_missed
        stats["false_positives"] += res.n_false_positive
        stats["confused"] += res.n_confused
        stats["masks"] += len(res.masks.masks)
        if k % 8 == 7 or k == n - 1:
            progress(0.05 + 0.9 * (k + 1) / n, f"rendered {k + 1}/{n} views")
    (gt / "boxes.json").write_text(json.dumps(boxes))
    timings["views"] = time.perf_counter() - t0

    if contact_sheet and sheet_panels:
        from splatscan.synthetic.contact_sheet import write_contact_sheet

        write_contact_sheet(root / "contact_sheet.png", sheet_panels)
    steps = np.linalg.norm(np.diff([f.position[:2] for f in scene.frames], axis=0), axis=1)
    per_class = Counter(o.label for o in scene.objects)
    detected = stats["gt_instances"] - stats["missed"]
    summary = {
        "scan": str(root), "name": scan.name, **meta,
        "frames": len(scene.frames), "views": n, "image_size": spec.image_size, "test_views": len(test_views),
        "objects": len(scene.objects), "objects_seen": len(seen_objects),
        "objects_per_class": {c: per_class.get(c, 0) for c in scene.classes},
        "gaussians": n_gaussians, "floaters": n_floaters, "artifacts_added": artifact_counts,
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
    progress(1.0, "done")
    return summary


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
