"""Scans for the web app's tests: ``small`` (the fabricated reconstruction imported through the
API, its codebook result and a register with rooms, evidence crops and sightings) and ``large``
(1000 assets in 8 rooms on one storey, recorded straight into the database)."""

from __future__ import annotations

from pathlib import Path

import random
import uuid

import pytest

import fabricate
from fixtures import import_fabricated
from splatscan import inventory
from splatscan.infra import layout, records
from splatscan.infra.db import Job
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
        rooms.append(rm.Room(f"L0-R{k + 1:02d}", "L0", name, ((x0, y0), (x0 + 6, y0), (x0 + 6, y0 + 5), (x0, y0 + 5)), 30.0, 2.8))
    for i in range(1, n + 1):
        label = LABELS[min(int(rng.expovariate(0.6)), len(LABELS) - 1)]
        x, y, z = rng.uniform(0.2, 23.8), rng.uniform(0.2, 9.8), rng.uniform(0.2, 2.6)
        h = 0.15 + rng.random() * 0.5
        conf = round(0.3 + 2.2 * rng.random(), 3)
        recs.append(AssetRecord(i, label, conf, {label: conf}, 3, 50, (x, y, z), (x - h, y - h, z - h), (x + h, y + h, z + h)))
        room = next((r.id for r in rooms if r.polygon[0][0] <= x < r.polygon[1][0] and r.polygon[0][1] <= y < r.polygon[2][1]), None)
        placed.append(rm.RegisteredAsset(i, label, conf, "L0", room, (x, y, z), (x, y, z) if room else None,
                                         rm.OrientedBox((x, y, z), (2 * h, 2 * h, 2 * h), 0.0), uuid.uuid4().hex[:22], None))
    frame = rm.Frame(((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, 1.0, 0), (0, 0, 0, 1.0)), 1.0, "synthetic-metres",
                     (0.0, 0.0, 1.0), 100, 0.004)
    register = rm.Register("office", frame, (rm.Storey("L0", 0, 0.0, 2.8),), tuple(rooms), tuple(placed))
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params={}, status="succeeded")
        s.add(job)
        s.flush()
        records.replace_inventory(s, sid, job.id, recs, {})
        records.replace_register(s, sid, job.id, register, {}, register_job_id=job.id, token=uuid.uuid4().hex)
        cb = job.id
    return sid, cb
