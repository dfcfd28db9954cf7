// The floor plan's design layer (docs/web.md, docs/design-check.md): the design check of the
// scan's result (GET /v1/scans/{id}/design-check) drawn over the plan — each design element at its
// designed place in its status's colour and shape, a line from a displaced (or other-type) element
// to the asset it was matched to, the assets the design does not show ringed — with a legend, the
// deviations as a list beside the plan (filter by status; Enter, Space or a click selects one on
// the plan and its matched asset in the table), the BCF and CSV downloads, and plain words when the
// check's alignment was not trusted or the design changed since the check.

const esc = (s) => String(s ?? "").replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#x27;" })[c]);

// status → how it is drawn: colour, shape, whether hollow, its words. Colour is never alone: each
// status has its own shape and the list says the status in words.
export const STATUS = {
  installed: { color: "#17803d", shape: "circle", text: "installed", help: "an asset of the element's class where the design puts it" },
  displaced: { color: "#e67e00", shape: "square", text: "displaced", help: "an asset of its class within 3 m: the line leads to it" },
  other_type: { color: "#8e44ad", shape: "diamond", text: "other type", help: "an asset of another class where the design puts it" },
  missing: { color: "#c62828", shape: "cross", text: "missing", help: "the capture saw the place and it is bare" },
  not_seen: { color: "#6b7480", shape: "circle", hollow: true, text: "not seen", help: "the capture did not see the place: not scanned, not missing" },
  unverified: { color: "#b8860b", shape: "triangle", hollow: true, text: "unverified", help: "the place was seen but the detector did not say what stands there" },
  not_in_design: { color: "#1565c0", shape: "ring", text: "not in design", help: "an asset no design element accounts for" },
};
const DEVIATIONS = ["displaced", "other_type", "missing", "not_in_design", "unverified", "not_seen"];
const ELEMENT_STATUSES = ["installed", "displaced", "other_type", "missing", "not_seen", "unverified"];

function mark(st, x, y, r, attrs = "") {
  const s = STATUS[st], paint = s.hollow || s.shape === "ring" ? `fill="#fff" fill-opacity=".6" stroke="${s.color}"` : `fill="${s.color}" fill-opacity=".55" stroke="${s.color}"`;
  const poly = (pts) => `<polygon ${attrs} ${paint} points="${pts.map(([u, v]) => `${(x + u * r).toFixed(3)},${(y + v * r).toFixed(3)}`).join(" ")}"/>`;
  switch (s.shape) {
    case "square": return `<rect ${attrs} ${paint} x="${x - r * .8}" y="${y - r * .8}" width="${r * 1.6}" height="${r * 1.6}"/>`;
    case "diamond": return poly([[0, -1.1], [1.1, 0], [0, 1.1], [-1.1, 0]]);
    case "triangle": return poly([[0, -1.1], [1, .75], [-1, .75]]);
    case "cross": { const a = .35, b = 1; return poly([[-b, -b + a], [-b + a, -b], [0, -a], [b - a, -b], [b, -b + a], [a, 0], [b, b - a], [b - a, b], [0, a], [-b + a, b], [-b, b - a], [-a, 0]]); }
    case "ring": return `<circle ${attrs} fill="none" stroke="${s.color}" cx="${x}" cy="${y}" r="${r * 1.9}"/>`;
    default: return `<circle ${attrs} ${paint} cx="${x}" cy="${y}" r="${r}"/>`;
  }
}
const legendMark = (st) => `<svg class="sym" viewBox="-2.2 -2.2 4.4 4.4" aria-hidden="true" data-status="${esc(st)}">${mark(st, 0, 0, 1, 'stroke-width=".35"')}</svg>`;

// The register's storey an element's designed height falls in (as the check's own plan assigns it:
// the highest storey whose floor is at most 0.3 m above the element's centre).
function storeyOf(z, storeys) {
  if (!storeys.length) return null;
  const below = storeys.filter((s) => s.elevation <= z + 0.3).sort((p, q) => p.elevation - q.elevation);
  return (below.length ? below[below.length - 1] : storeys[0]).id;
}

function describe(e) {
  const what = `${e.class || e.ifc_class}${e.name ? ` “${e.name}”` : ""}`;
  switch (e.status) {
    case "displaced": return `${what}: asset ${e.asset_id} (${e.asset_class}) found ${(+e.distance_m).toFixed(2)} m from its designed place`;
    case "other_type": return `${what}: asset ${e.asset_id} is a ${e.asset_class} where the design has a ${e.class}`;
    case "missing": return `${what}: missing (the place was seen${e.seen_views ? ` in ${e.seen_views}+ views` : ""} and is bare)`;
    case "not_seen": return `${what}: not seen (the capture did not see the place)`;
    case "unverified": return `${what}: unverified (seen, but the detector did not say what stands there)`;
    case "installed": return `${what}: installed${e.asset_id != null ? ` (asset ${e.asset_id}, ${(+e.distance_m).toFixed(2)} m)` : " (the detector saw it; no asset of it)"}`;
    case "not_in_design": return `asset ${e.asset_id} (${e.class}): not in the design`;
    default: return `${what}: ${e.status}${e.reason ? ` (${e.reason})` : ""}`;
  }
}

export class DesignLayer {
  // host: the element the panel is written into; opts: api, scanId, jobId, assets (the overview's),
  // storeys (the overview's), onSelectAsset(id), redraw() (the plan again), setStorey(id)
  constructor(host, opts) {
    this.host = host; this.o = opts; this.doc = null; this.on = false; this.selected = null; this.filter = "";
    this.assets = new Map(opts.assets.map((a) => [a.id, a]));
  }

  // hasCheck: the overview's has_design_check (GET …/design-check answers 409 without one: a console error)
  async start(hasCheck) {
    if (!hasCheck) { this.host.innerHTML = this.frame(`<p class="muted" data-testid="design-none">No design check for this inventory: upload the building's IFC design (PUT /v1/scans/${esc(this.o.scanId)}/design) and run the design_check stage to compare it with the scan.</p>`, false); return; }
    this.host.innerHTML = this.frame('<p class="muted">Reading the design check…</p>', false);
    try { this.doc = await this.o.api(`/v1/scans/${this.o.scanId}/design-check?job=${this.o.jobId}`); }
    catch (e) { if (e.status !== 401) this.host.innerHTML = this.frame(`<p class="error">The design check could not be read: ${esc(e.message)}</p>`, false); return; }
    this.items = this.records();
    this.on = this.trusted();
    this.render();
    this.o.redraw();
  }

  trusted() { return ["trusted", "given"].includes(this.doc.alignment?.status); }

  // every element and not-in-design asset with a key, its plan position (building frame) and storey
  records() {
    const storeys = this.o.storeys;
    const els = this.doc.elements.map((e, i) => ({ ...e, key: `e${i}`, x: e.center[0], y: e.center[1], storey: storeyOf(e.center[2], storeys) }));
    const extra = this.doc.assets.filter((a) => a.status === "not_in_design").map((a) => {
      const mine = this.assets.get(a.asset_id), p = mine?.plan || a.center;
      return { ...a, key: `a${a.asset_id}`, x: p[0], y: p[1], storey: a.storey ?? mine?.storey ?? null };
    });
    return [...els, ...extra];
  }

  frame(body, toggle) {
    return `<h2 id="design-h">Design check</h2>
      <div class="row"><button type="button" id="design-toggle" data-testid="design-toggle" aria-pressed="${toggle && this.on}" ${toggle ? "" : "disabled"}
        aria-describedby="design-state">Design layer</button><span id="design-state" class="muted" role="status">${toggle ? (this.on ? "shown on the plan" : "hidden") : "off: nothing to show"}</span></div>${body}`;
  }

  notes() {
    const d = this.doc, out = [];
    if (!this.trusted()) {
      out.push(`<p class="error" role="alert" data-testid="design-untrusted">The design could not be aligned with the scan (alignment ${esc(d.alignment?.status || "unknown")}${(d.alignment?.reasons || []).length ? `: ${esc(d.alignment.reasons.join("; "))}` : ""}). Nothing was compared, so no element is drawn and there is no BCF. Check the register's scale and the design's storeys, then run the design check again.</p>`);
    }
    if (d.design_current === false) out.push(`<p class="error" data-testid="design-stale">The design model was replaced after this check ran: what is shown is the check of the earlier model (${esc(d.design?.file || "")}). Run the design_check stage again to check the current one.</p>`);
    else if (d.design_current == null) out.push(`<p class="muted" data-testid="design-stale">Whether this check read the scan's current design model is not known.</p>`);
    return out.join("");
  }

  count(st) { return this.items.filter((r) => r.status === st).length; }

  render() {
    const d = this.doc, a = d.alignment || {};
    const facts = `<p class="muted" data-testid="design-facts">${esc(d.design?.file || "design")} (${esc(d.design?.schema || "")}), ${d.elements.length} elements; alignment ${esc(a.status || "—")}${a.pairs != null ? `, ${a.pairs} pairs agree, RMS ${(+a.rms_m).toFixed(2)} m` : ""}.</p>`;
    const legend = `<ul class="legend" aria-label="Design layer legend" data-testid="design-legend">${Object.keys(STATUS).map((st) => `<li data-status="${st}" title="${esc(STATUS[st].help)}">${legendMark(st)} ${esc(STATUS[st].text)} (${this.count(st)})</li>`).join("")}${this.count("not_checked") ? `<li data-status="not_checked">not checked (${this.count("not_checked")}, not drawn)</li>` : ""}</ul>`;
    const options = [["", "All deviations"], ...DEVIATIONS.map((st) => [st, STATUS[st].text]), ["installed", "installed"], ["not_checked", "not checked"], ["all", "Everything"]];
    const dl = `<div class="downloads" data-testid="design-downloads">${d.bcf_url ? '<button type="button" data-design-dl="bcf" data-testid="design-bcf">Deviations (BCF 3.0)</button>' : '<span class="muted" data-testid="design-no-bcf">No BCF: the alignment was not trusted, so no deviation was reported.</span>'}
      <button type="button" data-design-dl="csv" data-testid="design-csv">Design check (CSV)</button></div><p id="design-dl-msg" role="status" aria-live="polite"></p>`;
    this.host.innerHTML = this.frame(`${this.notes()}${facts}${legend}
      <div class="row"><label for="design-filter">Show</label><select id="design-filter" data-testid="design-filter">${options.map(([v, t]) => `<option value="${v}" ${v === this.filter ? "selected" : ""}>${esc(t)}</option>`).join("")}</select><span id="design-count" class="muted" role="status" aria-live="polite"></span></div>
      <ul class="deviations" id="design-list" data-testid="design-list" aria-label="Design check findings; Enter or Space selects one on the plan"></ul>
      <div id="design-detail" data-testid="design-detail" aria-live="polite"></div>${dl}`, true);
    this.host.querySelector("#design-toggle").addEventListener("click", () => this.toggle());
    this.host.querySelector("#design-filter").addEventListener("change", (ev) => { this.filter = ev.target.value; this.list(); });
    const list = this.host.querySelector("#design-list");
    list.addEventListener("click", (ev) => { const b = ev.target.closest("[data-key]"); if (b) this.select(b.dataset.key, true); });
    this.host.querySelector(".downloads").addEventListener("click", (ev) => { const b = ev.target.closest("[data-design-dl]"); if (b) this.download(b); });
    this.list();
  }

  shown() {
    const f = this.filter;
    return this.items.filter((r) => f === "all" || (f === "" ? DEVIATIONS.includes(r.status) : r.status === f));
  }

  list() {
    const rows = this.shown(), list = this.host.querySelector("#design-list");
    list.innerHTML = rows.map((r) => `<li><button type="button" class="dev" data-key="${r.key}" data-status="${esc(r.status)}" aria-pressed="${r.key === this.selected}"${r.global_id ? ` data-gid="${esc(r.global_id)}"` : ""}>${STATUS[r.status] ? legendMark(r.status) : ""} <span class="dev-status">${esc(STATUS[r.status]?.text || r.status.replace("_", " "))}</span> ${esc(describe(r))}</button></li>`).join("")
      || '<li class="muted">None.</li>';
    this.host.querySelector("#design-count").textContent = `${rows.length} listed`;
  }

  toggle(on = !this.on) {
    this.on = on;
    const b = this.host.querySelector("#design-toggle");
    b.setAttribute("aria-pressed", String(on));
    this.host.querySelector("#design-state").textContent = on ? "shown on the plan" : "hidden";
    this.o.redraw();
  }

  // A finding selected (from the list or the plan): highlighted there, the layer shown, its storey
  // shown, its matched asset selected (table row and marker); the detail names it and links the asset.
  select(key, fromList) {
    const r = this.items.find((x) => x.key === key); if (!r) return;
    this.selected = key;
    this.host.querySelectorAll("#design-list [data-key]").forEach((b) => b.setAttribute("aria-pressed", String(b.dataset.key === key)));
    const asset = r.asset_id != null && this.assets.has(r.asset_id) ? r.asset_id : null;
    const detail = this.host.querySelector("#design-detail");
    detail.innerHTML = `<p data-selected="${esc(key)}"><strong>${esc(STATUS[r.status]?.text || r.status)}</strong>: ${esc(describe(r))}${r.global_id ? ` · GlobalId <code>${esc(r.global_id)}</code>` : ""}${r.ifc_class ? ` · ${esc(r.ifc_class)}` : ""}${asset != null ? ` · <a href="#/scans/${esc(this.o.scanId)}/assets/${asset}" data-testid="design-open-asset">Open asset ${asset}</a>` : ""}</p>`;
    if (!this.on && this.trusted()) this.toggle(true);
    if (r.storey && r.storey !== this.o.storey()) this.o.setStorey(r.storey);
    this.o.onSelectAsset(asset); // null: none selected (the finding has no asset)
    if (!fromList) this.host.querySelector(`#design-list [data-key="${key}"]`)?.scrollIntoView({ block: "nearest" });
  }

  async download(b) {
    const msg = this.host.querySelector("#design-dl-msg"), url = b.dataset.designDl === "bcf" ? this.doc.bcf_url : this.doc.csv_url;
    msg.textContent = `Preparing ${b.textContent}…`;
    try {
      const u = new URL(url, location.href), r = await this.o.api(u.pathname + u.search, { raw: true });
      const cd = r.headers.get("Content-Disposition") || "";
      const name = (cd.match(/filename="([^"]+)"/) || [])[1] || `design-check.${b.dataset.designDl}`;
      const a = document.createElement("a"); a.href = URL.createObjectURL(await r.blob()); a.download = name; document.body.append(a); a.click(); a.remove();
      msg.textContent = `Downloaded ${name}`;
    } catch (e) { msg.innerHTML = `<span class="error">${esc(b.textContent)}: ${esc(e.message)}</span>`; }
  }

  // the plan positions the layer draws on a storey (the plan's extent takes them in)
  points(storey) {
    if (!this.on || !this.doc || !this.trusted()) return [];
    return this.drawable(storey).map((r) => [r.x, r.y]);
  }

  drawable(storey) {
    return this.items.filter((r) => r.status !== "not_checked" && STATUS[r.status] && (!storey || !r.storey || r.storey === storey));
  }

  // The layer's SVG (plan y is drawn negated, as the plan's): under the asset markers.
  svg(storey, r, k) {
    if (!this.on || !this.doc || !this.trusted()) return "";
    const rows = this.drawable(storey), sw = .05 * k;
    let s = `<g class="design-layer" data-testid="design-svg">`;
    s += rows.filter((e) => (e.status === "displaced" || e.status === "other_type") && this.assets.has(e.asset_id)).map((e) => {
      const a = this.assets.get(e.asset_id);
      return `<line class="design-link" data-status="${e.status}" data-key="${e.key}" x1="${e.x}" y1="${-e.y}" x2="${a.plan[0]}" y2="${-a.plan[1]}" stroke="${STATUS[e.status].color}" style="stroke-width:${sw}"${e.status === "other_type" ? ` stroke-dasharray="${.12 * k} ${.08 * k}"` : ""}/>`;
    }).join("");
    s += rows.map((e) => `<g class="design-el${e.key === this.selected ? " selected" : ""}" data-key="${e.key}" data-status="${esc(e.status)}"${e.global_id ? ` data-gid="${esc(e.global_id)}"` : ""}>${mark(e.status, e.x, -e.y, r * 1.25, `style="stroke-width:${(e.key === this.selected ? 2.5 : 1) * sw}"`)}<title>${esc(STATUS[e.status].text)}: ${esc(describe(e))}</title></g>`).join("");
    const sel = rows.find((e) => e.key === this.selected);
    if (sel) s += `<circle class="design-halo" cx="${sel.x}" cy="${-sel.y}" r="${r * 3}" style="stroke-width:${sw * 1.5}" stroke-dasharray="${.1 * k} ${.08 * k}"/>`;
    return `${s}</g>`;
  }

  // a click on the plan: a design mark selects its finding (true when it was one)
  click(target) {
    const g = target.closest(".design-el[data-key]");
    if (!g) return false;
    this.select(g.dataset.key, false);
    return true;
  }

  // the plan's text alternative: what the layer shows
  summary(storey) {
    if (!this.on || !this.doc || !this.trusted()) return "";
    const rows = this.drawable(storey), n = (st) => rows.filter((e) => e.status === st).length;
    return `; design layer: ${Object.keys(STATUS).filter((st) => n(st)).map((st) => `${n(st)} ${STATUS[st].text}`).join(", ")}`;
  }
}
