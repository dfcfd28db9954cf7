"""The report's design section: the result's design check (RESULT/design/design_check.json,
docs/design-check.md) as the inspector reads it: how the design was aligned, how many designed
elements are installed, displaced, of another type, missing or not seen, each deviation with its
element's GlobalId, and the floor plans of the check."""

from __future__ import annotations

from html import escape
from pathlib import Path
from typing import Any

from splatscan.report.figures import png_data_uri

DEVIATION_ORDER = ("missing", "displaced", "other_type", "unverified", "not_seen")
STATUS_COLOURS = {"installed": "#2ca02c", "displaced": "#ff7f0e", "other_type": "#9467bd", "missing": "#d62728",
                  "not_seen": "#7f7f7f", "unverified": "#bcbd22", "not_checked": "#7f7f7f",
                  "not_in_design": "#1f77b4", "unconfirmed": "#7f7f7f", "duplicate": "#7f7f7f",
                  "misshapen": "#7f7f7f"}


def _e(x: Any) -> str:
    return escape(str(x if x is not None else ""))


def _status(s: str) -> str:
    return f"<span style='color:{STATUS_COLOURS.get(s, '#333')}'>{_e(s.replace('_', ' '))}</span>"


def _alignment(a: dict[str, Any]) -> str:
    rms = a.get("rms_m")
    text = f"alignment {_e(a['status'])}: {a.get('pairs', 0)} same-class pairs agree"
    if rms is not None:
        text += f", RMS {100 * float(rms):.1f} cm"
    if a.get("rotation_deg") is not None:
        text += f", rotated {float(a['rotation_deg']):.1f}°"
    if a.get("reasons"):
        text += " (" + "; ".join(_e(r) for r in a["reasons"]) + ")"
    return text


def design_section(result_dir: Path, design_dir: Path) -> str:
    """The section's HTML ("" when the result has no design check)."""
    from splatscan.design.output import JSON_NAME, read_design_check

    if not (design_dir / JSON_NAME).is_file():
        return ""
    doc = read_design_check(design_dir)
    summary: dict[str, int] = doc.get("summary", {})
    counts = "".join(f"<tr><td>{_status(k)}</td><td class=n>{v}</td></tr>" for k, v in summary.items() if v)
    rows = []
    order = {s: i for i, s in enumerate(DEVIATION_ORDER)}
    deviations = sorted((e for e in doc["elements"] if e["status"] in order),
                        key=lambda e: (order[e["status"]], str(e.get("storey")), e["global_id"]))
    for e in deviations:
        where = " / ".join(str(x) for x in (e.get("storey"), e.get("space")) if x)
        found = f"asset {e['asset_id']}" if e.get("asset_id") is not None else ""
        if e.get("distance_m") is not None:
            found += f", {float(e['distance_m']):.2f} m away"
        rows.append(f"<tr class=deviation><td>{_status(e['status'])}</td><td>{_e(e.get('class') or e['ifc_class'])}"
                    f"</td><td><code>{_e(e['global_id'])}</code></td><td>{_e(e['ifc_class'])}</td><td>{_e(where)}</td>"
                    f"<td>{_e(found)}</td><td>{_e(e.get('reason', ''))}</td></tr>")
    for a in doc["assets"]:
        if a["status"] == "not_in_design":
            where = " / ".join(str(x) for x in (a.get("storey"), a.get("room")) if x)
            rows.append(f"<tr class=deviation><td>{_status('not_in_design')}</td><td>{_e(a['class'])}</td><td></td>"
                        f"<td></td><td>{_e(where)}</td><td>asset {a['asset_id']}</td><td>installed, not in the design"
                        "</td></tr>")
    plans = "".join(f"<figure><img src='{png_data_uri(p.read_bytes())}' style='max-width:560px'>"
                    f"<figcaption>design check, storey {_e(p.stem.removeprefix('design_plan_'))}</figcaption></figure>"
                    for p in sorted(design_dir.glob("design_plan_*.png")))
    design = doc.get("design", {})
    table = (f"<table id=design-deviations><tr><th>status</th><th>class</th><th>GlobalId</th><th>IFC class</th>"
             f"<th>storey / space</th><th>found</th><th>why</th></tr>{''.join(rows)}</table>" if rows else
             "<p>Every checked element is installed where the design puts it.</p>")
    return (f"<h2 id=design>Design against as built</h2><p class=sub>{_e(design.get('file'))} "
            f"({_e(design.get('schema'))}, {len(doc['elements'])} elements checked); {_alignment(doc['alignment'])}"
            f"</p><table id=design-summary><tr><th>status</th><th>elements / assets</th></tr>{counts}</table>"
            f"{table}<div class=views>{plans}</div>")
