// Inspectors' corrections in the web inventory (docs/web.md, docs/corrections.md): on an asset's
// page relabel it, delete or restore it, set its attributes (tag, condition, note), see its edits;
// draw a box on one of its views to split it or to add an asset the codebook missed; on the scan's
// page pick two or more assets (Ctrl- or Shift-click on the plan or in the table, or by id) and
// merge them, read the scan's edit log and the edits a re-run could not take (conflicts); Undo the
// last edit anywhere. Every change of an asset sends its ETag as If-Match: a 412 (someone changed
// it since) reloads the page and says so. Every POST carries an Idempotency-Key.

const esc = (s) => String(s ?? "").replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#x27;" })[c]);
// the asset a 410 answer says an asset went into (the problem's merged_into member), or null
export const mergedInto = (e) => (e.status === 410 && Number.isInteger(e.problem?.merged_into) ? e.problem.merged_into : null);
const newKey = () => (crypto.randomUUID ? crypto.randomUUID() : `${Date.now()}-${Math.random()}`);
export const ATTRIBUTES = [ // the attributes the asset page edits (any other an API client set is shown and kept)
  { name: "tag", title: "Tag", kind: "text", help: "the label on the asset, e.g. FE-12" },
  { name: "condition", title: "Condition", kind: "select", choices: ["good", "fair", "poor", "damaged", "out of service"] },
  { name: "note", title: "Note", kind: "textarea" },
];
const KIND_TEXT = { relabel: "relabelled", delete: "deleted", restore: "restored", box: "box changed", attributes: "attributes set", merge: "merged", split: "split", add: "added", revert: "undone" };

// An API with the corrections answers these fields (an older server does not: nothing is offered).
export const offersCorrections = (scanOrAsset) => !!scanOrAsset && ("edit_conflicts" in scanOrAsset || "edited" in scanOrAsset);

// What the next page render says (a change made, or a stale ETag reloaded), once.
let notice = null;
const say = (host, n) => {
  const el = host.querySelector(".corr-msg"); if (!el || !n) return;
  el.className = `corr-msg ${n.error ? "error" : "okay"}`;
  el.innerHTML = `${esc(n.text)}${n.link ? ` <a href="${esc(n.link.href)}">${esc(n.link.text)}</a>` : ""}`;
};
const takeNotice = (host) => { const n = notice; notice = null; say(host, n); };

const STALE = "This asset was changed (by someone else, or in another tab) after this page read it: the page now shows it as it is, and your change was not made. Make it again if it still applies.";

// A failed edit: a 412 reloads and says so; a merged-away asset leads to the one it went into.
function failed(e, host, reload, scanId) {
  if (e.status === 401) return;
  if (e.status === 412) { notice = { text: STALE, error: true }; reload(); return; }
  const into = mergedInto(e);
  if (into) { notice = { text: `That asset was merged into asset ${into} meanwhile: this is it now.`, error: true }; location.hash = `#/scans/${scanId}/assets/${into}`; return; }
  say(host, { text: `The server refused the change: ${e.message}`, error: true });
}

const who = (e) => e.author?.key_name || e.author?.key_id || e.author?.org || "unknown key";

function stateText(s) { return s ? `${s.label}${s.deleted ? " (deleted)" : ""}` : "—"; }

// One edit of the log in words: what it did, to which assets.
export function editText(e) {
  const b = e.before || [], a = e.after || [], p = e.payload || {};
  switch (e.kind) {
    case "relabel": return `asset ${e.asset_ids[0]} relabelled ${b[0]?.label ?? "?"} → ${a[0]?.label ?? p.label}`;
    case "delete": return `asset ${e.asset_ids[0]} deleted`;
    case "restore": return `asset ${e.asset_ids[0]} restored`;
    case "box": return `asset ${e.asset_ids[0]}'s 3D box changed`;
    case "attributes": return `asset ${e.asset_ids[0]}: ${Object.entries(p.attributes || {}).map(([k, v]) => `${k} ${v === null ? "removed" : `“${v}”`}`).join(", ")}`;
    case "merge": return `assets ${e.asset_ids.join(", ")} merged into asset ${Math.min(...e.asset_ids)}`;
    case "split": return `asset ${e.asset_ids[0]} split on view ${p.view}: the part in the box is asset ${a[a.length - 1]?.id ?? "?"}`;
    case "add": return `asset ${a[0]?.id ?? e.asset_ids[0]} added (${p.label}) from view ${p.view}`;
    case "revert": return `edit ${e.reverts || p.edit} undone`;
    default: return `${e.kind} of ${e.asset_ids.join(", ")} (${stateText(b[0])} → ${stateText(a[0])})`;
  }
}

function editRows(items, scanId, withRevert) {
  if (!items.length) return '<p class="muted">No edits yet.</p>';
  return `<ol class="edits" reversed>${items.map((e) => `<li data-edit="${esc(e.id)}" data-kind="${esc(e.kind)}"${e.reverted_by ? ' data-reverted="1"' : ""}>
    <span class="edit-kind">${esc(KIND_TEXT[e.kind] || e.kind)}</span> ${esc(editText(e))}
    <span class="muted">· ${esc(who(e))} · <time datetime="${esc(e.created_at)}">${esc(new Date(e.created_at).toLocaleString())}</time>${e.comment ? ` · “${esc(e.comment)}”` : ""}${e.reverted_by ? ` · undone by ${esc(e.reverted_by)}` : ""}</span>
    ${e.asset_ids.length ? ` <a href="#/scans/${esc(scanId)}/assets/${Math.min(...e.asset_ids)}">asset ${Math.min(...e.asset_ids)}</a>` : ""}
    ${withRevert && !e.reverted_by && e.kind !== "revert" ? ` <button type="button" data-revert="${esc(e.id)}" aria-label="Undo edit ${esc(e.id)}: ${esc(editText(e))}">Undo this</button>` : ""}</li>`).join("")}</ol>`;
}

// The newest edit of the scan that is not undone and not an undo itself: what Undo takes back.
async function lastUndoable(api, scanId) {
  const page = await api(`/v1/scans/${scanId}/edits?limit=50`, { cache: "no-store" });
  return page.items.find((e) => e.kind !== "revert" && !e.reverted_by) || null;
}

async function revert(api, scanId, editId) {
  return api(`/v1/scans/${scanId}/edits/${encodeURIComponent(editId)}/revert`, { method: "POST", json: {}, headers: { "Idempotency-Key": newKey() } });
}

// An Undo button and what it would undo (filled in from the log).
async function undoBar(api, scanId, host, reload) {
  const bar = host.querySelector(".undo-bar"); if (!bar) return;
  const last = await lastUndoable(api, scanId).catch(() => null);
  bar.innerHTML = last ? `<button type="button" data-testid="undo" data-edit="${esc(last.id)}">Undo last edit</button> <span class="muted" data-testid="undo-what">${esc(editText(last))}</span>`
    : '<span class="muted" data-testid="undo-what">Nothing to undo.</span>';
  bar.querySelector("[data-testid=undo]")?.addEventListener("click", async () => {
    try { await revert(api, scanId, last.id); notice = { text: `Undone: ${editText(last)}.` }; reload(); }
    catch (e) { failed(e, host, reload, scanId); }
  });
}

// -- an asset's page ----------------------------------------------------------------------------------------------

function attributeField(f, value) {
  const id = `attr-${f.name}`, v = value ?? "";
  if (f.kind === "select") return `<div><label for="${id}">${esc(f.title)}</label><select id="${id}" data-attr="${f.name}"><option value="">—</option>${[...new Set([...f.choices, ...(v && !f.choices.includes(v) ? [v] : [])])].map((c) => `<option ${c === v ? "selected" : ""}>${esc(c)}</option>`).join("")}</select></div>`;
  if (f.kind === "textarea") return `<div><label for="${id}">${esc(f.title)}</label><textarea id="${id}" data-attr="${f.name}" rows="2" cols="40" maxlength="2000">${esc(v)}</textarea></div>`;
  return `<div><label for="${id}">${esc(f.title)}</label><input id="${id}" data-attr="${f.name}" value="${esc(v)}" maxlength="200"${f.help ? ` placeholder="${esc(f.help)}"` : ""}></div>`;
}

const AXES = ["x", "y", "z"];
// the asset's 3D box (world frame, metres) as two rows of numbers, to move or resize it
function boxFields(a) {
  const row = (end, values) => AXES.map((ax, i) => `<div><label for="box-${end}-${ax}">${end} ${ax} (m)</label><input id="box-${end}-${ax}" data-box="${end}" data-axis="${i}" type="number" step="0.01" required value="${Number(values[i]).toFixed(3)}"></div>`).join("");
  return `<form id="corr-box" data-testid="box-form"><fieldset><legend>3D box (metres, the scan's frame): move or resize it</legend><div class="filters">${row("min", a.box.min)}</div><div class="filters">${row("max", a.box.max)}</div>
    <div><button type="submit" data-testid="save-box">Save box</button></div></fieldset></form>`;
}

function readBox(host) {
  const box = { bbox_min: [0, 0, 0], bbox_max: [0, 0, 0] };
  host.querySelectorAll("[data-box]").forEach((el) => { box[`bbox_${el.dataset.box}`][+el.dataset.axis] = Number(el.value); });
  const bad = AXES.filter((_, i) => !(Number.isFinite(box.bbox_min[i]) && Number.isFinite(box.bbox_max[i]) && box.bbox_min[i] <= box.bbox_max[i]));
  return bad.length ? { error: `The box's min ${bad.join(", ")} must be numbers no larger than its max.` } : { box };
}

function assetForm(a, classes) {
  const labels = [...new Set([...classes, a.label])];
  const others = Object.entries(a.attributes || {}).filter(([k]) => !ATTRIBUTES.some((f) => f.name === k));
  return `<h2 id="corr-h">Corrections</h2>
    <p class="corr-msg" role="status" aria-live="polite" data-testid="edit-msg"></p>
    ${a.deleted ? '<p class="error" data-testid="asset-deleted">Deleted by an inspector: it is left out of the inventory, its counts, checks and exports. Restore it to bring it back.</p>' : ""}
    ${a.origin ? `<p class="muted" data-testid="asset-origin">Made by an inspector's edit (${esc(a.origin === "added" ? "added from a box drawn on a view" : "split from another asset")}).</p>` : ""}
    <div class="filters">
      <form id="corr-label" class="row"><div><label for="corr-class">Class</label><select id="corr-class" data-testid="relabel-select">${labels.map((l) => `<option ${l === a.label ? "selected" : ""}>${esc(l)}</option>`).join("")}</select></div>
        <button type="submit" data-testid="relabel">Relabel</button></form>
      <div>${a.deleted ? '<button type="button" data-testid="restore-asset" data-deleted="false">Restore asset</button>' : '<button type="button" data-testid="delete-asset" data-deleted="true">Delete asset</button>'}</div>
    </div>
    <form id="corr-attrs" data-testid="attributes-form"><fieldset><legend>Attributes</legend><div class="filters">${ATTRIBUTES.map((f) => attributeField(f, a.attributes?.[f.name])).join("")}
      <div><button type="submit" data-testid="save-attributes">Save attributes</button></div></div>
      ${others.length ? `<p class="muted">Also: ${others.map(([k, v]) => `${esc(k)}: ${esc(v)}`).join("; ")}</p>` : ""}</fieldset></form>
    ${a.box && !a.deleted ? boxFields(a) : ""}
    <div class="undo-bar row"></div>
    <h3>This asset's edits</h3><div data-testid="asset-history" class="corr-history"><p class="muted">Reading the edit log…</p></div>`;
}

// The asset page's corrections. ``host``: its section; ``figures``: the sighting figures (data-view,
// data-bbox) that get a "Draw a box" button; ``reload()`` renders the page again.
export async function assetCorrections(host, { api, scanId, oid, classes, reload, figures }) {
  let got;
  try { got = await readAsset(api, scanId, oid); } catch (e) { if (e.status !== 401) host.innerHTML = `<p class="error">The asset could not be read for editing: ${esc(e.message)}</p>`; host.hidden = false; return; }
  const { asset: a, etag } = got;
  host.innerHTML = assetForm(a, classes); host.hidden = false;
  takeNotice(host);
  const patch = async (body, done) => {
    try {
      await api(`/v1/scans/${scanId}/assets/${oid}`, { method: "PATCH", json: body, headers: etag ? { "If-Match": etag } : {}, raw: true });
      notice = { text: done }; reload();
    } catch (e) { failed(e, host, reload, scanId); }
  };
  host.querySelector("#corr-label").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const label = host.querySelector("#corr-class").value;
    if (label === a.label) { say(host, { text: `It is a ${label} already: choose another class.`, error: true }); return; }
    patch({ label }, `Asset ${oid} relabelled ${a.label} → ${label}.`);
  });
  host.querySelector("[data-deleted]").addEventListener("click", (ev) => {
    const del = ev.currentTarget.dataset.deleted === "true";
    patch({ deleted: del }, del ? `Asset ${oid} deleted: it is left out of the inventory until restored.` : `Asset ${oid} restored.`);
  });
  host.querySelector("#corr-attrs").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const changed = {};
    host.querySelectorAll("[data-attr]").forEach((el) => {
      const v = el.value.trim(), was = a.attributes?.[el.dataset.attr];
      if (v === "" && was != null) changed[el.dataset.attr] = null; // emptied: removed
      else if (v !== "" && String(was ?? "") !== v) changed[el.dataset.attr] = v;
    });
    if (!Object.keys(changed).length) { say(host, { text: "No attribute changed.", error: true }); return; }
    patch({ attributes: changed }, `Asset ${oid}'s attributes saved (${Object.keys(changed).join(", ")}).`);
  });
  host.querySelector("#corr-box")?.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const { box, error } = readBox(host);
    if (error) { say(host, { text: error, error: true }); return; }
    const same = AXES.every((_, i) => Math.abs(box.bbox_min[i] - a.box.min[i]) < 5e-4 && Math.abs(box.bbox_max[i] - a.box.max[i]) < 5e-4);
    if (same) { say(host, { text: "The box is unchanged.", error: true }); return; }
    patch({ box }, `Asset ${oid}'s box saved (${box.bbox_min.map((v, i) => (box.bbox_max[i] - v).toFixed(2)).join(" × ")} m).`);
  });
  undoBar(api, scanId, host, reload);
  api(`/v1/scans/${scanId}/edits?asset=${oid}&limit=100`, { cache: "no-store" }).then((page) => {
    const h = host.querySelector("[data-testid=asset-history]");
    h.innerHTML = editRows(page.items, scanId, true);
    h.addEventListener("click", async (ev) => {
      const b = ev.target.closest("[data-revert]"); if (!b) return;
      try { await revert(api, scanId, b.dataset.revert); notice = { text: `Undone: ${b.getAttribute("aria-label").replace(/^Undo edit \S+ /, "")}` }; reload(); }
      catch (e) { failed(e, host, reload, scanId); }
    });
  }).catch((e) => { if (e.status !== 401) host.querySelector("[data-testid=asset-history]").innerHTML = `<p class="error">The edit log could not be read: ${esc(e.message)}</p>`; });
  if (!a.deleted) figures.forEach((f) => {
    const b = Object.assign(document.createElement("button"), { type: "button", textContent: "Draw a box…" });
    b.dataset.testid = "draw-box"; b.dataset.view = f.dataset.view;
    b.setAttribute("aria-label", `Draw a box on view ${f.dataset.view}: split asset ${oid} or add an asset`);
    b.addEventListener("click", () => openBoxTool({ api, scanId, oid, label: a.label, classes, view: f.dataset.view, bbox: JSON.parse(f.dataset.bbox || "null"), host, reload }));
    f.append(b);
  });
}

async function readAsset(api, scanId, oid) {
  const r = await api(`/v1/scans/${scanId}/assets/${oid}`, { raw: true, cache: "no-store" });
  return { asset: await r.json(), etag: r.headers.get("ETag") };
}

// -- a box drawn on a view: split the asset there, or add an asset ------------------------------------------------

function boxDialog(view, oid, label, classes) {
  let dlg = document.getElementById("box-dialog");
  if (!dlg) { dlg = Object.assign(document.createElement("dialog"), { id: "box-dialog" }); dlg.dataset.testid = "box-dialog"; dlg.setAttribute("aria-labelledby", "bt-title"); document.body.append(dlg); }
  dlg.innerHTML = `<h2 id="bt-title">Draw a box on view ${esc(view)}</h2>
    <p class="muted" id="bt-help">Drag on the image, or type the box in the view's pixels. On the image, arrow keys move the box (Shift: 10 px) and Alt+arrow keys resize it. Asset ${oid}'s box is yellow, yours cyan.</p>
    <div class="bt-wrap"><canvas id="bt-canvas" tabindex="0" role="img" aria-label="View ${esc(view)} with asset ${oid}'s box; the box you draw" aria-describedby="bt-help"></canvas></div>
    <fieldset class="row"><legend>Box (pixels)</legend>${["x", "y", "w", "h"].map((k) => `<label for="bt-${k}">${k}</label><input id="bt-${k}" type="number" min="0" step="1" size="6" data-testid="box-${k}">`).join("")}</fieldset>
    <div class="row"><button type="button" id="bt-split" data-testid="split-asset" disabled>Split asset ${oid}: the part in the box becomes a new asset</button></div>
    <div class="row"><label for="bt-class">New asset's class</label><select id="bt-class" data-testid="add-class">${classes.map((c) => `<option ${c === label ? "selected" : ""}>${esc(c)}</option>`).join("")}</select>
      <button type="button" id="bt-add" data-testid="add-asset" disabled>Add a new asset in the box</button></div>
    <p id="bt-msg" role="alert"></p><div class="row"><button type="button" id="bt-close">Close</button></div>`;
  return dlg;
}

function openBoxTool({ api, scanId, oid, label, classes, view, bbox, host, reload }) {
  const dlg = boxDialog(view, oid, label, classes);
  if (!dlg.open) dlg.showModal();
  const canvas = dlg.querySelector("#bt-canvas"), g = canvas.getContext("2d"), img = new Image();
  const inputs = Object.fromEntries(["x", "y", "w", "h"].map((k) => [k, dlg.querySelector(`#bt-${k}`)]));
  let box = [0, 0, 0, 0];
  const valid = () => box[2] >= 1 && box[3] >= 1;
  const paint = () => {
    if (!img.naturalWidth) return;
    g.drawImage(img, 0, 0);
    const lw = Math.max(2, img.naturalWidth / 200);
    g.lineWidth = lw;
    if (bbox) { g.strokeStyle = "#ffeb3b"; g.strokeRect(...bbox); }
    if (valid()) { g.strokeStyle = "#00e5ff"; g.setLineDash([lw * 3, lw * 2]); g.strokeRect(...box); g.setLineDash([]); }
    canvas.dataset.box = JSON.stringify(box.map(Math.round));
  };
  const set = (b, fromInputs = false) => {
    const W = img.naturalWidth || Infinity, H = img.naturalHeight || Infinity;
    let [x, y, w, h] = b.map((v) => Math.max(0, Math.round(+v || 0)));
    x = Math.min(x, W - 1); y = Math.min(y, H - 1); w = Math.min(w, W - x); h = Math.min(h, H - y);
    box = [x, y, w, h];
    if (!fromInputs) ["x", "y", "w", "h"].forEach((k, i) => { inputs[k].value = box[i]; });
    dlg.querySelector("#bt-split").disabled = dlg.querySelector("#bt-add").disabled = !valid();
    paint();
  };
  Object.values(inputs).forEach((el) => el.addEventListener("input", () => set(["x", "y", "w", "h"].map((k) => inputs[k].value), true)));
  const at = (ev) => { const r = canvas.getBoundingClientRect(); return [(ev.clientX - r.left) * canvas.width / r.width, (ev.clientY - r.top) * canvas.height / r.height]; };
  let start = null;
  canvas.addEventListener("pointerdown", (ev) => { start = at(ev); canvas.setPointerCapture?.(ev.pointerId); });
  canvas.addEventListener("pointermove", (ev) => { if (!start) return; const p = at(ev); set([Math.min(start[0], p[0]), Math.min(start[1], p[1]), Math.abs(p[0] - start[0]), Math.abs(p[1] - start[1])]); });
  canvas.addEventListener("pointerup", () => { start = null; });
  canvas.addEventListener("keydown", (ev) => {
    const d = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] }[ev.key]; if (!d) return;
    ev.preventDefault();
    const s = ev.shiftKey ? 10 : 1, [x, y, w, h] = valid() ? box : [0, 0, 20, 20];
    set(ev.altKey ? [x, y, w + d[0] * s, h + d[1] * s] : [x + d[0] * s, y + d[1] * s, w, h]);
  });
  const msg = dlg.querySelector("#bt-msg");
  const post = async (path, body, after) => {
    msg.textContent = "Working…"; msg.className = "muted";
    try {
      const made = await api(path, { method: "POST", json: body, headers: { "Idempotency-Key": newKey() } });
      dlg.close(); after(made);
    } catch (e) {
      if (e.status === 412 || e.status === 410) { dlg.close(); failed(e, host, reload, scanId); return; }
      msg.className = "error"; msg.textContent = e.status === 401 ? "" : `The server refused it: ${e.message}`;
    }
  };
  dlg.querySelector("#bt-split").addEventListener("click", () => post(`/v1/scans/${scanId}/assets/${oid}/split`, { view, box },
    (made) => { notice = { text: `Asset ${oid} split: the part in the box is asset ${made.id} (${made.label}).`, link: { href: `#/scans/${scanId}/assets/${made.id}`, text: `Open asset ${made.id}` } }; reload(); }));
  dlg.querySelector("#bt-add").addEventListener("click", () => post(`/v1/scans/${scanId}/assets`, { label: dlg.querySelector("#bt-class").value, view, box },
    (made) => { notice = { text: `Asset ${made.id} (${made.label}) added from the box on view ${view}.` }; location.hash = `#/scans/${scanId}/assets/${made.id}`; }));
  dlg.querySelector("#bt-close").addEventListener("click", () => dlg.close());
  api(`/v1/scans/${scanId}/views/${encodeURIComponent(view)}/image`, { raw: true }).then((r) => r.blob()).then((b) => {
    img.onload = () => { canvas.width = img.naturalWidth; canvas.height = img.naturalHeight; canvas.dataset.ready = "1"; set(box); };
    img.src = URL.createObjectURL(b);
  }).catch((e) => { msg.className = "error"; msg.textContent = `The view's image could not be read (${e.message}): type the box in its pixels.`; });
}

// The scan's checks ran before an edit of its inventory: said, with a button that runs the register and
// the checks again (they read the corrected inventory). ``rerun(body, what)`` starts the job.
export function checksEdited(c, host, rerun) {
  if (!c.edited_since || !host) return;
  host.insertAdjacentHTML("afterbegin", `<div class="error" data-testid="checks-edited" role="status"><p>The inventory was edited after these checks ran${c.corrected_assets ? ` (${c.corrected_assets} asset${c.corrected_assets === 1 ? "" : "s"} corrected)` : ""}: they judge the assets as they were. <button type="button" data-testid="rerun-checks">Run the register and the checks again</button></p></div>`);
  const b = host.querySelector("[data-testid=rerun-checks]");
  b.addEventListener("click", async () => {
    b.disabled = true;
    try { await rerun({ from_stage: "register", to_stage: "checks" }, "the register and the checks on the corrected inventory"); b.replaceWith(Object.assign(document.createElement("span"), { textContent: "Started: see Latest job." })); }
    catch (e) { b.disabled = false; if (e.status !== 401) b.insertAdjacentText("afterend", ` The server refused the job: ${e.message}`); }
  });
}

// -- the scan's page: merge, the edit log, conflicts ------------------------------------------------------------

// ``mergeHost``, ``editsHost``: the two cards; ``selected()``: the asset selected on the page;
// ``assets``: the overview's; ``redraw()``: the plan again; ``reload()``: the page again.
// Returns the page's hooks: pick(ev, id) (a Ctrl/Shift click: true when it picked), decorate(svg).
export function scanCorrections({ api, scanId, ov, mergeHost, editsHost, selected, redraw, reload }) {
  const byId = new Map(ov.assets.map((a) => [a.id, a])), picked = [];
  mergeHost.innerHTML = `<h2 id="merge-h">Merge assets</h2>
    <p class="muted hint">Pick two or more assets that are one thing (Ctrl- or Shift-click them on the plan or in the table, press Space on a row, add the selected one, or type their ids): they become one asset, the smallest id kept.</p>
    <ul class="picked" data-testid="merge-picked" aria-label="Assets picked to merge"></ul>
    <div class="row"><button type="button" data-testid="merge-add-selected">Add the selected asset</button>
      <label for="merge-ids">Asset ids</label><input id="merge-ids" data-testid="merge-ids" size="10" placeholder="e.g. 3, 7"><button type="button" data-testid="merge-add-ids">Add</button></div>
    <div class="row"><button type="button" class="primary" data-testid="merge" disabled>Merge</button><button type="button" data-testid="merge-clear">Clear</button></div>
    <p class="corr-msg" role="status" aria-live="polite"></p>`;
  mergeHost.hidden = false;
  const show = () => {
    mergeHost.querySelector(".picked").innerHTML = picked.map((id) => `<li data-id="${id}">#${id} ${esc(byId.get(id)?.label || "")} <button type="button" data-unpick="${id}" aria-label="Take asset ${id} out of the merge">×</button></li>`).join("") || '<li class="muted">None picked.</li>';
    const b = mergeHost.querySelector("[data-testid=merge]");
    b.disabled = picked.length < 2; b.textContent = picked.length >= 2 ? `Merge ${picked.length} assets into asset ${Math.min(...picked)}` : "Merge";
    document.querySelectorAll("tr[data-testid=asset-row]").forEach((tr) => { tr.classList.toggle("picked", picked.includes(+tr.dataset.id)); });
    redraw();
  };
  const toggle = (id) => { const i = picked.indexOf(id); if (i >= 0) picked.splice(i, 1); else if (byId.has(id)) picked.push(id); show(); };
  mergeHost.addEventListener("click", async (ev) => {
    const t = ev.target.closest("button"); if (!t) return;
    if (t.dataset.unpick) toggle(+t.dataset.unpick);
    else if (t.dataset.testid === "merge-add-selected") { const id = selected(); if (id != null && !picked.includes(id)) toggle(id); else if (id == null) say(mergeHost, { text: "Select an asset first (in the table or on the plan).", error: true }); }
    else if (t.dataset.testid === "merge-add-ids") {
      const ids = mergeHost.querySelector("#merge-ids").value.split(/[\s,;]+/).filter(Boolean).map(Number);
      const unknown = ids.filter((id) => !byId.has(id));
      ids.filter((id) => byId.has(id) && !picked.includes(id)).forEach((id) => picked.push(id));
      mergeHost.querySelector("#merge-ids").value = ""; show();
      if (unknown.length) say(mergeHost, { text: `No asset ${unknown.join(", ")} in this inventory.`, error: true });
    } else if (t.dataset.testid === "merge-clear") { picked.length = 0; show(); }
    else if (t.dataset.testid === "merge" && picked.length >= 2) {
      const ids = [...picked].sort((p, q) => p - q);
      try {
        await api(`/v1/scans/${scanId}/assets/merge`, { method: "POST", json: { asset_ids: ids }, headers: { "Idempotency-Key": newKey() } });
        notice = { text: `Assets ${ids.join(", ")} merged into asset ${ids[0]}.`, link: { href: `#/scans/${scanId}/assets/${ids[0]}`, text: `Open asset ${ids[0]}` } }; reload();
      } catch (e) { if (e.status !== 401) say(mergeHost, { text: `The server refused the merge: ${e.message}`, error: true }); }
    }
  });
  show();
  editLog(api, scanId, ov, editsHost, reload);
  return {
    pick(ev, id) { if (!(ev.ctrlKey || ev.metaKey || ev.shiftKey)) return false; toggle(id); return true; },
    toggle,
    decorate(svg) {
      const g = svg.firstElementChild; if (!g) return;
      picked.forEach((id) => {
        const m = svg.querySelector(`.marker[data-id="${id}"]`); if (!m) return;
        const r = m.getBBox(), ring = document.createElementNS("http://www.w3.org/2000/svg", "circle");
        ring.setAttribute("class", "pick-ring"); ring.setAttribute("cx", m.dataset.x); ring.setAttribute("cy", String(-m.dataset.y));
        ring.setAttribute("r", String(Math.max(r.width, r.height) * 0.95)); ring.setAttribute("style", `stroke-width:${Math.max(r.width, r.height) * 0.18}`);
        ring.dataset.id = String(id);
        g.append(ring);
      });
    },
  };
}

async function editLog(api, scanId, ov, host, reload) {
  host.innerHTML = `<h2 id="edits-h">Edits</h2><p class="corr-msg" role="status" aria-live="polite" data-testid="edit-msg"></p>
    <div class="undo-bar row"></div>
    ${ov.deleted ? `<p class="muted" data-testid="deleted-count">${ov.deleted} deleted asset${ov.deleted === 1 ? " is" : "s are"} left out of this inventory (the log links to each: its page restores it).</p>` : ""}
    <div id="edit-conflicts"></div><div data-testid="edit-log"><p class="muted">Reading the edit log…</p></div>`;
  host.hidden = false;
  takeNotice(host);
  undoBar(api, scanId, host, reload);
  const log = host.querySelector("[data-testid=edit-log]");
  let cursor = null;
  const more = async () => {
    const page = await api(`/v1/scans/${scanId}/edits?limit=20${cursor ? `&cursor=${encodeURIComponent(cursor)}` : ""}`, { cache: "no-store" });
    const first = !cursor; cursor = page.next_cursor;
    const rows = editRows(page.items, scanId, true);
    if (first) log.innerHTML = `<p class="muted">${page.total} edit${page.total === 1 ? "" : "s"}, newest first.</p>${rows}`;
    else log.querySelector("ol").insertAdjacentHTML("beforeend", rows.replace(/^<ol[^>]*>|<\/ol>$/g, ""));
    log.querySelector("[data-testid=edits-more]")?.remove();
    if (cursor) log.insertAdjacentHTML("beforeend", '<button type="button" data-testid="edits-more">More edits</button>');
    if (first && page.conflicts) conflicts(api, scanId, host.querySelector("#edit-conflicts"));
  };
  log.addEventListener("click", async (ev) => {
    const b = ev.target.closest("button"); if (!b) return;
    if (b.dataset.testid === "edits-more") more().catch(() => {});
    if (b.dataset.revert) {
      try { await revert(api, scanId, b.dataset.revert); notice = { text: `Undone: ${b.getAttribute("aria-label").replace(/^Undo edit \S+ /, "")}` }; reload(); }
      catch (e) { if (e.status !== 401) say(host, { text: `The server refused the undo: ${e.message}`, error: true }); }
    }
  });
  more().catch((e) => { if (e.status !== 401) log.innerHTML = `<p class="error">The edit log could not be read: ${esc(e.message)}</p>`; });
}

// The edits the current inventory could not take (a re-run's new assets did not match what they named).
async function conflicts(api, scanId, host) {
  const c = await api(`/v1/scans/${scanId}/edits/conflicts`, { cache: "no-store" });
  if (!c.items.length) return;
  document.querySelector("main h1")?.insertAdjacentHTML("afterend", `<p class="error" role="alert" data-testid="conflict-banner">${c.items.length} edit${c.items.length === 1 ? "" : "s"} did not apply to this inventory: <button type="button" data-testid="conflict-link">see which, and why</button></p>`);
  document.querySelector("[data-testid=conflict-link]")?.addEventListener("click", () => { const h = host.querySelector("h3"); h.tabIndex = -1; h.scrollIntoView({ block: "start" }); h.focus(); });
  host.innerHTML = `<section class="conflicts" data-testid="edit-conflicts" aria-labelledby="conf-h"><h3 id="conf-h" class="error">${c.items.length} edit${c.items.length === 1 ? "" : "s"} did not apply to this inventory</h3>
    <p class="muted">They were made on an earlier inventory; the re-run's assets (job ${esc((c.job_id || "").slice(0, 8))}) did not take them. Check each asset and make the edit again where it still applies.</p>
    <ul>${c.items.map((x) => `<li data-edit="${esc(x.edit.id)}" data-reason="${esc(x.reason)}"><strong>${esc(x.reason.replace(/_/g, " "))}</strong>: ${esc(editText(x.edit))} <span class="muted">(${esc(x.detail)}; ${esc(who(x.edit))}, ${esc(new Date(x.edit.created_at).toLocaleString())})</span></li>`).join("")}</ul></section>`;
}
