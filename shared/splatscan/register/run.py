"""The register stage: a codebook result -> OUT/register/ and OUT/labels.npy (docs/register.md)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.register.params import RegisterParams

if TYPE_CHECKING:
    from splatscan.register.frame import SurfaceSamples
    from splatscan.register.model import RegisteredAsset, Room, Storey
    from splatscan.register.rooms import StoreyGrid


def run_register(scan_root: str | Path, out_root: str | Path, params: RegisterParams | None = None,
                 progress: ProgressFn = no_progress) -> dict[str, Any]:
    from splatscan.inventory import corrections_of, read_inventory
    from splatscan.register import evidence as ev
    from splatscan.register.frame import SurfaceSamples, find_frame
    from splatscan.register.geometry import gaussian_labels, oriented_box, read_object_gaussians
    from splatscan.register.ids import stable_global_id
    from splatscan.register.model import REGISTER_DIR, Register, RegisteredAsset
    from splatscan.register.rooms import find_storeys, locate
    from splatscan.scene import ScanDir

    params = params or RegisterParams()
    params.check()
    scan, out = ScanDir(scan_root), Path(out_root)
    records = read_inventory(out)  # the codebook objects with their relabelled masks; refused early
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    progress(0.0, "reading the splat")
    gaussians = scan.gaussians()
    cameras = scan.cameras
    if not cameras:
        raise InputError(f"{scan.path_sparse}: no registered views; the register needs the cameras")
    progress(0.05, "finding the floor and up")
    frame, samples, centres = find_frame(gaussians, cameras, params, synthetic="synthetic" in (scan.meta.extra or {}))
    samples_b = SurfaceSamples(samples.rows, frame.to_building(samples.means),
                               samples.normals @ (frame.matrix[:3, :3] / frame.scale).T,
                               samples.areas * frame.scale ** 2)
    centres_b = frame.to_building(centres)
    timings["frame"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    progress(0.15, "storeys and rooms")
    storeys = find_storeys(samples_b, centres_b, params.min_storey_height_m)
    if not storeys:
        raise InputError("gaussians.ply: no storey found (no floor under the cameras)")
    rooms, grids = _rooms(samples_b, storeys, params)
    timings["rooms"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    progress(0.4, "asset geometry")
    sets = read_object_gaussians(out, len(gaussians))
    np.save(out / "labels.npy", gaussian_labels(sets, len(gaussians)))
    sightings = ev.mask_sightings(scan, records)
    sizes = {v: (c.width, c.height) for v, c in cameras.items()}
    frames = ev.SourceFrames(scan)
    reg_dir = out / REGISTER_DIR
    (reg_dir / "evidence").mkdir(parents=True, exist_ok=True)
    cache: dict[str, npt.NDArray[np.uint8] | None] = {}
    assets: list[RegisteredAsset] = []
    view_pos = {v: i for i, v in enumerate(scan.view_names)}
    best_of = {o.object_id: ev.best_sighting(sightings[o.object_id], sizes) for o in records}
    # in the order of their best views, so each view's image is read once for its crops
    objects = sorted(records, key=lambda o: view_pos[b.view] if (b := best_of[o.object_id]) else -1)
    for k, o in enumerate(objects):
        oid = o.object_id
        rows = sets.get(oid, np.zeros(0, np.int64))
        pts_w = gaussians.means[rows].astype(np.float64) if len(rows) else np.asarray([o.center], np.float64)
        box = oriented_box(frame.to_building(pts_w))
        center = np.asarray(box.center)
        storey_id, room_id = locate(center, storeys, rooms)
        room_pos = None
        if room_id is not None:
            r = next(r for r in rooms if r.id == room_id)
            elev = next(s.elevation for s in storeys if s.id == storey_id)
            ox, oy = r.origin
            room_pos = (round(float(center[0] - ox), 4), round(float(center[1] - oy), 4),
                        round(float(center[2] - elev), 4))
        mine, best = sightings[oid], best_of[oid]
        bv = src = None
        if best is not None:
            crop = f"evidence/{oid}.jpg"
            bv = ev.best_view(best, crop if ev.write_crop(scan, best, reg_dir / crop, params.crop_px, cache) else None)
            src = frames.of(best.view, frame.to_world(center[None])[0])
        assets.append(RegisteredAsset(oid, o.label, round(float(o.confidence), 6), storey_id, room_id,
                                      (float(center[0]), float(center[1]), float(center[2])), room_pos, box,
                                      stable_global_id(scan.name, "asset", oid), bv, tuple(mine), src,
                                      o.score_aggregate))
        if k % 20 == 0:
            progress(0.4 + 0.5 * k / max(1, len(objects)), f"asset {k + 1}/{len(objects)}")
    assets.sort(key=lambda a: a.id)
    timings["assets"] = time.perf_counter() - t0

    register = Register(scan.name, frame, tuple(storeys), tuple(rooms), tuple(assets),
                        {k: round(v, 3) for k, v in timings.items()}, corrections_of(out))
    path = register.write(out)
    progress(0.95, "floor plan")
    from splatscan.register.floorplan import draw_floorplan

    draw_floorplan(register, grids, centres_b, reg_dir / "floorplan.png")
    progress(1.0, "done")
    return {"register": str(path), "storeys": len(storeys), "rooms": len(rooms), "assets": len(assets),
            **({"assets_corrected": register.corrections["assets_corrected"]} if register.corrections else {}),
            "unassigned": sum(1 for a in assets if a.room is None), "scale_source": frame.scale_source,
            "timings_s": register.timings_s}


def _rooms(samples_b: SurfaceSamples, storeys: list[Storey],
           params: RegisterParams) -> tuple[list[Room], dict[str, StoreyGrid]]:
    """The rooms of every storey and the partitioned grid they came from, by storey id (a
    storey without a grid has neither)."""
    from splatscan.register.rooms import partition, room_polygons, storey_grid

    rooms: list[Room] = []
    grids: dict[str, StoreyGrid] = {}
    for s in storeys:
        grid = storey_grid(samples_b, s, params.cell_m)
        if grid is None:
            continue
        grid = partition(grid, params.doorway_m, params.min_room_m2)
        grids[s.id] = grid
        rooms += room_polygons(grid, s)
    return rooms, grids
