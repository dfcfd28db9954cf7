"""The comparison stage: BASE scan + result, NEW scan + result -> OUT/changes.json (docs/rescans.md).

``run_comparison(base_scan, base_result, new_scan, new_result, out_root, params, progress)``
aligns NEW to BASE (``splatscan.compare.align``), matches the assets of the classes both scans
share (``splatscan.compare.match``), carries the base's asset ids forward and writes
``changes.json``, ``changes.csv`` and ``changes_floorplan.png``. The codebook.json files are
read, never rewritten.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from splatscan import int_sets
from splatscan.compare.params import CompareParams
from splatscan.errors import FormatError, InputError
from splatscan.progress import ProgressFn, no_progress

if TYPE_CHECKING:
    from splatscan.compare.align import Similarity
    from splatscan.compare.match import Asset, Record
    from splatscan.compare.surfaces import Surfaces
    from splatscan.compare.views import Look
    from splatscan.register.model import Register
    from splatscan.scene.gaussians import GaussianScene
    from splatscan.scene.scandir import ScanDir

CHANGES_FORMAT = "splatscan-changes/1"
CLASSES = ("unchanged", "moved", "removed", "added", "relabelled", "unverified")
CHANGES_FILE = "changes.json"
FIGURE_FILE = "changes_floorplan.png"
CSV_FILE = "changes.csv"
F64 = npt.NDArray[np.float64]
Bools = npt.NDArray[np.bool_]
Groups = dict[int, npt.NDArray[np.int64]]  # object_gaussians.npz: {object id: its rows of gaussians.ply}


def _result(scan_root: Path, result: Path | None, which: str) -> dict[str, Any]:
    from splatscan.inventory import read_codebook

    if result is None or not Path(result).is_dir():
        raise InputError(f"the {which} scan {scan_root} has no result at {result}: run the codebook stage on it "
                         f"first (`splatscan codebook {scan_root} --out RESULT`)")
    if not (Path(result) / "codebook.json").is_file():
        raise InputError(f"{result}: no codebook.json — the {which} scan has no result yet "
                         f"(run `splatscan codebook {scan_root} --out {result}`)")
    return read_codebook(result)


def _groups(result: Path) -> Groups | None:
    from splatscan.register.geometry import read_object_gaussians

    if not (Path(result) / "object_gaussians.npz").is_file():
        return None
    return read_object_gaussians(result)


def _register(result: Path) -> Register | None:
    from splatscan.register.model import has_register, read_register

    return read_register(result) if has_register(result) else None


def _scan(root: str | Path) -> ScanDir:
    from splatscan.scene import ScanDir

    root = Path(root)
    if not (root / "scan.json").is_file():
        raise InputError(f"{root}: not a scan directory (no scan.json)")
    return ScanDir(root)


@dataclass
class _Side:
    """One side of a comparison: its scan, result, codebook, splat and object groups."""

    scan_root: Path
    result: Path
    scan: ScanDir
    codebook: dict[str, Any]
    gaussians: GaussianScene
    groups: Groups | None


def _sides(base_scan: str | Path, base_result: str | Path, new_scan: str | Path, new_result: str | Path,
           out_root: Path) -> tuple[_Side, _Side]:
    """Both sides read and checked (clear errors for a missing result or a result as OUT)."""
    broot, nroot = Path(base_scan), Path(new_scan)
    bres = Path(base_result) if base_result is not None else None
    nres = Path(new_result) if new_result is not None else None
    bscan, nscan = _scan(broot), _scan(nroot)
    bcb = _result(broot, bres, "baseline")
    ncb = _result(nroot, nres, "new")
    assert bres is not None and nres is not None  # _result refuses a missing one
    for r in (bres, nres):
        if out_root.resolve() == r.resolve():
            raise InputError(f"--out {out_root} must not be a result directory (codebook.json stays as written)")
    bg = bscan.gaussians()
    ng = nscan.gaussians() if nroot.resolve() != broot.resolve() else bg
    return (_Side(broot, bres, bscan, bcb, bg, _groups(bres)), _Side(nroot, nres, nscan, ncb, ng, _groups(nres)))


def _excluded(groups: Groups | None) -> npt.NDArray[np.int64] | None:
    """Every Gaussian of an object (left out of the registration's static structure)."""
    if not groups:
        return None
    return int_sets.unique(np.concatenate(list(groups.values())))


def _kept(assets: list[Asset], shared: list[str], side: str, params: CompareParams,
          ignored: list[dict[str, Any]]) -> list[Asset]:
    """The assets of the shared classes seen in enough masks; the others go to ``ignored``."""
    out = []
    for a in assets:
        if a.label not in shared:
            ignored.append({"side": side, "id": a.id, "label": a.label, "reason": "class not in both scans"})
        elif a.n_masks < params.min_n_masks:
            ignored.append({"side": side, "id": a.id, "label": a.label,
                            "reason": f"seen in {a.n_masks} < {params.min_n_masks} masks"})
        else:
            out.append(a)
    return out


def _describe(assets: list[Asset], side: _Side, to_base_scale: float, params: CompareParams) -> None:
    """Each asset's shape and colour descriptor from its opaque Gaussians (compare.descriptors)."""
    from splatscan.compare.descriptors import describe_assets
    from splatscan.compare.surfaces import asset_points

    g = side.gaussians
    opaque = g.opacities > 0.5
    colors = np.asarray(g.base_colors, np.float64)
    scales = np.asarray(g.scales, np.float64) * to_base_scale

    def points(oid: int) -> tuple[npt.NDArray[np.floating[Any]], npt.NDArray[np.floating[Any]]]:
        # the scales ride along as the "means" of asset_points' subsample (the same fixed pick)
        sizes, cols = asset_points(side.groups, oid, scales, colors, opaque, seed=params.seed)
        return cols, sizes

    describe_assets(assets, points)


def run_comparison(base_scan: str | Path, base_result: str | Path, new_scan: str | Path, new_result: str | Path,
                   out_root: str | Path, params: CompareParams | None = None,
                   progress: ProgressFn = no_progress) -> dict[str, Any]:
    """Compare NEW (a re-scan) with BASE; writes OUT/changes.json and returns a summary."""
    from splatscan.compare.align import median_size, register_similarity, static_points
    from splatscan.compare.descriptors import calibrate
    from splatscan.compare.match import assets_of, fold_fragments, match_assets

    params = params or CompareParams()
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    out_root = Path(out_root)
    progress(0.02, "reading the splats")
    b, n = _sides(base_scan, base_result, new_scan, new_result, out_root)
    timings["load"] = time.perf_counter() - t0

    progress(0.15, "registering the new scan to the baseline")
    t1 = time.perf_counter()
    bpts = static_points(b.gaussians, _excluded(b.groups))
    npts = static_points(n.gaussians, _excluded(n.groups))
    scale_prior = median_size(b.gaussians) / max(median_size(n.gaussians), 1e-12)
    sim, quality = register_similarity(bpts, npts, scale_prior, params)
    timings["registration"] = time.perf_counter() - t1
    progress(0.8, "matching assets")

    shared = [c for c in b.scan.classes if c in set(n.scan.classes)]
    ignored: list[dict[str, Any]] = []
    kept_base = _kept(assets_of(b.codebook, b.groups, b.gaussians.means, lambda p: np.asarray(p, np.float64)),
                      shared, "base", params, ignored)
    kept_new = _kept(assets_of(n.codebook, n.groups, n.gaussians.means, sim.apply), shared, "new", params, ignored)
    presence: _Presence | None = None
    here: dict[int, bool] | None = None
    before: dict[int, bool] | None = None
    if params.verify_surfaces:
        progress(0.82, "checking the assets against the splats")
        t3 = time.perf_counter()
        presence = _Presence(b.gaussians, n.gaussians, b.groups, n.groups, sim, params)
        here = {a.id: presence.base(a.id) >= params.presence_min for a in kept_base}
        before = {a.id: presence.new(a.id) >= params.presence_min for a in kept_new}
        timings["presence"] = time.perf_counter() - t3
    t4 = time.perf_counter()
    tolerances = None
    if params.describe_assets:
        _describe(kept_base, b, 1.0, params)
        _describe(kept_new, n, sim.s, params)
        tolerances = calibrate(kept_base, kept_new, here or {}, before or {}, params)
    records = match_assets(kept_base, kept_new, params, here, before, tolerances)
    timings["matching"] = time.perf_counter() - t4
    if presence is not None:
        progress(0.85, "checking the changes against the splats and the views")
        t3 = time.perf_counter()
        quality["presence_radius"] = round(presence.radius, 4)
        quality["views_check"] = _verify(records, presence, params, b.scan, n.scan)
        timings["verification"] = time.perf_counter() - t3
    _settle_followers(records)
    if params.fragment_gap > 0:
        fold_fragments(records, {a.id: a for a in kept_base}, {a.id: a for a in kept_new}, params.fragment_gap)
    asset_ids: dict[str, int] = {}
    _give_ids(records, b.codebook, asset_ids)
    _rooms(records, b.result, n.result)
    counts = {c: sum(r["class"] == c and r["part_of"] is None for r in records) for c in CLASSES}
    counts["fragments"] = sum(r["part_of"] is not None for r in records)
    doc = {
        "format": CHANGES_FORMAT,
        "base": {"scan": str(b.scan_root.resolve()), "name": b.scan.name, "result": str(b.result.resolve())},
        "new": {"scan": str(n.scan_root.resolve()), "name": n.scan.name, "result": str(n.result.resolve())},
        "transform": {"R": sim.R.tolist(), "t": sim.t.tolist(), "s": sim.s,
                      "convention": "x_base = s·R·x_new + t (NEW's world frame to BASE's)", **quality},
        "params": params.to_dict(),
        "classes": {"compared": shared, "base_only": [c for c in b.scan.classes if c not in set(n.scan.classes)],
                    "new_only": [c for c in n.scan.classes if c not in set(b.scan.classes)]},
        "ignored": ignored,
        "summary": counts,
        "changes": records,
        "asset_ids": asset_ids,
        **({"descriptors": tolerances.to_dict()} if tolerances is not None else {}),
        "units": "base world units (metres for synthetic scans and scans scaled by the register)",
    }
    _write(doc, out_root, bpts, b.result, timings, t0, progress)
    return {"out": str(out_root), "summary": counts, "transform": {"s": sim.s, "fitness": quality["fitness"],
                                                                   "inlier_rmse": quality["inlier_rmse"]},
            "ignored": len(ignored), "timings_s": doc["timings_s"]}


def _write(doc: dict[str, Any], out_root: Path, bpts: F64, base_result: Path, timings: dict[str, float],
           t0: float, progress: ProgressFn) -> None:
    """The floor plan, the timings, changes.csv and changes.json (written last, atomically)."""
    out_root.mkdir(parents=True, exist_ok=True)
    progress(0.9, "floor plan")
    t2 = time.perf_counter()
    try:
        from splatscan.compare.figure import plot_changes

        plot_changes(doc, bpts, base_result, out_root / FIGURE_FILE)
        doc["figure"] = FIGURE_FILE
    except Exception as exc:  # a picture is a by-product: say why, keep the changes
        doc["figure_error"] = f"{type(exc).__name__}: {exc}"
    timings["figure"] = time.perf_counter() - t2
    timings["total"] = time.perf_counter() - t0
    doc["timings_s"] = {k: round(v, 3) for k, v in timings.items()}
    _write_csv(out_root / CSV_FILE, doc["changes"])
    tmp = out_root / (CHANGES_FILE + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(out_root / CHANGES_FILE)
    progress(1.0, "done")


def _settle_followers(records: list[Record]) -> None:
    """The records that follow another (``follows``) after the splats and the views had their say
    (in place): a carried asset moved with its carrier only while the carrier still moved (or was
    relabelled), else it is an inventory change of its own; a piece of an object then takes
    whatever became of the record at the end of its host's chain."""
    from splatscan.compare.match import record_index, root_record

    index = record_index(records)
    for r in records:
        f = r.get("follows")
        if f is None or f["reason"] != "carried":
            continue
        host = index.get((f["side"], f["id"]))
        if host is not None and host.get("follows") is None and host["class"] in ("moved", "relabelled"):
            r["class"] = host["class"]
        else:
            r.update({"follows": None, "class": "removed" if r["base_id"] is not None else "added",
                      "displacement_m": None, "distance_m": None,
                      "evidence": "inventory (what carried it did not move)"})
    for r in records:
        f = r.get("follows")
        if f is None or f["reason"] != "piece_of":
            continue
        root = root_record(index, r)
        if root is not r:
            r.update({"class": root["class"], "displacement_m": root["displacement_m"],
                      "distance_m": root["distance_m"]})


def _give_ids(records: list[Record], base_codebook: Mapping[str, Any], asset_ids: dict[str, int]) -> None:
    """Stable ids (in place): a matched or removed asset keeps the base's id, an added one gets
    the next free one (``asset_ids``: new codebook id -> stable id); ``follows`` then names the
    followed record's stable id (``{"asset_id", "reason"}``) and ``part_of`` repeats that id."""
    from splatscan.compare.match import record_index

    next_id = max([int(o["id"]) for o in base_codebook["objects"]] or [0]) + 1
    for r in records:
        if r["base_id"] is not None:
            r["asset_id"] = int(r["base_id"])
        else:
            r["asset_id"] = next_id
            next_id += 1
        if r["new_id"] is not None:
            asset_ids[str(r["new_id"])] = r["asset_id"]
    index = record_index(records)
    hosts = [index.get((r["follows"]["side"], r["follows"]["id"])) if r.get("follows") else None
             for r in records]
    for r, host in zip(records, hosts, strict=False):
        if host is None:
            r["follows"], r["part_of"] = None, None
        else:
            r["follows"] = {"asset_id": host["asset_id"], "reason": r["follows"]["reason"]}
            r["part_of"] = host["asset_id"]


class _Presence:
    """Both splats in the base frame; each asset's share of Gaussians still in the other splat
    (compare.surfaces), cached."""

    def __init__(self, bg: GaussianScene, ng: GaussianScene, bgroups: Groups | None, ngroups: Groups | None,
                 sim: Similarity, params: CompareParams) -> None:
        from splatscan.compare.surfaces import Surfaces, median_spacing

        self.bg, self.ng, self.bgroups, self.ngroups, self.sim, self.params = bg, ng, bgroups, ngroups, sim, params
        self.bop, self.nop = bg.opacities > 0.5, ng.opacities > 0.5
        self.bmeans = np.asarray(bg.means, np.float64)
        self.nmeans = sim.apply(ng.means) if ng is not bg else self.bmeans
        self.bcol, self.ncol = np.asarray(bg.base_colors, np.float64), np.asarray(ng.base_colors, np.float64)
        self.radius = params.presence_radius or 1.5 * median_spacing(self.bmeans[self.bop], seed=params.seed)
        self.base_surf = Surfaces(self.bmeans[self.bop], self.bcol[self.bop])
        self.new_surf = self.base_surf if ng is bg else Surfaces(self.nmeans[self.nop], self.ncol[self.nop])
        self._b: dict[int, float] = {}
        self._n: dict[int, float] = {}

    def base(self, oid: int) -> float:
        """Share of the base asset's Gaussians still in the new splat."""
        from splatscan.compare.surfaces import asset_points

        if oid not in self._b:
            pts, cols = asset_points(self.bgroups, oid, self.bmeans, self.bcol, self.bop, seed=self.params.seed)
            self._b[oid] = self.new_surf.presence(pts, cols, self.radius, self.params.presence_colour)
        return self._b[oid]

    def new(self, oid: int) -> float:
        """Share of the new asset's Gaussians already in the base splat."""
        from splatscan.compare.surfaces import asset_points

        if oid not in self._n:
            pts, cols = asset_points(self.ngroups, oid, self.nmeans, self.ncol, self.nop, seed=self.params.seed)
            self._n[oid] = self.base_surf.presence(pts, cols, self.radius, self.params.presence_colour)
        return self._n[oid]


def _verify(records: list[Record], presence: _Presence, params: CompareParams, bscan: ScanDir,
            nscan: ScanDir) -> dict[str, Any]:
    """compare.surfaces.verify with the cached presences, then the views check; returns what the
    views check did."""
    from splatscan.compare.surfaces import verify

    p = presence
    verify(records, p.base, p.new, params.presence_min)
    if params.verify_views:
        views = _check_views(records, bscan, nscan, p.bgroups, p.ngroups, p.sim, params, p.bmeans, p.nmeans, p.bop,
                             p.nop, p.base_surf, p.new_surf, p.radius)
    else:
        views = {"checked": False, "why": "verify_views off"}
    order = {c: k for k, c in enumerate(("moved", "removed", "added", "relabelled", "unverified", "unchanged"))}
    records.sort(key=lambda r: (order[r["class"]], r["base_id"] if r["base_id"] is not None else 1 << 30,
                                r["new_id"] if r["new_id"] is not None else 1 << 30))
    return views


def _check_views(records: list[Record], bscan: ScanDir, nscan: ScanDir, bgroups: Groups | None,
                 ngroups: Groups | None, sim: Similarity, params: CompareParams, bmeans: F64, nmeans: F64,
                 bop: Bools, nop: Bools, base_surf: Surfaces, new_surf: Surfaces, radius: float) -> dict[str, Any]:
    """compare.views: each removed claim looked up in NEW's views, each added one in BASE's
    (compare.surfaces.check_views decides); occlusion by each capture's own splat (both held in
    the base frame). Returns what was checked."""
    from splatscan.compare.surfaces import asset_points, check_views
    from splatscan.compare.views import ViewEvidence

    inv = np.linalg.inv(sim.matrix)

    def occupied_in(surf: Surfaces, to_base: Callable[[F64], F64]) -> Callable[[F64], Bools]:
        def occupied(p: F64) -> Bools:
            d, _ = surf.tree.query(to_base(p), k=1, distance_upper_bound=radius)
            out: Bools = np.isfinite(d)
            return out
        return occupied

    bev = ViewEvidence(bscan, occupied_in(base_surf, lambda p: p), radius, min_visible=params.view_visible_min)
    nev = ViewEvidence(nscan, occupied_in(new_surf, sim.apply), radius / max(sim.s, 1e-12),
                       min_visible=params.view_visible_min)
    nul_b, nul_n = np.zeros((len(bmeans), 3), np.float32), np.zeros((len(nmeans), 3), np.float32)

    def removed_look(r: Record) -> Look:
        pts, _ = asset_points(bgroups, r["base_id"], bmeans, nul_b, bop, seed=params.seed)
        return nev.look(pts @ inv[:3, :3].T + inv[:3, 3], r["base_label"], seed=params.seed)

    def added_look(r: Record) -> Look:
        pts, _ = asset_points(ngroups, r["new_id"], nmeans, nul_n, nop, seed=params.seed)
        return bev.look(pts, r["label"], seed=params.seed)  # nmeans are in the base frame already

    n = check_views(records, removed_look, added_look, params.views_min, params.views_shown_min)
    return {"checked": True, "claims": n}


def _rooms(records: list[Record], base_result: Path, new_result: Path) -> None:
    """Each record's room in each scan's register (None when a result has none)."""
    try:
        breg, nreg = _register(base_result), _register(new_result)
    except FormatError:
        breg = nreg = None
    broom = {a.id: a.room for a in breg.assets} if breg else {}
    nroom = {a.id: a.room for a in nreg.assets} if nreg else {}
    for r in records:
        r["base_room"] = broom.get(r["base_id"]) if r["base_id"] is not None else None
        r["new_room"] = nroom.get(r["new_id"]) if r["new_id"] is not None else None


def _write_csv(path: Path, records: list[Record]) -> None:
    cols = ["asset_id", "class", "label", "base_label", "base_id", "new_id", "distance_m", "dx", "dy", "dz",
            "base_room", "new_room", "part_of", "claim"]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in records:
            d = r["displacement_m"] or [None, None, None]
            w.writerow([r["asset_id"], r["class"], r["label"], r["base_label"], r["base_id"], r["new_id"],
                        r["distance_m"], *d, r.get("base_room"), r.get("new_room"), r.get("part_of"), r.get("claim")])


def read_changes(out_root: str | Path) -> dict[str, Any]:
    """OUT/changes.json, checked for what readers use."""
    path = Path(out_root) / CHANGES_FILE
    if not path.is_file():
        raise FormatError(path, "file not found", hint="run `splatscan compare` first")
    try:
        doc = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(path, f"not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != CHANGES_FORMAT:
        raise FormatError(path, "wrong format", field="format", expected=f"'{CHANGES_FORMAT}'")
    for key in ("transform", "changes", "base", "new"):
        if key not in doc:
            raise FormatError(path, "missing", field=key)
    return doc


def is_comparison(out_root: str | Path) -> bool:
    path = Path(out_root) / CHANGES_FILE
    if not path.is_file():
        return False
    try:
        return bool(json.loads(path.read_text()).get("format") == CHANGES_FORMAT)
    except (OSError, ValueError, AttributeError):
        return False


# --------------------------------------------------------------------------------------------- the stage
@dataclass(frozen=True)
class CompareStageParams(CompareParams):
    """The comparison as a job stage: the matching parameters plus where the baseline is. The
    API sets ``baseline_scan_id``, ``baseline_job_id`` and ``comparison_id``; the worker fills
    ``base_scan`` / ``base_result`` with its local copies of them."""

    baseline_scan_id: str = ""
    """The baseline scan (the API checks it exists and has a result)."""
    baseline_job_id: str = ""
    """The baseline's codebook result (its current inventory when the comparison was asked for)."""
    comparison_id: str = ""
    """The comparison's id: OUT is ``<result>/comparisons/<comparison_id>/``."""
    base_scan: str = ""
    """The baseline scan directory (filled by the worker, or given to ``splatscan run``)."""
    base_result: str = ""
    """The baseline's result directory."""

    def matching(self) -> CompareParams:
        names = set(CompareParams.__dataclass_fields__)
        return CompareParams(**{k: v for k, v in self.to_dict().items() if k in names})


COMPARISONS_DIR = "comparisons"


def comparison_dir(out_root: str | Path, comparison_id: str) -> Path:
    return Path(out_root) / COMPARISONS_DIR / (comparison_id or "latest")


def run_comparison_stage(scan_root: str | Path, out_root: str | Path, params: CompareStageParams,
                         progress: ProgressFn = no_progress) -> dict[str, Any]:
    """The stage entry: compare the scan (``scan_root``, its result ``out_root``) with the
    baseline in ``params``; writes ``out_root/comparisons/<comparison_id>/``."""
    if not params.base_scan or not params.base_result:
        raise InputError("the comparison needs its baseline: base_scan and base_result (the API's "
                         "POST /v1/scans/{id}/comparisons names the baseline scan)")
    out = comparison_dir(out_root, params.comparison_id)
    summary = run_comparison(params.base_scan, params.base_result, scan_root, out_root, out, params.matching(),
                             progress)
    summary["comparison_id"] = params.comparison_id
    return summary
