"""Scans for the web app's tests: ``small`` (the fabricated reconstruction imported through the
API, its codebook result and a register with rooms, evidence crops and sightings; with
``checks_and_change`` also inspection checks and a comparison with a baseline) and ``large``
(1000 assets in 8 rooms on one storey, recorded straight into the database; no checks)."""

from __future__ import annotations

import random
import uuid
from pathlib import Path

import fabricate
import pytest
from fixtures import import_fabricated
from sqlalchemy import select

from splatscan import inventory
from splatscan.infra import layout, records
from splatscan.infra.db import Comparison, Job
from splatscan.infra.storage import put_tree
from splatscan.inventory import AssetRecord
from splatscan.register import model as rm


def small_scan(client, app, settings, auth, tmp: Path) -> tuple[str, str]:
    """(scan id, codebook job id): 3 assets, 2 rooms, evidence crops, a camera path, Gaussians."""
    import test_register_api as reg

    import splatscan.register.run as run

    sid = import_fabricated(client, auth, tmp / "scan", name="Lobby (fabricated)")
    scan = fabricate.make_scan(tmp / "scan2")
    fabricate.make_result(scan, tmp / "out")
    recs = inventory.read_inventory(tmp / "out")
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        put_tree(app.state.storage, layout.result_prefix(sid, job.id), tmp / "out")
        records.replace_inventory(s, sid, job.id, recs, {})
        cb = job.id

    def run_register(scan_root, out_root, params, progress):
        reg.write_register(out_root, reg.fabricated_register())
        return {"n_rooms": 2}

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(run, "run_register", run_register)
        reg.run_register_job(app, settings, sid)
    return sid, cb


ROOM_NAMES = ["Lobby", "Corridor", "Office 1", "Office 2", "Meeting room", "Kitchen", "Stairs", "Plant room"]
LABELS = ["door", "window", "fire extinguisher", "exit sign", "lamp", "monitor"]


def large_scan(client, app, auth, n: int = 1000, seed: int = 0) -> tuple[str, str]:
    """(scan id, codebook job id): ``n`` assets over 8 rooms (4 x 2 grid of 6 m x 5 m rooms)."""
    rng = random.Random(seed)
    sid = client.post("/v1/scans", json={"name": "Office block, level 0", "classes": LABELS}, headers=auth).json()["id"]
    recs, placed = [], []
    rooms = []
    for k, name in enumerate(ROOM_NAMES):
        x0, y0 = 6.0 * (k % 4), 5.0 * (k // 4)
        corners = ((x0, y0), (x0 + 6, y0), (x0 + 6, y0 + 5), (x0, y0 + 5))
        rooms.append(rm.Room(f"L0-R{k + 1:02d}", "L0", name, corners, 30.0, 2.8))
    for i in range(1, n + 1):
        label = LABELS[min(int(rng.expovariate(0.6)), len(LABELS) - 1)]
        x, y, z = rng.uniform(0.2, 23.8), rng.uniform(0.2, 9.8), rng.uniform(0.2, 2.6)
        h = 0.15 + rng.random() * 0.5
        conf = round(0.3 + 0.7 * rng.random(), 3)
        recs.append(AssetRecord(i, label, conf, {label: conf}, 3, 50, (x, y, z), (x - h, y - h, z - h),
                                (x + h, y + h, z + h)))
        room = next((r.id for r in rooms
                     if r.polygon[0][0] <= x < r.polygon[1][0] and r.polygon[0][1] <= y < r.polygon[2][1]), None)
        placed.append(rm.RegisteredAsset(i, label, conf, "L0", room, (x, y, z), (x, y, z) if room else None,
                                         rm.OrientedBox((x, y, z), (2 * h, 2 * h, 2 * h), 0.0), uuid.uuid4().hex[:22],
                                         None))
    return sid, publish_registered(app, sid, "office", rooms, recs, placed)


def publish_registered(app, sid: str, building: str, rooms, recs, placed) -> str:
    """A succeeded codebook job holding ``recs`` and a one-storey register of ``rooms`` and
    ``placed`` assets (identity building frame, metres); its id."""
    frame = rm.Frame(((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, 1.0, 0), (0, 0, 0, 1.0)), 1.0, "synthetic-metres",
                     (0.0, 0.0, 1.0), 100, 0.004)
    register = rm.Register(building, frame, (rm.Storey("L0", 0, 0.0, 2.8),), tuple(rooms), tuple(placed))
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        records.replace_inventory(s, sid, job.id, recs, {})
        records.replace_register(s, sid, job.id, register, {}, register_job_id=job.id, token=uuid.uuid4().hex)
        return job.id


# a checks document (docs/checks.md) naming asset 3 in two rules (a failure with a measured value,
# a pass) and assets 1 and 2 in none; a third rule undecided
CHECKS_DOC = {
    "format": "splatscan-checks/1", "scan": "fabricated", "result": "x",
    "ruleset": {"files": [{"path": "nfpa10.yaml", "ruleset": "nfpa10", "title": "NFPA 10", "sha256": "0" * 64}],
                "rules": ["extinguisher-mounting-height", "extinguisher-obstruction", "exit-sign-visible"]},
    "params": {}, "summary": {"rules": 3, "failed_rules": ["extinguisher-mounting-height"],
                              "undecided_rules": ["exit-sign-visible"],
                              "items": {"pass": 1, "fail": 1, "cannot_decide": 1}},
    "rules": [
        {"id": "extinguisher-mounting-height", "check": "mounting_height", "severity": "major", "status": "fail",
         "description": "Extinguisher top at most 1.53 m above the floor", "applies_to": ["fire extinguisher"],
         "source": {"standard": "NFPA 10", "clause": "6.1.3.8.1"}, "params": {}, "unconfirmed": [],
         "counts": {"pass": 0, "fail": 1, "cannot_decide": 0},
         "items": [{"status": "fail", "assets": [3], "rooms": ["L0-R01"], "storey": "L0", "measured": {"top_m": 1.9},
                    "limit": {"max_top_m": 1.53}, "reason": "top 1.90 m above the floor, above 1.53 m",
                    "evidence": []}]},
        {"id": "extinguisher-obstruction", "check": "obstruction", "severity": "minor", "status": "pass",
         "description": "Extinguisher not hidden from view", "applies_to": ["fire extinguisher"],
         "source": {"standard": "NFPA 10", "clause": "6.1.3.3.1"}, "params": {}, "unconfirmed": [],
         "counts": {"pass": 1, "fail": 0, "cannot_decide": 0},
         "items": [{"status": "pass", "assets": [3], "rooms": [], "storey": "L0", "measured": {"hidden_share": 0.05},
                    "limit": {"max_hidden_share": 0.3}, "reason": "5% hidden", "evidence": []}]},
        {"id": "exit-sign-visible", "check": "visibility", "severity": "critical", "status": "cannot_decide",
         "description": "An exit sign visible from the corridor", "applies_to": ["exit sign"],
         "source": {"standard": "NFPA 101", "clause": "7.10.1.2"}, "params": {}, "unconfirmed": [],
         "counts": {"pass": 0, "fail": 0, "cannot_decide": 1},
         "items": [{"status": "cannot_decide", "assets": [], "rooms": ["L0-R02"], "storey": "L0", "measured": {},
                    "limit": {}, "reason": "no exit sign found", "evidence": []}]}],
    "floorplan": "checks/floorplan.png"}


def checks_and_change(app, sid: str, cb: str, baseline_sid: str) -> str:
    """The small scan's result gains ``CHECKS_DOC`` (records.replace_checks, as the checks stage's
    publish step records it) and a comparison with ``baseline_sid`` (records.record_comparison):
    asset 3 moved 0.8 m from the baseline's asset 12, asset 2 unchanged (baseline asset 7),
    asset 1 named by none. Returns the comparison id."""
    from splatscan.compare import run as compare_run

    doc = {"format": compare_run.CHANGES_FORMAT, "base": {"scan_id": baseline_sid, "name": "baseline", "result": "r"},
           "new": {"scan_id": sid, "name": "small", "result": cb},
           "transform": {"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 0], "s": 1.0, "fitness": 1.0},
           "classes": {"compared": ["door", "window", "fire extinguisher"], "base_only": [], "new_only": []},
           "summary": {"unchanged": 1, "moved": 1, "removed": 0, "added": 0, "relabelled": 0},
           "changes": [{"class": "unchanged", "base_id": 7, "new_id": 2, "asset_id": 2, "label": "window"},
                       {"class": "moved", "base_id": 12, "new_id": 3, "asset_id": 3, "label": "fire extinguisher",
                        "displacement_m": [0.48, 0.64, 0.0]}]}
    with app.state.sessions.begin() as s:
        checks_job = Job(scan_id=sid, stages=["checks"], params={}, status="succeeded")
        compare_job = Job(scan_id=sid, stages=["compare"], params={}, status="succeeded")
        s.add_all([checks_job, compare_job])
        s.flush()
        records.replace_checks(s, sid, cb, CHECKS_DOC, checks_job_id=checks_job.id)
        base_job = s.scalar(select(Job.id).where(Job.scan_id == baseline_sid).limit(1))
        comparison = Comparison(scan_id=sid, baseline_scan_id=baseline_sid, baseline_job_id=base_job or cb,
                                result_job_id=cb, job_id=compare_job.id)
        s.add(comparison)
        s.flush()
        records.record_comparison(s, comparison.id, sid, cb, doc)
        return comparison.id


# -- an inspector's day: many sightings, a zero-count class whose check fails, a failed job, no job --------------

DAY_CLASSES = ["door", "window", "fire extinguisher", "exit sign"]
N_SIGHTINGS = 27
FAILED_ERROR = ("reconstruction failed: InputError: .: SfM registered no model from 24 images: the frames share "
                "too few features (a blank wall, motion blur, or too little overlap)")

# a failing rule about a class the scan has none of (the inspector must see "0 fire extinguishers")
DAY_CHECKS_DOC = {
    "format": "splatscan-checks/1", "scan": "day", "result": "x",
    "ruleset": {"files": [{"path": "nfpa10.yaml", "ruleset": "nfpa10", "title": "NFPA 10", "sha256": "0" * 64}],
                "rules": ["extinguisher-travel-distance", "door-clear-width"]},
    "params": {}, "summary": {"rules": 2, "failed_rules": ["extinguisher-travel-distance"], "undecided_rules": [],
                              "items": {"pass": 1, "fail": 1, "cannot_decide": 0}},
    "rules": [{"id": "extinguisher-travel-distance", "check": "travel_distance", "severity": "major",
               "status": "fail", "description": "An extinguisher within 22.9 m of every point",
               "applies_to": ["fire extinguisher"], "source": {"standard": "NFPA 10", "clause": "6.2.1.1"},
               "params": {}, "unconfirmed": [], "counts": {"pass": 0, "fail": 1, "cannot_decide": 0},
               "items": [{"status": "fail", "assets": [], "rooms": [], "storey": None, "measured": {"extinguishers": 0},
                          "limit": {"max_travel_m": 22.9}, "reason": "no fire extinguisher found", "evidence": []}]},
              {"id": "door-clear-width", "check": "clear_width", "severity": "minor", "status": "pass",
               "description": "A door's clear opening at least 0.81 m wide", "applies_to": ["door"],
               "source": {"standard": "ADA 2010", "clause": "404.2.3"}, "params": {}, "unconfirmed": [],
               "counts": {"pass": 1, "fail": 0, "cannot_decide": 0},
               "items": [{"status": "pass", "assets": [1], "rooms": [], "storey": None, "measured": {"width_m": 0.92},
                          "limit": {"min_width_m": 0.81}, "reason": "clear opening 0.92 m, at least 0.81 m",
                          "evidence": []}]}],
    "floorplan": "checks/floorplan.png"}


def day_scan(client, app, auth, tmp: Path) -> tuple[str, str]:
    """(scan id, codebook job id): a fabricated reconstruction of ``N_SIGHTINGS`` views imported
    through the API; asset 1 (a door) is seen in every view, asset 2 (a window) in three; no fire
    extinguisher nor exit sign, and a failing extinguisher check (``DAY_CHECKS_DOC``)."""
    from archives import tar_gz

    from splatscan.inventory import Sighting

    sid = client.post("/v1/scans", json={"name": "Depot (many sightings)", "classes": DAY_CLASSES},
                      headers=auth).json()["id"]
    scan = fabricate.make_scan(tmp / "day", n_views=N_SIGHTINGS)
    r = client.put(f"/v1/scans/{sid}/reconstruction", content=tar_gz(scan.root), headers=auth)
    assert r.status_code == 200, r.text
    views = scan.view_names
    door = tuple(Sighting(v, (20.0 + i % 5, 12.0, 30.0, 40.0), round(0.5 + 0.018 * i, 3), "mask")
                 for i, v in enumerate(views))
    window = tuple(Sighting(v, (50.0, 10.0, 20.0, 16.0), 0.7, "mask") for v in views[:3])
    recs = [AssetRecord(1, "door", 0.96, {"door": 2.4, "window": 0.3}, N_SIGHTINGS, 40, (0.0, 0.0, 4.0),
                        (-0.3, -1.0, 3.9), (0.3, 1.0, 4.1), door),
            AssetRecord(2, "window", 0.9, {"window": 0.9}, 3, 40, (1.0, 0.0, 4.0), (0.7, -0.4, 3.9), (1.3, 0.4, 4.1),
                        window)]
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        checks_job = Job(scan_id=sid, stages=["checks"], params={}, status="succeeded")
        s.add_all([job, checks_job])
        s.flush()
        records.replace_inventory(s, sid, job.id, recs, {})
        records.replace_checks(s, sid, job.id, DAY_CHECKS_DOC, checks_job_id=checks_job.id)
        return sid, job.id


def failed_scan(client, app, auth) -> str:
    """A scan whose only job failed in reconstruction after its ingestion was skipped (done
    before), with the error as a worker writes it (the stage, the exception type, the path)."""
    from splatscan.infra.db import StageRun

    sid = client.post("/v1/scans", json={"name": "Warehouse (failed job)", "classes": DAY_CLASSES},
                      headers=auth).json()["id"]
    stages = ["ingestion", "reconstruction", "detection", "codebook", "register", "checks"]
    status = {"ingestion": "skipped", "reconstruction": "failed"}
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=stages, status="failed", error=FAILED_ERROR,
                  params={"detection": {"detector": "simulated"}, "reconstruction": {"max_image_size": 800}})
        job.stage_runs = [StageRun(stage=st, position=i, status=status.get(st, "pending"),
                                   error=FAILED_ERROR if st == "reconstruction" else None)
                          for i, st in enumerate(stages)]
        s.add(job)
    return sid


def empty_scan(client, auth, name: str = "Annex (new)") -> str:
    """A scan with nothing yet: no video, no job."""
    return client.post("/v1/scans", json={"name": name, "classes": DAY_CLASSES}, headers=auth).json()["id"]


U_ROOM = ((0.0, 0.0), (9.0, 0.0), (9.0, 6.0), (6.0, 6.0), (6.0, 2.0), (3.0, 2.0), (3.0, 6.0), (0.0, 6.0))


def u_room_scan(client, app, auth) -> str:
    """A registered scan whose reception is U-shaped (9 m x 6 m less a 3 m x 4 m courtyard, 42 m²:
    its centroid and its box's centre lie in the courtyard) beside a 4 m x 6 m office."""
    sid = client.post("/v1/scans", json={"name": "Reception wing", "classes": ["door", "window"]},
                      headers=auth).json()["id"]
    office = ((9.0, 0.0), (13.0, 0.0), (13.0, 6.0), (9.0, 6.0))
    rooms = (rm.Room("L0-R01", "L0", "Reception", U_ROOM, 42.0, 2.8),
             rm.Room("L0-R02", "L0", "Office", office, 24.0, 2.8))
    recs, placed = [], []
    for i, (label, (x, y), room) in enumerate([("door", (1.5, 1.0), "L0-R01"), ("window", (11.0, 3.0), "L0-R02")], 1):
        recs.append(AssetRecord(i, label, 0.8, {label: 0.8}, 3, 50, (x, y, 1.0), (x - .3, y - .3, 0.7),
                                (x + .3, y + .3, 1.3)))
        placed.append(rm.RegisteredAsset(i, label, 0.8, "L0", room, (x, y, 1.0), (x, y, 1.0),
                                         rm.OrientedBox((x, y, 1.0), (0.6, 0.6, 0.6), 0.0), uuid.uuid4().hex[:22],
                                         None))
    publish_registered(app, sid, "wing", rooms, recs, placed)
    return sid


CROWD_CLASSES = ["door", "window", "fire extinguisher", "exit sign", "fire alarm", "lamp", "chair", "table",
                 "computer monitor", "poster", "sink", "trash can"]  # more classes than marker shapes
CROWD = ((1, "fire extinguisher", (2.00, 2.00)), (2, "fire alarm", (2.08, 2.02)), (3, "exit sign", (2.03, 2.09)),
         (4, "poster", (1.95, 2.06)), (5, "lamp", (2.05, 1.94)))  # five markers within 0.15 m


def crowd_scan(client, app, auth) -> str:
    """A registered 10 m x 6 m room with five assets of five classes within 0.15 m of one another
    (a cabinet of safety items) and one asset of each other class spread out."""
    sid = client.post("/v1/scans", json={"name": "Safety cabinet", "classes": CROWD_CLASSES},
                      headers=auth).json()["id"]
    rooms = (rm.Room("L0-R01", "L0", "Plant room", ((0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0)), 60.0, 2.8),)
    crowd_labels = {label for _, label, _ in CROWD}
    spread = [(6 + i, label, (4.0 + 0.8 * i, 1.0 + 0.6 * (i % 5)))
              for i, label in enumerate(c for c in CROWD_CLASSES if c not in crowd_labels)]
    recs, placed = [], []
    for oid, label, (x, y) in (*CROWD, *spread):
        recs.append(AssetRecord(oid, label, 0.8, {label: 0.8}, 3, 50, (x, y, 1.0), (x - .05, y - .05, 0.95),
                                (x + .05, y + .05, 1.05)))
        placed.append(rm.RegisteredAsset(oid, label, 0.8, "L0", "L0-R01", (x, y, 1.0), (x, y, 1.0),
                                         rm.OrientedBox((x, y, 1.0), (0.1, 0.1, 0.1), 0.0), uuid.uuid4().hex[:22],
                                         None))
    publish_registered(app, sid, "cabinet", rooms, recs, placed)
    return sid


# -- the 3D view: a scene imported the way PUT …/reconstruction stores it (no upload-size limit), -----------------
# -- its inventory recorded as a codebook job's ------------------------------------------------------------------

def _import_scene(client, app, auth, root: Path, name: str, classes: list[str], recs) -> tuple[str, str]:
    """(scan id, codebook job id): the scan directory at ``root`` stored through the import's
    own step (services.api.routes.scans._import_tree) and ``recs`` as the scan's inventory."""
    from services.api.routes.scans import _import_tree
    from splatscan.infra.db import Scan

    sid = client.post("/v1/scans", json={"name": name, "classes": classes}, headers=auth).json()["id"]
    with app.state.sessions.begin() as s:
        scan = s.get(Scan, sid)
        _import_tree(scan, root, app.state.storage, want="reconstruction")
        scan.has_reconstruction = True
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        records.replace_inventory(s, sid, job.id, recs, {})
        return sid, job.id


def _facing_x(name: str, centre, size: int = 256):
    """A camera at ``centre`` looking along +x, z up (x_cam = -y, y_cam = -z, z_cam = +x)."""
    import numpy as np

    from splatscan.scene import Camera

    R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    return Camera(name, size, size, size * 0.8, size * 0.8, size / 2, size / 2, R, -R @ np.asarray(centre, float))


def _cube_surface(centre, half: float, step: float):
    import numpy as np

    g = np.arange(-half, half + 1e-9, step)
    u, v = (a.ravel() for a in np.meshgrid(g, g))
    faces = []
    for axis in range(3):
        for sign in (-half, half):
            p = np.zeros((len(u), 3))
            p[:, axis] = sign
            p[:, (axis + 1) % 3], p[:, (axis + 2) % 3] = u, v
            faces.append(p)
    return np.concatenate(faces) + np.asarray(centre)


WALL_X = 3.0  # the wall between the capture and asset 2
OCCLUDED_ASSETS = [  # id, label, centre, half size: 2 behind the wall, the others in front of it, 1 4 5 close together
    (1, "door", (1.5, 0.55, 1.0), 0.25), (2, "window", (5.0, -0.3, 1.2), 0.3),
    (3, "fire extinguisher", (1.6, -0.5, 0.8), 0.15), (4, "exit sign", (1.5, 0.55, 1.45), 0.12),
    (5, "lamp", (1.7, 0.75, 1.15), 0.15)]


def walled_scan(client, app, auth, tmp: Path) -> str:
    """A grey wall at x = 3 between the capture (six cameras at x = 0 looking along +x) and asset 2
    (a window); assets 1, 3, 4, 5 in front of it, 1, 4 and 5 close together on screen. Asset 1's
    best sighting is the camera at y = 0.3."""
    import numpy as np

    from splatscan.inventory import Sighting
    from splatscan.scene import GaussianScene, ScanDir

    classes = ["door", "window", "fire extinguisher", "exit sign", "lamp"]
    y, z = np.meshgrid(np.arange(-2.0, 2.0, 0.03), np.arange(0.0, 2.5, 0.03))
    wall = np.stack([np.full(y.size, WALL_X), y.ravel(), z.ravel()], 1)
    fx, fy = np.meshgrid(np.arange(-1.0, 6.0, 0.06), np.arange(-2.0, 2.0, 0.06))
    floor = np.stack([fx.ravel(), fy.ravel(), np.zeros(fx.size)], 1)
    parts, colours = [wall, floor], [np.full((len(wall), 3), 0.55), np.full((len(floor), 3), 0.35)]
    cams = [_facing_x(f"view_{k:03d}", (0.0, yy, 1.2)) for k, yy in enumerate((-0.5, -0.3, -0.1, 0.1, 0.3, 0.5))]
    recs = []
    for oid, label, c, h in OCCLUDED_ASSETS:
        pts = _cube_surface(c, h, 0.04)
        parts.append(pts)
        colours.append(np.tile([0.45, 0.4, 0.3], (len(pts), 1)))
        sightings = tuple(Sighting(cam.name, (100.0, 100.0, 40.0, 40.0),
                                   0.95 if cam.name == "view_004" and oid == 1 else 0.6, "mask") for cam in cams)
        recs.append(AssetRecord(oid, label, 0.9, {label: 0.9}, len(cams), len(pts), c, tuple(v - h for v in c),
                                tuple(v + h for v in c), sightings))
    means = np.concatenate(parts)
    n = len(means)
    scene = GaussianScene.from_activated(means, np.full((n, 3), 0.02), np.tile([1.0, 0, 0, 0], (n, 1)),
                                         np.full(n, 0.9), np.concatenate(colours))
    sd = ScanDir.create(tmp / "walled", "walled", classes)
    sd.write_gaussians(scene)
    sd.write_cameras(cams)
    return _import_scene(client, app, auth, sd.root, "Corridor wall (occlusion)", classes, recs)[0]


def demo_splat_scan(client, app, auth, tmp: Path, preset: str = "corridor", size: str = "small",
                    seed: int = 0) -> tuple[str, int]:
    """(scan id, the door it looks at): the demo's scene (``splatscan run --demo``: corridor,
    small, seed 0; 263 000 Gaussians, a 65 MB PLY) with its capture cameras, and each object as
    an asset whose sightings are the cameras that see its centre unobstructed (nearest best).
    Its views are not rendered (the 3D view needs none)."""
    import numpy as np

    from splatscan.inventory import Sighting
    from splatscan.scene import ScanDir
    from splatscan.synthetic.gaussians import GaussianConfig, sample_gaussians
    from splatscan.synthetic.scenes import build_scene

    scene = build_scene(preset, size, seed)
    gcfg = GaussianConfig(spacing=scene.size.gaussian_spacing, floater_fraction=scene.size.floater_fraction)
    gaussians, g_obj = sample_gaussians(scene, gcfg, np.random.default_rng([seed, 5]))
    sd = ScanDir.create(tmp / "demo", f"synthetic-{preset}-{size}-s{seed}", scene.classes)
    sd.write_gaussians(gaussians)
    sd.write_cameras(scene.cameras)
    centres = np.array([c.center for c in scene.cameras])
    recs, door = [], None
    for o in scene.objects:
        pts = gaussians.means[g_obj == o.id]
        if len(pts) < 30:
            continue
        lo, hi = pts.min(0), pts.max(0)
        c = (lo + hi) / 2
        d = c - centres
        dist = np.linalg.norm(d, axis=1)
        hit = scene.caster.cast(centres, d / dist[:, None])
        seen = [k for k in np.argsort(dist) if (hit["object_id"][k] == o.id or hit["t"][k] >= dist[k] - 0.05)
                and np.isfinite(scene.cameras[k].project(c[None])[0]).all()
                and 0 <= scene.cameras[k].project(c[None])[0][0][0] < scene.cameras[k].width
                and 0 <= scene.cameras[k].project(c[None])[0][0][1] < scene.cameras[k].height][:8]
        if not seen:
            continue
        sightings = tuple(Sighting(scene.cameras[k].name, (10.0, 10.0, 20.0, 20.0), round(0.95 - 0.05 * i, 2), "mask")
                          for i, k in enumerate(seen))
        recs.append(AssetRecord(len(recs) + 1, o.label, 0.8, {o.label: 0.8}, len(seen), len(pts),
                                tuple(c), tuple(lo), tuple(hi), sightings))
        if door is None and o.label == "door":
            door = len(recs)
    sid, _ = _import_scene(client, app, auth, sd.root, "Demo corridor (splat)", scene.classes, recs)
    return sid, door
