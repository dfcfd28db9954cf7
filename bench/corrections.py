"""Inspectors' corrections on medium synthetic scans: how many edits turn the codebook's
inventory into a correct one, whether making them through the REST API gives that inventory,
and whether they survive a re-run of the codebook with another parameter.

    python bench/corrections.py --plain /tmp/bench/plain --work /tmp/cb-bench \\
        [--scans corridor-medium-s0,office-medium-s0] [--presets default,paper] [--rerun tau_overlap=0.25]

For each scan (``--plain``/<scan>, paper detector noise) and codebook preset (the results
``--plain``/<scan>-out for default, <scan>-out-paper for paper, copied under ``--work``):

1. **edits to correct** (``splatscan.evaluate.edits.planned_corrections``, metrics.json's
   ``edits_to_correct``): relabels, deletions, merges, splits, additions, per class and in total;
2. **the simulated inspector over REST**: the in-process API (``services.api.app.create_app``
   with a real PostgreSQL schema of its own, Redis for its change notices, a local object
   store) holds the scan (its cameras, splat and depth, uploaded with the scan store's own
   functions, not an archive) and the result as a succeeded codebook job; each planned
   correction is one request (PATCH label / deleted, POST …/assets, …/merge, …/{id}/split, the
   new ids a split answers used by the merge or relabel after it), answered or refused;
3. **after the inspector**: the scan's edit log (read from the database) materialised into a
   corrected result (``splatscan.corrections.materialise``) and planned again: what is left, and
   the refused requests with the API's reasons; the inspector looks again (``--rounds``, while
   fewer are left), and the library's ``simulate_inspector`` makes the first round alone, to
   compare (a split or an add over REST is outlined as in the library: by the true object's
   instance mask in the view);
4. **the register and the exports**: ``GET …/exports/csv`` (rows, ``X-Corrected-Assets``) and
   the register stage on the corrected result with its GeoJSON and CSV exports (the corrections'
   counts and the assets they list);
5. **a codebook re-run** (``splatscan codebook --preset P --set`` ``--rerun``, made under
   ``--work`` when missing) published as a newer job: the service re-anchors the edits
   (``splatscan.infra.edits.correct_job``, timed) and the library's ``apply_edits`` alone (timed);
   each edit is *kept* (applied, its effect found on the re-run's corrected inventory), a
   *conflict* (listed with its reason) or *lost* (neither: must be 0).

Writes bench/results/corrections.json and prints a table. A codebook re-run of a medium scan
takes 3-6 minutes on 2 shared cores; the rest a few minutes per scan and preset.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _results import write_json  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "corrections.json"
PG_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
# what the API projects adds and splits into: cameras, splat, per-view depth (depth/tiles/ is the
# codebook's render cache, not an input a scan is imported with)
SCAN_PARTS = ("scan.json", "sparse/**/*", "gaussians.ply", "depth/*.npy")
KINDS = ("relabel", "delete", "merge", "split", "add")
RESULT_OF = {"default": "{scan}-out", "paper": "{scan}-out-paper"}


class NoQueue:
    """The API's enqueuer: no job of this bench goes through the queue."""

    def enqueue(self, stage: str, job_id: str) -> str:
        raise RuntimeError(f"the corrections bench queues no stage ({stage} of job {job_id})")

    def revoke(self, task_id: str) -> None:
        pass


@contextlib.contextmanager
def service(work: Path) -> Iterator[dict[str, Any]]:
    """The API in this process on a PostgreSQL schema of its own (dropped afterwards), a local
    object store under ``work``, Redis on the default broker URL: ``{client, app, auth}``."""
    from fastapi.testclient import TestClient

    from services.api.app import create_app
    from splatscan.infra.db import drop_schema, make_engine, make_session_factory, migrate
    from splatscan.infra.keys import create_key
    from splatscan.infra.settings import Settings, StorageSettings

    schema = f"bench_cb_{uuid.uuid4().hex[:8]}"
    engine = make_engine(PG_URL, schema)
    migrate(engine)
    sessions = make_session_factory(engine)
    shutil.rmtree(work, ignore_errors=True)
    settings = Settings(
        environment="test",
        database_url=PG_URL,
        database_schema=schema,
        storage=StorageSettings(backend="local", root=work / "objects"),
        work_dir=work / "work",
        api_key_pepper="bench-pepper",
    )
    with sessions.begin() as s:
        _, token = create_key(s, "bench-inspectors", "bench-pepper", name="simulated-inspector")
    try:
        app = create_app(settings, enqueuer=NoQueue(), sessions=sessions)
        with TestClient(app) as client:
            yield {"client": client, "app": app, "auth": {"Authorization": f"Bearer {token}"}}
    finally:
        engine.dispose()
        admin = make_engine(PG_URL)
        drop_schema(admin, schema)
        admin.dispose()
        shutil.rmtree(work, ignore_errors=True)


def import_scan(api: dict[str, Any], scan_root: Path) -> str:
    """A new scan of the API holding ``scan_root``'s cameras, splat and depth (the scan store's
    ``stage_files`` + ``switch``, as the reconstruction import stores an archive's files)."""
    from splatscan.infra import scanstore
    from splatscan.infra.db import Scan
    from splatscan.scene import ScanDir

    client, auth, app = api["client"], api["auth"], api["app"]
    sd = ScanDir(scan_root)
    r = client.post("/v1/scans", json={"name": scan_root.name, "classes": sd.classes}, headers=auth)
    r.raise_for_status()
    sid = r.json()["id"]
    files = {p.relative_to(scan_root).as_posix() for part in SCAN_PARTS for p in scan_root.glob(part) if p.is_file()}
    staged = scanstore.stage_files(app.state.storage, sid, scan_root, files, replace=True)
    scanstore.switch(app.state.storage, staged)
    with app.state.sessions.begin() as s:
        s.get(Scan, sid).has_reconstruction = True
    return sid


def publish(api: dict[str, Any], sid: str, result: Path, params: dict, scan_root: Path) -> tuple[str, float | None]:
    """``result`` as a succeeded codebook job, the scan's current inventory, as the inventory
    publisher makes it (the scan's edits re-anchored onto it: ``correct_job``). Returns (job id,
    seconds of the re-anchoring, None when the scan had no edits)."""
    from splatscan import inventory
    from splatscan.infra import edits, layout, records
    from splatscan.infra.db import Job
    from splatscan.infra.storage import put_tree

    app = api["app"]
    with app.state.sessions.begin() as s:
        job = Job(scan_id=sid, stages=["codebook"], params=params, status="succeeded")
        s.add(job)
        s.flush()
        put_tree(app.state.storage, layout.result_prefix(sid, job.id), result)
        records.replace_inventory(s, sid, job.id, inventory.read_inventory(result), {})
        t0 = time.perf_counter()
        changed = edits.correct_job(s, sid, job.id, result, scan_root)
        seconds = time.perf_counter() - t0 if changed is not None else None
        job_id = job.id
    app.state.inventory_cache.drop_scan(sid)
    return job_id, seconds


def split_region(api_mask: bool, scan_root: Path, c: Any) -> dict[str, Any]:
    """A split's or an add's region: the true object's instance mask in the view when the API
    takes masks, else its box."""
    from splatscan.evaluate.edits import gt_mask
    from splatscan.scene import ScanDir

    rle = gt_mask(ScanDir(scan_root), c.view, c.gt) if api_mask else None
    return {"mask": rle} if rle is not None else {"box": list(c.box or ())}


def request_of(c: Any, pieces: dict, redirects: dict, region: dict | None) -> tuple[str, str, dict] | str:
    """(method, path, body) of one planned correction, or why it cannot be asked."""

    def now(i: int) -> int:
        while i in redirects and redirects[i] != i:
            i = redirects[i]
        return i

    comment = f"true object {c.gt}"
    if c.kind == "delete":
        return "PATCH", f"assets/{now(c.asset_ids[0])}", {"deleted": True, "comment": comment}
    if c.kind == "split":
        return "POST", f"assets/{now(c.asset_ids[0])}/split", {"view": c.view, **(region or {}), "comment": comment}
    if c.kind == "merge":
        missing = [pid for pid in c.pieces_from if (pid, c.gt) not in pieces]
        ids = sorted(
            {now(i) for i in [*c.asset_ids, *(pieces[(p, c.gt)] for p in c.pieces_from if (p, c.gt) in pieces)]}
        )
        if len(ids) < 2:
            return f"fewer than two assets left to merge (the split pieces of {missing} were not made)"
        return "POST", "assets/merge", {"asset_ids": ids, "comment": comment}
    if c.kind == "relabel":
        if c.asset_ids:
            target = c.asset_ids[0]
        elif (c.pieces_from[0], c.gt) in pieces:
            target = pieces[(c.pieces_from[0], c.gt)]
        else:
            return f"the split piece of asset {c.pieces_from[0]} was not made"
        return "PATCH", f"assets/{now(target)}", {"label": c.label, "comment": comment}
    return (
        "POST",
        "assets",
        {"label": c.label, "view": c.view, **(region or {"box": list(c.box or ())}), "comment": comment},
    )


HOLDER = re.compile(r"asset (\d+) already holds the added asset's Gaussians")
NOT_SEEN = re.compile(r"has no sighting in view '[^']*'; split it in one of \[([^\]]*)\]")


def add_as_split(api: dict[str, Any], sid: str, c: Any, holder: int, region: dict, seconds: dict) -> list[str]:
    """An add the API refused because asset ``holder`` holds the object's Gaussians, made as the
    split of the object off that asset (and a relabel of the piece when its label is not the
    object's), as ``simulate_inspector`` does; returns the requests' outcomes."""
    client, auth = api["client"], api["auth"]
    why = f"true object {c.gt}: its add was refused, so split off asset {holder}"
    t0 = time.perf_counter()
    r = client.post(
        f"/v1/scans/{sid}/assets/{holder}/split", json={"view": c.view, **region, "comment": why}, headers=auth
    )
    seconds["split"] += time.perf_counter() - t0
    if r.status_code != 201:
        return [f"split {r.status_code}"]
    out = ["split 201"]
    if c.label is not None and r.json()["label"] != c.label:
        t0 = time.perf_counter()
        q = client.patch(
            f"/v1/scans/{sid}/assets/{r.json()['id']}", json={"label": c.label, "comment": why}, headers=auth
        )
        seconds["relabel"] += time.perf_counter() - t0
        out.append(f"relabel {q.status_code}")
    return out


def inspect_over_rest(api: dict[str, Any], sid: str, plan: list, scan_root: Path, api_mask: bool) -> dict[str, Any]:
    """The planned corrections made one after another over REST; what each answered. As
    ``simulate_inspector``: a merge or relabel naming an asset whose split was refused is left out,
    an add refused because an asset holds the object's Gaussians becomes a split of it, and a split
    refused because the asset is not seen in its view (an earlier split took it) is drawn in the
    best of its other views the refusal lists."""
    from splatscan.evaluate.edits import drawn_in

    client, auth = api["client"], api["auth"]
    pieces: dict[tuple[int, int | None], int] = {}
    redirects: dict[int, int] = {}
    refused_split: dict[int, str] = {}
    made, refused, instead = 0, [], []
    seconds = {k: 0.0 for k in KINDS}
    counts = {k: 0 for k in KINDS}
    for c in plan:
        blocked = [i for i in (*c.asset_ids, *c.pieces_from) if i in refused_split] if c.kind != "split" else []
        region = split_region(api_mask, scan_root, c) if c.kind in ("split", "add") else None
        req = (
            f"asset {blocked[0]}'s planned split was refused ({refused_split[blocked[0]]})"
            if blocked
            else request_of(c, pieces, redirects, region)
        )
        if isinstance(req, str):
            refused.append({"kind": c.kind, "asset_ids": list(c.asset_ids), "gt": c.gt, "status": None, "reason": req})
            if c.kind == "split":
                refused_split[c.asset_ids[0]] = req
            continue
        method, path, body = req
        t0 = time.perf_counter()
        r = client.request(method, f"/v1/scans/{sid}/{path}", json=body, headers=auth)
        seconds[c.kind] += time.perf_counter() - t0
        counts[c.kind] += 1
        seen = NOT_SEEN.search(str(r.json().get("detail", ""))) if c.kind == "split" and r.status_code == 409 else None
        if seen is not None and (again := drawn_in(c, re.findall(r"'([^']+)'", seen.group(1)))) is not c:
            c = again  # the asset is no longer seen in that view (an earlier split took it): draw it in another
            body = {"view": c.view, **split_region(api_mask, scan_root, c), "comment": body["comment"]}
            t0 = time.perf_counter()
            r = client.request(method, f"/v1/scans/{sid}/{path}", json=body, headers=auth)
            seconds[c.kind] += time.perf_counter() - t0
            counts[c.kind] += 1
        if r.status_code not in (200, 201):
            detail = r.json().get("detail", r.text) if r.headers.get("content-type", "").endswith("json") else r.text
            holder = HOLDER.search(str(detail)) if c.kind == "add" else None
            if holder is not None:
                outcome = add_as_split(api, sid, c, int(holder.group(1)), split_region(api_mask, scan_root, c), seconds)
                instead.append({"gt": c.gt, "holder": int(holder.group(1)), "requests": outcome})
                if outcome[0] == "split 201":
                    made += 1
                    continue
            refused.append(
                {"kind": c.kind, "asset_ids": list(c.asset_ids), "gt": c.gt, "status": r.status_code, "reason": detail}
            )
            if c.kind == "split":
                refused_split[c.asset_ids[0]] = str(detail)
            continue
        made += 1
        if c.kind == "split":
            pieces[(c.asset_ids[0], c.gt)] = int(r.json()["id"])
        if c.kind == "merge":
            redirects.update({i: int(r.json()["id"]) for i in body["asset_ids"]})
    return {
        "requests": sum(counts.values()) + sum(len(x["requests"]) for x in instead),
        "made": made,
        "refused": refused,
        "adds_made_as_splits": instead,
        "split_region": "gt instance mask" if api_mask else "gt box",
        "add_region": "gt instance mask" if api_mask else "gt box",
        "seconds_per_kind": {k: round(seconds[k], 2) for k in KINDS},
        "requests_per_kind": counts,
        "seconds": round(sum(seconds.values()), 2),
    }


def short_counts(block: dict[str, Any]) -> dict[str, Any]:
    """The edits_to_correct block without its rule text."""
    return {k: v for k, v in block.items() if k != "rule"}


def left_over(plan: list, labels: dict[int, str]) -> list[dict[str, Any]]:
    return [
        {
            "kind": c.kind,
            "asset_ids": list(c.asset_ids),
            "gt": c.gt,
            "label": c.label or (labels.get(c.asset_ids[0]) if c.asset_ids else None),
        }
        for c in plan
    ]


def kept_conflicts_lost(c: Any, edits: list, made_on: Any) -> dict[str, Any]:
    """Each edit in effect on ``c``: kept (applied, and its effect found there, or, where a later
    edit undid it, as on ``made_on``, the inventory of the job it was made on: *superseded*), a
    conflict (with its reason) or lost."""
    from splatscan.corrections import effect_found

    conflicts = {x.edit_id: x for x in c.conflicts}
    applied = set(c.applied)
    reverted = set(c.reverted)
    kept, superseded, lost = 0, [], []
    per_kind: dict[str, dict[str, int]] = {}
    for e in edits:
        if e.kind == "revert" or e.id in reverted:
            continue
        row = per_kind.setdefault(e.kind, {"kept": 0, "conflicts": 0, "lost": 0})
        if e.id in conflicts:
            row["conflicts"] += 1
        elif e.id in applied and (effect_found(c, e) or not effect_found(made_on, e)):
            row["kept"] += 1
            kept += 1
            if not effect_found(c, e):
                superseded.append({"edit": e.id, "kind": e.kind, "asset_ids": list(e.asset_ids)})
        else:
            row["lost"] += 1
            lost.append({"edit": e.id, "kind": e.kind, "asset_ids": list(e.asset_ids), "applied": e.id in applied})
    reasons: dict[str, int] = {}
    for x in c.conflicts:
        reasons[f"{x.kind} {x.reason}"] = reasons.get(f"{x.kind} {x.reason}", 0) + 1
    return {
        "edits": sum(sum(r.values()) for r in per_kind.values()),
        "kept": kept,
        "kept_superseded": superseded,
        "conflicts": len(c.conflicts),
        "lost": len(lost),
        "lost_edits": lost,
        "per_kind": per_kind,
        "conflict_reasons": reasons,
        "conflict_details": [x.to_json() for x in c.conflicts],
    }


def exports_after(api: dict[str, Any], sid: str, scan_root: Path, corrected_dir: Path, c: Any) -> dict[str, Any]:
    """What the API's inventory export, the register and its exports say of the corrected inventory."""
    from splatscan.register.run import run_register

    client, auth = api["client"], api["auth"]
    r = client.get(f"/v1/scans/{sid}/exports/csv", headers=auth)
    r.raise_for_status()
    rows = list(csv.DictReader(io.StringIO(r.text)))
    visible = {a.object_id: a.label for a in c.visible()}
    api_labels = {int(x["asset_id"]): x["label"] for x in rows}
    out: dict[str, Any] = {
        "corrected_assets": c.assets_corrected,
        "visible_assets": len(visible),
        "api_csv": {
            "rows": len(rows),
            "x_corrected_assets": int(r.headers.get("X-Corrected-Assets", -1)),
            "labels_match": api_labels == visible,
        },
        "api_scan_corrected_assets": client.get(f"/v1/scans/{sid}", headers=auth).json().get("corrected_assets"),
    }
    t0 = time.perf_counter()
    summary = run_register(scan_root, corrected_dir)
    out["register"] = {
        "seconds": round(time.perf_counter() - t0, 1),
        "n_assets": summary.get("assets"),
        "assets_corrected": summary.get("assets_corrected"),
    }
    reg = json.loads((corrected_dir / "register" / "register.json").read_text())
    out["register"]["corrections"] = reg.get("corrections")
    out["register"]["labels_match"] = {a["id"]: a["label"] for a in reg["assets"]} == visible
    exp = corrected_dir / "exports"
    for fmt, dst in (("geojson", exp / "geojson"), ("csv", exp / "register.csv")):
        subprocess.run(
            [
                sys.executable,
                "-m",
                "splatscan",
                "export",
                str(scan_root),
                str(corrected_dir),
                "--format",
                fmt,
                "--out",
                str(dst),
            ],
            check=True,
            capture_output=True,
            text=True,
        )
    with (exp / "register.csv").open() as f:
        out["register_csv_rows"] = sum(1 for _ in csv.DictReader(f))
    geo = sorted((exp / "geojson").glob("*.geojson"))
    out["geojson_corrections"] = sorted(
        {
            json.dumps(v.get("corrections"), sort_keys=True)
            for p in geo
            for v in [json.loads(p.read_text())]
            if isinstance(v, dict) and v.get("corrections") is not None
        }
    )
    return out


def rerun_codebook(plain: Path, work: Path, scan: str, preset: str, setting: str) -> tuple[Path, float | None]:
    """The codebook re-run with ``--set setting`` under ``work`` (reused when there)."""
    out = work / f"{scan}-rerun-{preset}"
    if (out / "codebook.json").is_file():
        return out, None
    t0 = time.perf_counter()
    subprocess.run(
        [
            "nice",
            "-n",
            "15",
            sys.executable,
            "-m",
            "splatscan",
            "codebook",
            str(plain / scan),
            "--out",
            str(out),
            "--preset",
            preset,
            "--set",
            setting,
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return out, time.perf_counter() - t0


def result_copy(plain: Path, work: Path, scan: str, preset: str) -> Path:
    """The lead's result of ``scan`` and ``preset``, copied under ``work`` (read-only there)."""
    src = plain / RESULT_OF[preset].format(scan=scan)
    dst = work / f"{scan}-{preset}" / "result"
    if not (src / "codebook.json").is_file():
        raise SystemExit(
            f"{src}/codebook.json is missing: run `splatscan codebook {plain / scan} --out {src}"
            f"{' --preset paper' if preset == 'paper' else ''}` first"
        )
    if not (dst / "codebook.json").is_file():
        shutil.rmtree(dst, ignore_errors=True)
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(
            src, dst, ignore=shutil.ignore_patterns("edits.json", "*.corrected*", "register", "checks", "metrics.json")
        )
    return dst


def library_round(scan_root: Path, result: Path, plan: list, out: Path) -> dict[str, Any]:
    """The same first round through the library (``simulate_inspector``, no service), to compare."""
    from splatscan.corrections import materialise
    from splatscan.evaluate.edits import planned_corrections, simulate_inspector

    t0 = time.perf_counter()
    edits, skipped = simulate_inspector(scan_root, result, plan)
    seconds = time.perf_counter() - t0
    materialise(scan_root, result, edits, out)
    after, _ = planned_corrections(scan_root, out)
    return {"made": len(edits), "skipped": skipped, "seconds": round(seconds, 2), "after": short_counts(after)}


def run_one(
    plain: Path, work: Path, scan: str, preset: str, setting: str, max_rounds: int, with_library: bool
) -> dict[str, Any]:
    from services.api import schemas
    from splatscan.corrections import apply_edits, load_base, materialise
    from splatscan.evaluate.edits import planned_corrections
    from splatscan.infra.edits import scan_edits
    from splatscan.inventory import read_inventory
    from splatscan.scene import ScanDir

    scan_root, here = plain / scan, work / f"{scan}-{preset}"
    result = result_copy(plain, work, scan, preset)
    t: dict[str, float] = {}
    t0 = time.perf_counter()
    before, plan = planned_corrections(scan_root, result)
    t["plan_s"] = time.perf_counter() - t0
    rerun, rerun_s = rerun_codebook(plain, work, scan, preset, setting)
    if rerun_s is not None:
        t["rerun_codebook_s"] = rerun_s
    api_mask = "mask" in schemas.AssetSplit.model_fields and "mask" in schemas.AssetAdd.model_fields
    with service(here / "service") as api:
        t0 = time.perf_counter()
        sid = import_scan(api, scan_root)
        job, _ = publish(api, sid, result, {}, scan_root)
        t["import_and_publish_s"] = time.perf_counter() - t0
        corrected_dir = here / "corrected"
        rounds: list[dict[str, Any]] = []
        left = plan
        for k in range(max_rounds):  # the inspector looks again at what is left, while it gets fewer
            rest = inspect_over_rest(api, sid, left, scan_root, api_mask)
            with api["app"].state.sessions() as s:
                edits = scan_edits(s, sid)
            t0 = time.perf_counter()
            materialise(scan_root, result, edits, corrected_dir, job=job)
            t[f"materialise_round{k + 1}_s"] = time.perf_counter() - t0
            after, left = planned_corrections(scan_root, corrected_dir)
            labels = {a.object_id: a.label for a in read_inventory(corrected_dir)}
            rounds.append(
                {
                    "round": k + 1,
                    **rest,
                    "edits_recorded": len(edits),
                    "after": {**short_counts(after), "left": left_over(left, labels)},
                }
            )
            if after["total"] == 0 or (k and after["total"] >= rounds[-2]["after"]["total"]):
                break
        t0 = time.perf_counter()
        means = ScanDir(scan_root).gaussians().means
        t["splat_read_s"] = time.perf_counter() - t0
        c1 = apply_edits(load_base(result, job=job, means=means), edits)
        exports = exports_after(api, sid, scan_root, corrected_dir, c1)

        job2, service_s = publish(
            api, sid, rerun, {"codebook": {setting.split("=")[0]: setting.split("=")[1]}}, scan_root
        )
        base2 = load_base(rerun, job=job2, means=means)
        t0 = time.perf_counter()
        c2 = apply_edits(base2, edits)
        library_s = time.perf_counter() - t0
        api_conflicts = api["client"].get(f"/v1/scans/{sid}/edits/conflicts", headers=api["auth"]).json()
    carried = kept_conflicts_lost(c2, edits, c1)
    carried.update(
        service_reanchor_s=round(service_s or 0.0, 3),
        library_apply_s=round(library_s, 3),
        api_conflicts=len(api_conflicts.get("items", [])),
        assets_corrected=c2.assets_corrected,
    )
    library = library_round(scan_root, result, plan, here / "library-corrected") if with_library else None
    raw2, _ = planned_corrections(scan_root, rerun)
    materialise(scan_root, rerun, edits, here / "rerun-corrected", job=job2)
    after2, left2 = planned_corrections(scan_root, here / "rerun-corrected")
    labels2 = {a.object_id: a.label for a in read_inventory(here / "rerun-corrected")}
    return {
        "scan": scan,
        "preset": preset,
        "edits_to_correct": short_counts(before),
        "inspector": rounds[0],
        "after_inspector": rounds[0]["after"],
        "inspector_rounds": rounds,
        "library_round1": library,
        "after_last_round": rounds[-1]["after"],
        "exports": exports,
        "rerun": {
            "set": setting,
            "edits_to_correct_raw": short_counts(raw2),
            "edits_to_correct_with_edits": short_counts(after2),
            "left": left_over(left2, labels2),
            "n_assets": len(read_inventory(rerun)),
            **carried,
        },
        "timings_s": {k: round(v, 2) for k, v in t.items()},
    }


def print_tables(runs: list[dict[str, Any]]) -> None:
    head = "".join(f"{k[:5]:>6}" for k in KINDS)
    print(f"{'scan':<20}{'preset':<8}{'edits to correct':<17}{'total':>6}{head}")
    for r in runs:
        for name, block in (
            ("before", r["edits_to_correct"]),
            ("round 1", r["after_inspector"]),
            *([("library round 1", r["library_round1"]["after"])] if r["library_round1"] else []),
            (f"round {len(r['inspector_rounds'])}", r["after_last_round"]),
            ("re-run", r["rerun"]["edits_to_correct_raw"]),
            ("+ edits", r["rerun"]["edits_to_correct_with_edits"]),
        ):
            print(
                f"{r['scan']:<20}{r['preset']:<8}{name:<17}{block['total']:>6}"
                + "".join(f"{block[k]:>6}" for k in KINDS)
            )
    print()
    classes = sorted({c for r in runs for c in r["edits_to_correct"]["per_class"]})
    for scan in dict.fromkeys(r["scan"] for r in runs):
        mine = {r["preset"]: r for r in runs if r["scan"] == scan}
        print(f"{scan}: edits to correct per class (before -> after the inspector)")
        print(f"  {'class':<20}" + "".join(f"{p:>16}" for p in mine))
        for cls in classes:
            cells = []
            for r in mine.values():
                b = r["edits_to_correct"]["per_class"].get(cls, {}).get("total", 0)
                a = r["after_inspector"]["per_class"].get(cls, {}).get("total", 0)
                cells.append(f"{b:>3} -> {a:<3}")
            if any(not c.startswith("  0 -> 0") for c in cells):
                print(f"  {cls:<20}" + "".join(f"{c:>16}" for c in cells))
    print()
    print(
        f"{'scan':<20}{'preset':<8}{'requests':>9}{'refused':>8}{'kept':>6}{'confl':>6}{'lost':>5}"
        f"{'service s':>10}{'apply s':>8}  export/register corrected assets"
    )
    for r in runs:
        x, e, rounds = r["rerun"], r["exports"], r["inspector_rounds"]
        asked, refused = sum(q["requests"] for q in rounds), sum(len(q["refused"]) for q in rounds)
        print(
            f"{r['scan']:<20}{r['preset']:<8}{asked:>9}{refused:>8}"
            f"{x['kept']:>6}{x['conflicts']:>6}{x['lost']:>5}{x['service_reanchor_s']:>10}{x['library_apply_s']:>8}"
            f"  {e['corrected_assets']} / csv {e['api_csv']['x_corrected_assets']} / register "
            f"{e['register']['assets_corrected']}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plain", type=Path, required=True, help="folder of the scans and their codebook results")
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--scans", default="corridor-medium-s0,office-medium-s0")
    ap.add_argument("--presets", default="default,paper")
    ap.add_argument("--rerun", default="tau_overlap=0.25", help="the codebook re-run's --set")
    ap.add_argument("--rounds", type=int, default=2, help="the inspector's rounds: each makes what is left")
    ap.add_argument("--no-library", action="store_true", help="skip the library's own first round (a cross-check)")
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args()
    os.environ.setdefault("PYTHONPATH", str(Path(__file__).resolve().parents[1] / "shared"))
    runs = []
    for scan in args.scans.split(","):
        for preset in args.presets.split(","):
            t0 = time.perf_counter()
            runs.append(run_one(args.plain, args.work, scan, preset, args.rerun, args.rounds, not args.no_library))
            print(f"{scan} {preset}: {time.perf_counter() - t0:.0f} s", flush=True)
    doc = {
        "benchmark": "corrections",
        "date_utc": time.strftime("%Y-%m-%d", time.gmtime()),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores (shared), {platform.python_implementation()} "
        f"{platform.python_version()}",
        "setup": {
            "scans": args.scans,
            "presets": args.presets,
            "noise": "paper",
            "rerun_set": args.rerun,
            "api": "in-process FastAPI app (TestClient), PostgreSQL schema of its own, Redis notices, "
            "local object store",
        },
        "runs": runs,
    }
    write_json(args.results, doc)
    print_tables(runs)


if __name__ == "__main__":
    main()
