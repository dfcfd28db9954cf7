"""A self-contained HTML report (images inlined): per-class counts, metrics, the floor plan,
the asset table with thumbnails, views with their boxes."""

from __future__ import annotations

import html
import json
import os
from collections import Counter
from pathlib import Path

import numpy as np

from splatscan import inventory
from splatscan.report.design_section import design_section
from splatscan.report.figures import class_colors, floor_plan, png_data_uri, view_with_boxes
from splatscan.scene import ScanDir

CSS = """body{font-family:system-ui,sans-serif;margin:2em;color:#222;max-width:1200px}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ddd;padding:4px 8px;font-size:13px}
th{background:#f3f3f3;text-align:left}td.n{text-align:right;font-variant-numeric:tabular-nums}
.sw{display:inline-block;width:10px;height:10px;margin-right:6px;border-radius:2px}
.views{display:flex;flex-wrap:wrap;gap:12px}.views figure{margin:0}figcaption{font-size:12px;color:#555}
img.thumb{max-width:96px;max-height:96px}h1{margin-bottom:0}.sub{color:#666;margin-top:4px}"""


def metrics_summary(metrics: dict) -> list[tuple[str, float]]:
    """The headline numbers of metrics.json (association and detection), as (name, value)."""
    out: list[tuple[str, float]] = []
    pooled = metrics.get("association", {}).get("pooled", {})
    for k in ("miou", "precision", "recall", "f1"):
        if isinstance(pooled.get(k), (int, float)):
            out.append((f"association {k}", float(pooled[k])))
    det = metrics.get("detection", {})
    for k, name in (("map50", "detection mAP@50"), ("mlamr", "detection mLAMR")):
        if isinstance(det.get(k), (int, float)):
            out.append((name, float(det[k])))
    for cls, v in sorted((det.get("per_class") or {}).items()):
        if isinstance(v, dict) and isinstance(v.get("ap50"), (int, float)):
            out.append((f"AP@50 {cls}", float(v["ap50"])))
    reg = metrics.get("register") or {}
    for k, name in (("room_iou_mean", "register room IoU"), ("right_room", "register assets in the right room"),
                    ("right_storey", "register assets in the right storey")):
        if isinstance(reg.get(k), (int, float)):
            out.append((name, float(reg[k])))
    if isinstance((reg.get("obox_center_error_m") or {}).get("median"), (int, float)):
        out.append(("register box centre error, median (m)", float(reg["obox_center_error_m"]["median"])))
    chk = metrics.get("checks") or {}
    for k, name in (("precision", "checks precision (failures that are true violations)"),
                    ("recall", "checks recall (true violations found)")):
        if isinstance(chk.get(k), (int, float)):
            out.append((name, float(chk[k])))
    if not out:  # an unknown layout: every top-level number
        out = [(k, float(v)) for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    return out


def _e(x) -> str:
    return html.escape(str(x))


def _class_table(scan: ScanDir, assets, colors) -> str:
    counts = Counter(a.label for a in assets)
    gt = Counter(scan.gt.objects.values()) if scan.has_gt else None
    head = "<tr><th>class</th><th>assets</th>" + ("<th>ground truth objects</th>" if gt is not None else "") + "</tr>"
    rows = "".join(
        f"<tr><td><span class=sw style='background:{colors[c]}'></span>{_e(c)}</td><td class=n>{counts.get(c, 0)}</td>"
        + (f"<td class=n>{gt.get(c, 0)}</td>" if gt is not None else "") + "</tr>" for c in scan.classes)
    return f"<table>{head}{rows}<tr><th>total</th><th class=n>{len(assets)}</th>" + (
        f"<th class=n>{sum(gt.values())}</th>" if gt is not None else "") + "</tr></table>"


def _asset_table(assets, thumbs: dict[int, Path], colors, placed: dict | None = None,
                 evidence: dict[int, str] | None = None) -> str:
    """``placed``: register entries by asset id (storey, room, oriented box in the building
    frame); ``evidence``: each asset's evidence crop, as a link relative to the report."""
    placed, evidence = placed or {}, evidence or {}
    rows = []
    for a in sorted(assets, key=lambda a: -a.confidence):
        t = thumbs.get(a.object_id)
        img = f"<img class=thumb src='{png_data_uri(t.read_bytes(), 'image/jpeg')}'>" if t else ""
        size = [hi - lo for lo, hi in zip(a.bbox_min, a.bbox_max, strict=False)]
        centre = a.center
        where = ""
        if placed:
            r = placed.get(a.object_id)
            if r is not None:
                centre, size = r.obox.center, r.obox.size
                link = (f"<a class=evidence href='{_e(evidence[a.object_id])}'>{_e(r.best_view.view)}</a>"
                        if a.object_id in evidence and r.best_view else "")
                frame = (f"<br>frame {_e(r.source_frame.frame)}" + (f" at {r.source_frame.time_s:.1f} s"
                         if r.source_frame.time_s is not None else "") if r.source_frame else "")
                where = f"<td>{_e(r.storey or '—')}</td><td>{_e(r.room or 'unassigned')}</td><td>{link}{frame}</td>"
            else:
                where = "<td>—</td><td>—</td><td></td>"
        rows.append(
            f"<tr class=asset data-id={a.object_id}><td>{img}</td><td class=n>{a.object_id}</td><td><span class=sw "
            f"style='background:{colors.get(a.label, '#000')}'></span>{_e(a.label)}</td>{where}"
            f"<td class=n>{a.confidence:.3f}</td>"
            f"<td class=n>{centre[0]:.2f}, {centre[1]:.2f}, {centre[2]:.2f}</td>"
            f"<td class=n>{size[0]:.2f} × {size[1]:.2f} × {size[2]:.2f}</td>"
            f"<td class=n>{len({s.view for s in a.sightings})}</td><td class=n>{a.n_gaussians}</td></tr>")
    place_head = "<th>storey</th><th>room</th><th>evidence</th>" if placed else ""
    frame = "building frame, " if placed else ""
    return (f"<table id=assets><tr><th>thumbnail</th><th>id</th><th>label</th>{place_head}<th>confidence</th>"
            f"<th>centre ({frame}m)</th><th>box size (m)</th><th>views</th><th>Gaussians</th></tr>"
            + "".join(rows) + "</table>")


def _rooms_section(reg, result_dir: Path) -> str:
    plan = result_dir / "register" / "floorplan.png"
    img = f"<img id=floorplan src='{png_data_uri(plan.read_bytes())}' style='max-width:100%'>" if plan.is_file() else ""
    rows = "".join(f"<tr class=room><td>{_e(r.name)}</td><td>{_e(r.storey)}</td><td class=n>{r.area_m2:.1f}</td>"
                   f"<td class=n>{len(reg.assets_in(r.id))}</td></tr>" for r in reg.rooms)
    storeys = ", ".join(f"{s.id} (floor {s.elevation:.2f} m, {s.height:.2f} m high)" for s in reg.storeys)
    return (f"<h2>Rooms</h2><p class=sub>{len(reg.storeys)} storey(s): {_e(storeys)}; scale from "
            f"{_e(reg.frame.scale_source)}</p>{img}<table id=rooms><tr><th>room</th><th>storey</th><th>area (m²)</th>"
            f"<th>assets</th></tr>{rows}<tr><td>unassigned</td><td></td><td></td>"
            f"<td class=n>{len(reg.assets_in(None))}</td></tr></table>")


def _checks_section(result_dir: Path) -> str:
    """The inspection checks (docs/checks.md): each rule's outcome and source, the floor plan of
    the failures and every failing or undecided finding with its measured values."""
    from splatscan.checks.run import read_checks

    doc = read_checks(result_dir)
    plan = result_dir / doc.get("floorplan", "checks/floorplan.png")
    img = f"<img id=checks-floorplan src='{png_data_uri(plan.read_bytes())}' style='max-width:100%'>" \
        if plan.is_file() else ""
    colour = {"pass": "#2ca02c", "fail": "#d62728", "cannot_decide": "#ff9f1c"}
    rows, findings = [], []
    for r in doc["rules"]:
        c = r["counts"]
        rows.append(f"<tr class=rule><td>{_e(r['id'])}</td>"
                    f"<td>{_e(r['source']['standard'])}, {_e(r['source']['clause'])}</td><td>{_e(r['severity'])}</td>"
                    f"<td style='color:{colour[r['status']]}'>"
                    f"{_e(r['status'].replace('_', ' '))}</td><td class=n>{c['pass']}</td><td class=n>{c['fail']}</td>"
                    f"<td class=n>{c['cannot_decide']}</td></tr>")
        for st in r.get("storeys", []):
            heat = result_dir / st.get("heatmap", "")
            if st.get("heatmap") and heat.is_file():
                findings.append(f"<figure><img src='{png_data_uri(heat.read_bytes())}' style='max-width:560px'>"
                                f"<figcaption>{_e(r['id'])} {_e(st['storey'])}: {st['uncovered_m2']:.1f} m² "
                                f"({100 * (st['uncovered_share'] or 0):.1f}%) beyond the travel distance</figcaption>"
                                "</figure>")
        for it in r["items"]:
            if it["status"] == "pass":
                continue
            measured = ", ".join(f"{k} {v}" for k, v in it["measured"].items() if not isinstance(v, (list, dict)))
            findings.append(f"<tr class=finding><td>{_e(r['id'])}</td><td style='color:{colour[it['status']]}'>"
                            f"{_e(it['status'].replace('_', ' '))}</td><td>{_e(', '.join(map(str, it['assets'])))}</td>"
                            f"<td>{_e(', '.join(it['rooms']))}</td><td>{_e(it['reason'])}</td>"
                            f"<td>{_e(measured)}</td></tr>")
    figs = "".join(f for f in findings if f.startswith("<figure"))
    table = "".join(f for f in findings if f.startswith("<tr"))
    s = doc["summary"]["items"]
    return (f"<h2>Inspection checks</h2><p class=sub>{len(doc['rules'])} rules: {s['fail']} failing, "
            f"{s['cannot_decide']} undecided, {s['pass']} passing findings</p>"
            f"<table id=checks><tr><th>rule</th><th>source</th><th>severity</th><th>status</th><th>pass</th>"
            f"<th>fail</th><th>cannot decide</th></tr>{''.join(rows)}</table>{img}"
            f"<div class=views>{figs}</div>"
            + (f"<table id=findings><tr><th>rule</th><th>status</th><th>assets</th><th>rooms</th><th>why</th>"
               f"<th>measured</th></tr>{table}</table>" if table else ""))


def _metres(v) -> str:
    return "" if v is None else f"{v:.2f}"


def _changes_section(comparison: Path) -> str:
    """What changed since the baseline (docs/rescans.md): the registration's quality, the counts,
    one row per changed asset with its stable asset id, the floor plan with the moves."""
    from splatscan.compare.run import read_changes

    doc = read_changes(comparison)
    t, n = doc["transform"], doc["summary"]
    fig = comparison / doc.get("figure", "changes_floorplan.png")
    img = f"<img id=changes-floorplan src='{png_data_uri(fig.read_bytes())}' style='max-width:100%'>" \
        if fig.is_file() else ""
    rows = []
    for r in doc["changes"]:
        if r["class"] == "unchanged":
            continue
        label = r["label"] if r["class"] != "relabelled" else f"{r['base_label']} → {r['label']}"
        rooms = " → ".join(x for x in (r.get("base_room"), r.get("new_room")) if x) or ""
        change = r["class"] + (f" ({r['claim']})" if r["class"] == "unverified" and r.get("claim") else "") \
            + (f", part of {r['part_of']}" if r.get("part_of") is not None else "")
        rows.append(f"<tr><td class=n>{r['asset_id']}</td><td>{_e(change)}</td><td>{_e(label)}</td>"
                    f"<td class=n>{'' if r['base_id'] is None else r['base_id']}</td>"
                    f"<td class=n>{'' if r['new_id'] is None else r['new_id']}</td>"
                    f"<td class=n>{_metres(r.get('distance_m'))}</td>"
                    f"<td>{_e(rooms)}</td></tr>")
    ignored = ""
    if doc["ignored"]:
        one_sided = doc["classes"]["base_only"] + doc["classes"]["new_only"]
        ignored = f"<p class=sub>Not compared: {len(doc['ignored'])} assets of classes only one scan has " \
                  f"({_e(', '.join(one_sided))}).</p>"
    return (f"<h2>Changes since {_e(doc['base']['name'])}</h2><p class=sub>"
            + ", ".join(f"{v} {k}" for k, v in n.items())
            + f" · registration: scale {t['s']:.4f}, fitness {t['fitness']:.3f}, inlier RMSE {t['inlier_rmse']:.3f}"
            "</p>" + img + ignored
            + "<table id=changes><tr><th>asset</th><th>change</th><th>label</th><th>baseline id</th><th>new id</th>"
            "<th>moved (m)</th><th>room</th></tr>" + "".join(rows) + "</table>")


def _views(scan: ScanDir, assets, colors, n: int) -> str:
    per_view: dict[str, list] = {}
    label = {a.object_id: a.label for a in assets}
    # the detector's masks that the codebook assigned to each asset (rendered boxes of every
    # object, however unlikely, would bury them)
    for a in assets:
        for s in a.sightings:
            if s.source == "mask":
                per_view.setdefault(s.view, []).append((list(s.bbox), label[a.object_id], a.object_id))
    figs = []
    for view in sorted(per_view, key=lambda v: -len(per_view[v]))[:n]:
        image = scan.image_rgb(view)
        if image is None:
            continue
        jpg = view_with_boxes(image, per_view[view], colors)
        figs.append(f"<figure><img src='{png_data_uri(jpg, 'image/jpeg')}'><figcaption>{_e(view)}: "
                    f"{len(per_view[view])} assets</figcaption></figure>")
    return "<div class=views>" + "".join(figs) + "</div>" if figs else "<p>No view images in this scan.</p>"


def build_report(scan_root: str | Path, result_dir: str | Path, out_html: str | Path, *,
                 metrics: dict | None = None, timings: dict[str, float] | None = None, n_views: int = 6,
                 comparison: str | Path | None = None) -> Path:
    """Write the report of ``result_dir`` (a codebook result of ``scan_root``) to ``out_html``.
    ``comparison``: a ``splatscan compare`` folder for the changes section (default: the newest
    ``result_dir/comparisons/*/`` the compare stage wrote, if any)."""
    scan, result_dir, out_html = ScanDir(scan_root), Path(result_dir), Path(out_html)
    assets = inventory.read_inventory(result_dir)
    thumbs = inventory.write_thumbnails(scan, result_dir, assets)
    colors = class_colors(scan.classes)
    parts = [f"<!doctype html><html><head><meta charset=utf-8><title>SplatScan report: {_e(scan.name)}</title>"
             f"<style>{CSS}</style></head><body>",
             f"<h1>{_e(scan.name)}</h1><p class=sub>{len(assets)} assets in {len(scan.view_names)} views · "
             f"result {_e(result_dir)}</p>", "<h2>Assets per class</h2>", _class_table(scan, assets, colors)]
    if metrics:
        parts += ["<h2>Metrics against ground truth</h2><table><tr><th>metric</th><th>value</th></tr>",
                  "".join(f"<tr><td>{_e(k)}</td><td class=n>{v:.3f}</td></tr>" for k, v in metrics_summary(metrics)),
                  "</table>"]
    if timings:
        parts += ["<h2>Stages</h2><table><tr><th>stage</th><th>seconds</th></tr>",
                  "".join(f"<tr><td>{_e(k)}</td><td class=n>{v:.1f}</td></tr>" for k, v in timings.items()),
                  "</table>"]
    from splatscan.register.model import has_register, read_register

    placed, evidence = {}, {}
    if has_register(result_dir):
        reg = read_register(result_dir)
        parts.append(_rooms_section(reg, result_dir))
        placed = {a.id: a for a in reg.assets}
        for a in reg.assets:
            if a.best_view is not None and a.best_view.crop:
                crop = result_dir / "register" / a.best_view.crop
                evidence[a.id] = os.path.relpath(crop.resolve(), out_html.parent.resolve())
    else:
        parts.append("<h2>Floor plan</h2><p class=sub>No register for this result (run `splatscan register`): "
                     "the points and boxes of the reconstruction's frame.</p>")
        centers = np.array([c.center for c in scan.cameras.values()]).reshape(-1, 3)
        plan = floor_plan(np.asarray(scan.gaussians().means, np.float64), centers, assets, colors)
        parts.append(f"<img src='{png_data_uri(plan)}' style='max-width:100%'>")
    if (result_dir / "checks.json").is_file():
        parts.append(_checks_section(result_dir))
    from splatscan.design.keys import RESULT_DIR

    parts.append(design_section(result_dir, result_dir / RESULT_DIR))  # "" without a design check
    if comparison is None:
        found = sorted((result_dir / "comparisons").glob("*/changes.json"), key=lambda p: p.stat().st_mtime)
        comparison = found[-1].parent if found else None
    if comparison is not None:
        parts.append(_changes_section(Path(comparison)))
    parts += ["<h2>Views with boxes</h2>", _views(scan, assets, colors, n_views),
              "<h2>Asset inventory</h2>", _asset_table(assets, thumbs, colors, placed, evidence),
              f"<script type='application/json' id=inventory>{html.escape(json.dumps(inventory.to_json(assets)))}"
              "</script></body></html>"]
    out_html.parent.mkdir(parents=True, exist_ok=True)
    out_html.write_text("".join(parts), encoding="utf-8")
    return out_html
