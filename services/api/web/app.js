// SplatScan web inventory (docs/web.md): plain ES module, no framework, no build step.
// Every byte of data comes from the REST API with the signed-in key as the bearer token.
import { View3D } from "/web/view3d.js";
import { resumableUpload } from "/web/upload.js";
import { DesignLayer } from "/web/design-layer.js";
import { assetCorrections, checksEdited, mergedInto, offersCorrections, scanCorrections } from "/web/corrections.js";

const KEY = "splatscan.key";
const $main = () => document.getElementById("main");
const esc = (s) => String(s ?? "").replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#x27;" })[c]);
const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"];
const SHAPES = ["circle", "square", "triangle", "diamond", "cross", "star", "pentagon", "hexagon", "triangle-down", "bar"];
// the export formats (GET /v1/export-formats): each one's name, title and what it needs (an inventory, a register)
let exportList = null;
const exportFormats = () => exportList || (exportList = api("/v1/export-formats").then((r) => r.formats)
  .catch((e) => { exportList = null; throw e; }));
function exportButtons(ov, formats) {
  if (!ov.job_id) return `<p class="muted" data-testid="no-exports">Nothing to download yet: the exports appear once a job has made an inventory (the codebook stage).</p>`;
  const offered = formats.filter((f) => ov.register || f.needs !== "register");
  return `${offered.map((f) => `<button type="button" data-export="${esc(f.name)}" data-testid="export-${esc(f.name)}">${esc(f.title)}</button>`).join("")}
    <button type="button" data-export="result" data-testid="export-result">Result archive (.tar.gz)</button>
    ${ov.register ? "" : `<p class="muted">IFC4, COBie, GeoJSON and the per-asset PLY need the register stage: run it on this inventory to add them.</p>`}`;
}
// what the API's "confidence" is (splatscan.codebook.object_filter.object_confidence)
const CONFIDENCE_HELP = "Confidence is the mean detector score of the masks that make the asset, from 0 to 1: how sure the detector was, on average, each time it saw it. (The paper's object score, ln(number of masks) × that mean, is the score aggregate on the asset's page.)";
const VOTES_HELP = "Label votes are the sums of the masks' weights per class: the class with the most wins.";
let streams = []; // live job streams of the current page (aborted on navigation)

// -- the API ----------------------------------------------------------------------------------------------------
class ApiError extends Error { constructor(status, detail, problem = {}) { super(detail); this.status = status; this.problem = problem; } }

const RATE_LIMIT_TRIES = 5;  // a page that asks for many images at once may meet the key's rate limit
async function api(path, opts = {}, attempt = 0) {
  const key = sessionStorage.getItem(KEY);
  const headers = { ...(opts.headers || {}), Authorization: `Bearer ${key}` };
  if (opts.json !== undefined) { headers["Content-Type"] = "application/json"; opts.body = JSON.stringify(opts.json); }
  const r = await fetch(path, { ...opts, headers });
  if (r.status === 429 && attempt < RATE_LIMIT_TRIES) {  // wait as the server says, then ask again
    const seconds = Math.min(10, Number(r.headers.get("Retry-After")) || 1);
    await new Promise((resolve) => setTimeout(resolve, seconds * 1000));
    return api(path, opts, attempt + 1);
  }
  if (r.status === 401 && !opts.probe) { signOut("The server refused the key (it is wrong, or was revoked). Sign in again."); throw new ApiError(401, "unauthorised"); }
  if (!r.ok) {
    let detail = `${r.status} ${r.statusText}`, problem = {};
    try { problem = await r.json(); detail = problem.detail || detail; } catch { /* not JSON */ }
    throw new ApiError(r.status, detail, problem || {});
  }
  return opts.raw ? r : (r.status === 204 ? null : r.json());
}
const optional = (p) => p.catch((e) => { if (e.status === 404 || e.status === 409 || e.status === 405) return null; throw e; });

// Whether a result has inspection checks: the overview's has_checks flag, remembered per (scan, job)
// so the page asks GET …/checks only where it has them (it answers 409 otherwise, a console error).
const checksKnown = new Map();
async function hasChecks(scanId, jobId) {
  const k = `${scanId}:${jobId}`;
  if (!checksKnown.has(k)) {
    const ov = await optional(api(`/v1/scans/${scanId}/overview?job=${jobId}`));
    checksKnown.set(k, !!(ov && ov.has_checks));
  }
  return checksKnown.get(k);
}
const checksOf = (scanId, jobId) => optional(api(`/v1/scans/${scanId}/checks?job=${jobId}`));
const STATUS_TEXT = { pass: "pass", fail: "fail", cannot_decide: "cannot decide" };
const statusBadge = (st) => `<span class="check check-${esc(st)}">${esc(STATUS_TEXT[st] || st || "—")}</span>`;
const fmtValue = (v) => typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toFixed(2)) : Array.isArray(v) ? v.map(fmtValue).join(", ") : v && typeof v === "object" ? JSON.stringify(v) : String(v ?? "");
const fmtPairs = (o) => Object.entries(o || {}).map(([k, v]) => `${k}: ${fmtValue(v)}`).join("; ");

async function blobUrl(path) {
  const r = await api(path, { raw: true });
  return URL.createObjectURL(await r.blob());
}

function toast(msg, cls = "") {
  const t = document.getElementById("toast");
  const p = document.createElement("p"); p.textContent = msg; if (cls) p.className = cls;
  t.append(p); setTimeout(() => p.remove(), 6000);
}

// -- sign-in ----------------------------------------------------------------------------------------------------
function signOut(message) {
  sessionStorage.removeItem(KEY);
  renderSignIn(message);
}

function renderSignIn(message = "") {
  document.getElementById("sign-out").hidden = true;
  document.getElementById("who").textContent = "";
  $main().innerHTML = `
  <section class="card signin" aria-labelledby="signin-h">
    <h1 id="signin-h">Sign in</h1>
    <p class="muted">Paste the API key your administrator gave you (<code>splatscan keys create</code>). It is kept in this tab only.</p>
    <form id="signin-form">
      <label for="key">API key</label>
      <input id="key" name="key" type="password" autocomplete="off" required data-testid="key-input">
      <button class="primary" type="submit" data-testid="sign-in">Sign in</button>
      <p id="signin-msg" class="error" role="alert">${esc(message)}</p>
    </form>
  </section>`;
  document.getElementById("signin-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const key = document.getElementById("key").value.trim();
    const msg = document.getElementById("signin-msg");
    msg.textContent = "";
    try {
      const r = await fetch("/v1/scans?limit=1", { headers: { Authorization: `Bearer ${key}` } });
      if (r.status === 401) { msg.textContent = "Wrong key: the server does not accept it (mistyped, or revoked)."; return; }
      if (!r.ok) { msg.textContent = `The server answered ${r.status}; try again.`; return; }
    } catch { msg.textContent = "The server cannot be reached."; return; }
    sessionStorage.setItem(KEY, key);
    if (!location.hash || location.hash === "#/") route(); else route();
  });
  document.getElementById("key").focus();
}

// -- routing ----------------------------------------------------------------------------------------------------
function route() {
  streams.forEach((s) => s.abort()); streams = [];
  document.getElementById("toast").replaceChildren(); // a message belongs to the page it was about
  if (!sessionStorage.getItem(KEY)) return renderSignIn();
  document.getElementById("sign-out").hidden = false;
  document.getElementById("who").textContent = "signed in";
  const h = location.hash.replace(/^#/, "") || "/";
  let m;
  const done = (p) => p.catch((e) => {
    if (e.status === 401) return;
    const into = mergedInto(e), scan = h.match(/^\/scans\/([^/?]+)/);
    $main().innerHTML = `<p class="error" role="alert">${esc(e.message)}</p>${into && scan ? `<p><a href="#/scans/${esc(scan[1])}/assets/${into}" data-testid="merged-into">Open asset ${into}</a></p>` : ""}`;
  });
  if ((m = h.match(/^\/scans\/([^/]+)\/assets\/(\d+)$/))) return done(renderAsset(m[1], +m[2]));
  if ((m = h.match(/^\/scans\/([^/?]+)(?:\?(.*))?$/))) return done(renderScan(m[1], new URLSearchParams(m[2] || "")));
  return done(renderScans());
}

// -- scans ------------------------------------------------------------------------------------------------------
const fmtBytes = (n) => n == null ? "—" : n > 1e9 ? `${(n / 1e9).toFixed(1)} GB` : n > 1e6 ? `${(n / 1e6).toFixed(1)} MB` : `${(n / 1e3).toFixed(0)} kB`;
const fmtDate = (s) => s ? new Date(s).toLocaleString() : "—";

// A job's progress over the stages it runs: a skipped stage (done before) is neither run nor counted.
function jobProgress(job) {
  if (!(job.stage_runs || []).length) { // a job recorded without its stage runs (an import): its stages' count
    const n = (job.stages || []).length, ok = job.status === "succeeded";
    return { pct: ok ? 100 : 0, done: ok ? n : 0, total: n, running: null, failed: null };
  }
  const runs = (job.stage_runs || []).filter((r) => r.status !== "skipped");
  const done = runs.filter((r) => r.status === "succeeded").length;
  const running = runs.find((r) => r.status === "running");
  const frac = job.status === "succeeded" ? 1 : (done + (running ? running.progress || 0 : 0)) / Math.max(1, runs.length);
  return { pct: Math.round(frac * 100), done, total: runs.length, running, failed: runs.find((r) => r.status === "failed") };
}

// A worker's error without the wrapping it gained on the way ("reconstruction failed: InputError: .: …").
function cleanError(msg) {
  let m = String(msg || "").trim(), before;
  do {
    before = m;
    m = m.replace(/^[a-z_]+ failed:\s*/i, "").replace(/^[A-Z]\w*(Error|Exception):\s*/, "").replace(/^\.:\s*/, "");
  } while (m !== before);
  return m || "no message";
}

function jobCell(job) {
  if (!job) return `<span class="muted">no job yet</span>`;
  const { pct, running, failed } = jobProgress(job);
  return `<span class="status status-${esc(job.status)}">${esc(job.status)}</span>
    <span class="progress" role="progressbar" aria-label="job progress" aria-valuemin="0" aria-valuemax="100" aria-valuenow="${pct}"><span style="width:${pct}%"></span></span>
    <span class="muted">${pct}%${running ? ` · ${esc(running.stage)}: ${esc(running.message || "")}` : ""}</span>
    ${job.status === "failed" ? `<div class="error" role="alert">Failed${failed ? ` in ${esc(failed.stage)}` : ""}: ${esc(cleanError(job.error || (failed && failed.error)))}</div>` : ""}`;
}

function scanActions(scan, job) {
  const active = job && (job.status === "queued" || job.status === "running");
  return `<div class="row">
    <a href="#/scans/${esc(scan.id)}">Open</a>
    <label class="sr" for="file-${esc(scan.id)}">Video file for ${esc(scan.name)}</label>
    <input type="file" id="file-${esc(scan.id)}" accept="video/*,.insv,.360" data-upload="${esc(scan.id)}" ${active ? "disabled" : ""}>
    <span class="progress" role="progressbar" aria-label="upload progress for ${esc(scan.name)}" aria-valuemin="0" aria-valuemax="100" aria-valuenow="0" id="up-${esc(scan.id)}" hidden><span style="width:0%"></span></span>
    <span class="muted" id="upparts-${esc(scan.id)}" data-testid="upload-parts" hidden></span>
    <button type="button" data-retry="${esc(scan.id)}" hidden>Resume upload</button>
    ${job && job.status === "failed" ? `<button type="button" data-start="${esc(scan.id)}">Resume job…</button>`
      : `<button type="button" data-start="${esc(scan.id)}" ${active ? "disabled" : ""}>Start job…</button>`}
  </div>`;
}

async function renderScans() {
  const main = $main();
  main.innerHTML = `<h1>Scans</h1>
  <section class="card" aria-labelledby="new-h"><h2 id="new-h">New scan</h2>
    <form id="new-scan" class="filters">
      <div><label for="new-name">Name</label><input id="new-name" required maxlength="256"></div>
      <div><label for="new-classes">Classes (comma-separated)</label><input id="new-classes" required size="40" value="door, window, fire extinguisher, exit sign"></div>
      <div><button class="primary" type="submit">Create scan</button></div>
    </form><p id="new-msg" role="alert"></p></section>
  <section class="card" aria-labelledby="list-h"><h2 id="list-h">Your organisation's scans</h2><div id="scan-list"><p class="muted">Loading…</p></div></section>`;
  document.getElementById("new-scan").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const classes = document.getElementById("new-classes").value.split(",").map((c) => c.trim()).filter(Boolean);
    try {
      await api("/v1/scans", { method: "POST", json: { name: document.getElementById("new-name").value.trim(), classes } });
      toast("Scan created"); renderScans();
    } catch (e) { document.getElementById("new-msg").innerHTML = `<span class="error">${esc(e.message)}</span>`; }
  });
  const scans = [];
  let url = "/v1/scans?limit=200";
  for (let i = 0; url && i < 10; i++) { const page = await api(url); scans.push(...page.items); url = page.next ? new URL(page.next).pathname + new URL(page.next).search : null; }
  const list = document.getElementById("scan-list");
  if (!scans.length) { list.innerHTML = `<p class="muted">No scans yet: create one above.</p>`; return; }
  list.innerHTML = `<table class="cards"><caption class="sr">Scans with their latest job</caption><thead><tr><th scope="col">Name</th><th scope="col">Classes</th><th scope="col">Video</th><th scope="col">Latest job</th><th scope="col">Created</th><th scope="col">Actions</th></tr></thead>
    <tbody>${scans.map((s) => `<tr data-testid="scan-row" data-scan="${esc(s.id)}">
      <td data-label="Name"><a href="#/scans/${esc(s.id)}">${esc(s.name)}</a><div class="muted" style="font-size:12px">${esc(s.id)}</div></td>
      <td data-label="Classes">${esc(s.classes.join(", "))}</td><td data-label="Video"><span id="vid-${esc(s.id)}">${fmtBytes(s.video_bytes)}</span><div id="upmsg-${esc(s.id)}" class="upmsg" role="alert" data-testid="upload-msg"></div></td>
      <td class="job" data-label="Latest job" id="job-${esc(s.id)}"><span class="muted">…</span></td><td data-label="Created">${fmtDate(s.created_at)}</td>
      <td class="actions" data-label="Actions" id="act-${esc(s.id)}">${scanActions(s, null)}</td></tr>`).join("")}</tbody></table>`;
  const byId = Object.fromEntries(scans.map((s) => [s.id, s]));
  list.addEventListener("change", (ev) => { const id = ev.target.dataset.upload; if (id && ev.target.files[0]) upload(byId[id], ev.target.files[0]); });
  list.addEventListener("click", (ev) => {
    const b = ev.target.closest("button"); if (!b) return;
    if (b.dataset.start) { const sc = byId[b.dataset.start]; openJobDialog(sc, sc.lastJob, (job) => { showJob(sc, job); follow(sc, job); }); }
    if (b.dataset.retry) { const f = document.getElementById(`file-${b.dataset.retry}`).files[0]; if (f) upload(byId[b.dataset.retry], f); }
  });
  await Promise.all(scans.map((s) => refreshJob(s)));
}

async function refreshJob(scan) {
  let job = null;
  try { job = (await api(`/v1/scans/${scan.id}/jobs?limit=1`)).items[0] || null; } catch (e) { if (e.status === 401) return; }
  showJob(scan, job);
  if (job && (job.status === "queued" || job.status === "running")) follow(scan, job);
}

function showJob(scan, job) {
  scan.lastJob = job;
  const cell = document.getElementById(`job-${scan.id}`); if (!cell) return;
  cell.innerHTML = jobCell(job);
  const act = document.getElementById(`act-${scan.id}`);
  if (act && !act.dataset.busy) act.innerHTML = scanActions(scan, job);
}

// Live progress: the job's event stream (fetch, so the bearer key goes with it), falling back to polling.
function follow(scan, job) {
  const ctl = new AbortController(); streams.push(ctl);
  const poll = async () => {
    while (!ctl.signal.aborted) {
      await new Promise((r) => setTimeout(r, 2000));
      if (ctl.signal.aborted) return;
      try { job = await api(`/v1/jobs/${job.id}`); } catch { return; }
      showJob(scan, job);
      if (!["queued", "running"].includes(job.status)) return;
    }
  };
  (async () => {
    try {
      const r = await fetch(`/v1/jobs/${job.id}/events`, { headers: { Authorization: `Bearer ${sessionStorage.getItem(KEY)}` }, signal: ctl.signal });
      if (!r.ok || !r.body) return poll();
      const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
      let buf = "";
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buf += value;
        let i;
        while ((i = buf.indexOf("\n\n")) >= 0) {
          const frame = buf.slice(0, i); buf = buf.slice(i + 2);
          if (/^event: (progress|stage|end)/m.test(frame)) {
            const j = await api(`/v1/jobs/${job.id}`).catch(() => null);
            if (j) { job = j; showJob(scan, job); }
          }
        }
      }
      if (!ctl.signal.aborted && ["queued", "running"].includes(job.status)) poll();
    } catch (e) { if (!ctl.signal.aborted) poll(); }
  })();
}

// What an upload's failure means and what to do: a refused file (4xx) needs another file, a
// dropped connection or a server error continues from the parts the store holds ("Resume upload";
// after a reload, the same file chosen again does the same).
function uploadFailure(status, detail, name) {
  if (!status) return { text: `The upload of ${name} stopped: the connection dropped. Check the network and use “Resume upload” (or choose the same file again after a reload): only the parts not stored yet are sent.`, retry: true };
  if (status === 413) return { text: `${name} is larger than this server accepts (${detail}). Trim or re-encode the video, then choose it again.`, retry: false };
  if (status >= 400 && status < 500) return { text: `The server refused ${name}: ${detail}. Choose a 360° video (2:1 equirectangular, e.g. .mp4 or .insv) and upload it again.`, retry: false };
  return { text: `The server failed while storing ${name} (${status}: ${detail}). Use “Resume upload” to go on; if it fails again, tell your administrator.`, retry: true };
}

// The video goes through the resumable protocol (web/upload.js): parts in parallel, the bar and
// "N of M parts stored" as they land; the same file chosen again after a reload resumes.
function upload(scan, file) {
  const bar = document.getElementById(`up-${scan.id}`), retry = document.querySelector(`[data-retry="${scan.id}"]`);
  const act = document.getElementById(`act-${scan.id}`), msg = document.getElementById(`upmsg-${scan.id}`);
  const parts = document.getElementById(`upparts-${scan.id}`);
  act.dataset.busy = "1";
  bar.hidden = false; bar.classList.remove("failed"); retry.hidden = true; msg.textContent = ""; msg.className = "upmsg";
  bar.firstElementChild.style.width = "0%"; bar.setAttribute("aria-valuenow", 0);
  const show = ({ stored, inFlight, size, partsDone, partCount, resumed }) => {
    const p = Math.min(100, Math.round(100 * (stored + inFlight) / size));
    bar.firstElementChild.style.width = `${p}%`; bar.setAttribute("aria-valuenow", p);
    const text = `${partsDone} of ${partCount} parts stored${resumed ? ` (${resumed} before this try)` : ""}`;
    bar.setAttribute("aria-valuetext", `${p}%, ${text}`);
    parts.hidden = false; parts.textContent = text;
  };
  const ended = () => { delete act.dataset.busy; bar.hidden = true; parts.hidden = true; };
  resumableUpload({ scanId: scan.id, file, token: sessionStorage.getItem(KEY), onProgress: show }).then(async (r) => {
    ended();
    msg.className = "upmsg okay";
    msg.textContent = `Uploaded ${file.name}${r.partsResumed ? ` (resumed: ${r.partsSent} of ${r.partCount} parts sent this time)` : ""}: start a job to process it.`;
    const fresh = await api(`/v1/scans/${scan.id}`).catch(() => null);
    if (fresh) { Object.assign(scan, fresh); document.getElementById(`vid-${scan.id}`).textContent = fmtBytes(fresh.video_bytes); }
    refreshJob(scan);
  }, (e) => {
    if (e.status === 401) { signOut("The server refused the key (it is wrong, or was revoked). Sign in again."); return; }
    ended();
    const f = uploadFailure(e.status, e.message, file.name);
    retry.hidden = !f.retry;
    msg.className = "upmsg error"; msg.textContent = f.text;
  });
}

const submitJob = (scan, body) => api(`/v1/scans/${scan.id}/jobs`, { method: "POST", json: body, headers: { "Idempotency-Key": crypto.randomUUID ? crypto.randomUUID() : String(Date.now()) } });


// The scan page's job card: the latest job's state, its stages, a failure's stage and message, Resume.
const STAGE_STATUS = { succeeded: "done", skipped: "skipped (done before)", failed: "failed", running: "running", pending: "to run", queued: "to run", cancelled: "cancelled" };
function jobCard(job, scan) {
  if (!job) {
    const what = scan.has_masks || scan.has_reconstruction ? "start a job from the scan list" : "upload a video (or import a reconstruction), then start a job from the scan list";
    return `<p data-job-status="none">No job has run on this scan yet: ${what} (<a href="#/">scan list</a>).</p>`;
  }
  const { pct, done, total, failed } = jobProgress(job);
  const stages = (job.stage_runs || []).map((r) => `<li data-stage="${esc(r.stage)}" data-status="${esc(r.status)}">${esc(r.stage)}: ${esc(STAGE_STATUS[r.status] || r.status)}</li>`).join("");
  return `<p data-job-status="${esc(job.status)}"><span class="status status-${esc(job.status)}">${esc(job.status)}</span> · job ${esc(job.id.slice(0, 8))} · ${done} of ${total} stages done (${pct}%)${job.finished_at ? ` · ended ${esc(fmtDate(job.finished_at))}` : ""}</p>
    <ol class="stages">${stages}</ol>
    ${job.status === "failed" ? `<p class="error" role="alert" data-testid="job-error">Failed in ${esc(failed ? failed.stage : "a stage")}: ${esc(cleanError(job.error || (failed && failed.error)))}</p>
      <p><button type="button" class="primary" data-testid="resume-job">Resume from ${esc(failed ? failed.stage : "the first stage not done")}</button>
      <span class="muted">with the failed job's parameters</span></p>` : ""}`;
}

// Resume a failed job: the same parameters, from the stage that failed.
function resumeBody(job) {
  const failed = (job.stage_runs || []).find((r) => r.status === "failed");
  return { params: job.params || {}, ...(failed ? { from_stage: failed.stage } : {}) };
}

// -- the job dialog: where to start (from what the scan holds), each stage's parameters (GET /v1/job-params),
// what the server can run (GET /v1/capabilities); Resume starts at the failed stage with the failed job's parameters
let serverInfo = null;
const serverFacts = () => serverInfo || (serverInfo = Promise.all([api("/v1/capabilities"), api("/v1/job-params")])
  .then(([caps, params]) => ({ caps, params: Object.fromEntries(params.stages.map((st) => [st.name, st.params])) }))
  .catch((e) => { serverInfo = null; throw e; }));

function paramInput(stage, p, value) {
  const id = `p-${stage}-${p.name}`, shown = value === undefined ? "" : typeof value === "string" ? value : JSON.stringify(value);
  const dflt = p.default === null || p.default === undefined ? "unset" : JSON.stringify(p.default);
  const attrs = `id="${esc(id)}" data-stage="${esc(stage)}" data-param="${esc(p.name)}" data-type="${esc(p.type)}"`;
  let control;
  if (p.type === "choice" || p.type === "bool") {
    const opts = p.type === "bool" ? [true, false] : p.choices;
    control = `<select ${attrs}><option value="">default (${esc(dflt)})</option>${opts.map((o) => `<option value="${esc(JSON.stringify(o))}" ${value !== undefined && JSON.stringify(o) === JSON.stringify(value) ? "selected" : ""}>${esc(o)}</option>`).join("")}</select>`;
  } else {
    const num = /^(int|float)( \| None)?$/.test(p.type);
    control = `<input ${attrs} ${num ? `type="number" step="${p.type.startsWith("int") ? 1 : "any"}"` : 'type="text"'} placeholder="${esc(dflt)}" value="${esc(shown)}">`;
  }
  return `<div class="param"><label for="${esc(id)}">${esc(p.name)}</label>${control}<span class="muted">${esc(p.help || p.type)}</span></div>`;
}

function paramValue(el) {
  const v = el.value.trim();
  if (v === "") return undefined;
  if (el.tagName === "SELECT") return JSON.parse(v);
  if (el.type === "number") return Number(v);
  if (el.dataset.type === "str" || el.dataset.type === "str | None") return v;
  try { return JSON.parse(v); } catch { return v; }
}

function jobDialogBody(scan, opts, facts, last) {
  const resume = last && last.status === "failed" ? resumeBody(last) : null;
  const start = resume?.from_stage || opts.default[0] || "";
  const starts = opts.starts.filter((st) => st.stage !== "compare");
  const det = facts.caps.detectors, workers = facts.caps.workers;
  const gpu = workers.gpu === null ? `unknown (${esc(workers.note)})` : workers.gpu ? "registered" : "none registered: reconstruction and detection wait for one";
  return `<h2 id="jd-h">${resume ? `Resume job ${esc(last.id.slice(0, 8))} from ${esc(start)}` : `Start a job on ${esc(scan.name)}`}</h2>
    ${resume ? `<p class="muted" data-testid="resume-note">Resumes at ${esc(start)}, the stage that failed, with the failed job's parameters (shown below; change any before you start).</p>` : ""}
    <section aria-label="What this server can run" data-testid="job-capabilities"><h3>This server</h3><ul>
      ${det.map((dd) => `<li data-detector="${esc(dd.name)}" data-available="${dd.available}">detector ${esc(dd.name)}: ${dd.available ? "available" : "not available"}${dd.why ? ` <span class="muted">(${esc(dd.why)})</span>` : ""}</li>`).join("")}
      <li data-testid="gpu-worker">GPU worker: ${gpu}</li></ul></section>
    <div class="row"><label for="jd-from">Start at</label><select id="jd-from" data-testid="job-from">${starts.map((st) => `<option value="${esc(st.stage)}" ${st.possible ? "" : "disabled"} ${st.stage === start ? "selected" : ""}>${esc(st.stage)}${st.possible ? "" : ` — ${esc(st.why)}`}</option>`).join("")}</select></div>
    <p id="jd-runs" data-testid="job-runs"></p>
    <div class="row" id="jd-det-row"><label for="jd-detector">Detector</label><select id="jd-detector" data-testid="job-detector">${det.map((dd) => `<option value="${esc(dd.name)}" ${dd.available ? "" : "disabled"}>${esc(dd.name)}${dd.available ? "" : " (not available here)"}</option>`).join("")}</select></div>
    <div id="jd-params"></div>
    <p id="jd-msg" role="alert"></p>
    <div class="row"><button type="submit" class="primary" data-testid="job-submit">${resume ? "Resume job" : "Start job"}</button><button type="button" id="jd-cancel">Cancel</button></div>`;
}

async function openJobDialog(scan, last, onStarted) {
  let dlg = document.getElementById("job-dialog");
  if (!dlg) { dlg = Object.assign(document.createElement("dialog"), { id: "job-dialog" }); dlg.dataset.testid = "job-dialog"; dlg.setAttribute("aria-labelledby", "jd-h"); document.body.append(dlg); }
  dlg.innerHTML = `<p class="muted">Reading what this scan and server allow…</p>`;
  if (!dlg.open) dlg.showModal();
  let opts, facts;
  try { [opts, facts] = await Promise.all([api(`/v1/scans/${scan.id}/job-options`), serverFacts()]); }
  catch (e) {
    dlg.innerHTML = `<p class="error" role="alert">Cannot prepare a job: ${esc(e.message)}</p><button type="button" id="jd-cancel">Close</button>`;
    dlg.querySelector("#jd-cancel").addEventListener("click", () => dlg.close()); return;
  }
  const resume = last && last.status === "failed" ? resumeBody(last) : null;
  const given = resume?.params || {};
  dlg.innerHTML = `<form method="dialog" id="jd-form">${jobDialogBody(scan, opts, facts, last)}</form>`;
  const from = dlg.querySelector("#jd-from"), detSel = dlg.querySelector("#jd-detector");
  const firstFree = facts.caps.detectors.find((x) => x.available);
  const wanted = given.detection?.detector;
  detSel.value = wanted && facts.caps.detectors.some((x) => x.name === wanted) ? wanted : (firstFree?.name || "");
  const draw = () => {
    const runs = opts.starts.find((x) => x.stage === from.value)?.runs || [];
    dlg.querySelector("#jd-runs").textContent = `Runs: ${runs.join(" → ")}`;
    dlg.querySelector("#jd-det-row").hidden = !runs.includes("detection");
    dlg.querySelector("#jd-params").innerHTML = runs.map((st) => {
      const ps = (facts.params[st] || []).filter((p) => p.submittable && !(st === "detection" && p.name === "detector"));
      if (!ps.length) return "";
      const set = Object.keys(given[st] || {}).length;
      return `<details data-stage="${esc(st)}" ${set ? "open" : ""}><summary>${esc(st)} parameters${set ? ` (${set} set)` : ""}</summary>${ps.map((p) => paramInput(st, p, given[st]?.[p.name])).join("")}</details>`;
    }).join("");
  };
  from.addEventListener("change", draw); draw();
  dlg.querySelector("#jd-cancel").addEventListener("click", () => dlg.close());
  dlg.querySelector("#jd-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const runs = opts.starts.find((x) => x.stage === from.value)?.runs || [];
    // a resumed job keeps the failed job's parameters of the stages it no longer runs as well
    const params = Object.fromEntries(Object.entries(given).filter(([st]) => !runs.includes(st)).map(([st, v]) => [st, { ...v }]));
    dlg.querySelectorAll("#jd-params [data-param]").forEach((el) => { const v = paramValue(el); if (v !== undefined) (params[el.dataset.stage] ||= {})[el.dataset.param] = v; });
    if (runs.includes("detection")) (params.detection ||= {}).detector = detSel.value;
    const msg = dlg.querySelector("#jd-msg"); msg.textContent = "";
    try {
      const job = await submitJob(scan, { from_stage: from.value, params });
      dlg.close(); toast(`Job ${job.id.slice(0, 8)} started at ${job.stages[0]}`); onStarted(job);
    } catch (e) { if (e.status !== 401) msg.innerHTML = `<span class="error">The server refused the job: ${esc(cleanError(e.message))}</span>`; }
  });
}

// -- a scan -----------------------------------------------------------------------------------------------------
// One glyph per class: a shape and a colour (the first ten classes differ in both), then for the
// next tens a fill (hollow, then a white dot) and a shifted colour, so no two classes look alike.
const FILLS = ["solid", "hollow", "dot"];
function glyphOf(i) {
  const round = Math.floor(i / SHAPES.length);
  return { color: PALETTE[(i + 3 * round) % PALETTE.length], shape: SHAPES[i % SHAPES.length], fill: FILLS[round % FILLS.length], index: i };
}
function classStyle(classes) {
  const m = {};
  classes.forEach((c, i) => { m[c] = glyphOf(i); });
  return (label) => m[label] || (m[label] = { ...glyphOf(Object.keys(m).length), color: "#555" });
}
const glyphKey = (st) => `${st.shape}/${st.fill}/${st.color}`;
const shapeTag = (shape) => (shape === "circle" ? "circle" : shape === "square" || shape === "bar" ? "rect" : "polygon");
// A marker's opening tag: the shape filled with the class colour (solid, dot) or white with a colour
// outline (hollow); ``attrs`` go on it. The dot of a "dot" glyph is drawn after the shape's element.
function glyph(st, x, y, r, attrs, strokeWidth) {
  const paint = st.fill === "hollow" ? `fill="#fff" stroke="${st.color}" style="stroke-width:${3 * strokeWidth}"`
    : `fill="${st.color}" style="stroke-width:${strokeWidth}"`;
  return `${shapePath(st.shape, x, y, r)} ${attrs} ${paint} data-glyph="${esc(glyphKey(st))}"`;
}
function shapePath(shape, x, y, r) {
  const poly = (n, rot = -Math.PI / 2, rr = r) => Array.from({ length: n }, (_, k) => {
    const a = rot + 2 * Math.PI * k / n; return `${(x + rr * Math.cos(a)).toFixed(3)},${(y + rr * Math.sin(a)).toFixed(3)}`; }).join(" ");
  switch (shape) {
    case "circle": return `<circle cx="${x}" cy="${y}" r="${r}"`;
    case "square": return `<rect x="${x - r * .85}" y="${y - r * .85}" width="${r * 1.7}" height="${r * 1.7}"`;
    case "triangle": return `<polygon points="${poly(3, -Math.PI / 2, r * 1.2)}"`;
    case "triangle-down": return `<polygon points="${poly(3, Math.PI / 2, r * 1.2)}"`;
    case "diamond": return `<polygon points="${poly(4, 0, r * 1.15)}"`;
    case "pentagon": return `<polygon points="${poly(5)}"`;
    case "hexagon": return `<polygon points="${poly(6)}"`;
    case "star": { const pts = []; for (let k = 0; k < 10; k++) { const a = -Math.PI / 2 + Math.PI * k / 5, rr = k % 2 ? r * .5 : r * 1.25; pts.push(`${(x + rr * Math.cos(a)).toFixed(3)},${(y + rr * Math.sin(a)).toFixed(3)}`); } return `<polygon points="${pts.join(" ")}"`; }
    case "cross": { const a = r * .4, b = r; return `<polygon points="${[[-a, -b], [a, -b], [a, -a], [b, -a], [b, a], [a, a], [a, b], [-a, b], [-a, a], [-b, a], [-b, -a], [-a, -a]].map(([u, v]) => `${x + u},${y + v}`).join(" ")}"`; }
    default: return `<rect x="${x - r * 1.2}" y="${y - r * .45}" width="${r * 2.4}" height="${r * .9}"`;
  }
}

const symbol = (st) => `<svg class="sym" viewBox="-1.5 -1.5 3 3" aria-hidden="true" data-glyph="${esc(glyphKey(st))}">${shapePath(st.shape, 0, 0, 1)} ${st.fill === "hollow" ? `fill="#fff" stroke="${st.color}" stroke-width=".35"` : `fill="${st.color}" stroke="#111" stroke-width=".15"`}/>${st.fill === "dot" ? `<circle cx="0" cy="0" r=".38" fill="#fff"/>` : ""}</svg>`;

// Markers closer than ``gap`` (plan units) are spread on a ring around their mean, each with a leader
// to where it is and a dot there: every one stays visible and clickable. [{a, x, y, moved}]
function spreadMarkers(pts, r) {
  const gap = 1.8 * r, cell = new Map(), parent = pts.map((_, i) => i);
  const find = (i) => (parent[i] === i ? i : (parent[i] = find(parent[i])));
  pts.forEach((a, i) => {
    const cx = Math.floor(a.plan[0] / gap), cy = Math.floor(a.plan[1] / gap);
    for (let dx = -1; dx <= 1; dx++) for (let dy = -1; dy <= 1; dy++) {
      for (const j of cell.get(`${cx + dx},${cy + dy}`) || []) {
        if (Math.hypot(a.plan[0] - pts[j].plan[0], a.plan[1] - pts[j].plan[1]) < gap) parent[find(i)] = find(j);
      }
    }
    const key = `${cx},${cy}`; cell.set(key, [...(cell.get(key) || []), i]);
  });
  const groups = new Map();
  pts.forEach((_, i) => { const g = find(i); groups.set(g, [...(groups.get(g) || []), i]); });
  const out = pts.map((a) => ({ a, x: a.plan[0], y: a.plan[1], moved: false }));
  for (const members of groups.values()) {
    if (members.length < 2) continue;
    const mx = members.reduce((t, i) => t + pts[i].plan[0], 0) / members.length;
    const my = members.reduce((t, i) => t + pts[i].plan[1], 0) / members.length;
    const ring = Math.max(2.4 * r, members.length * 2.4 * r / (2 * Math.PI));
    members.sort((i, j) => pts[i].id - pts[j].id).forEach((i, k) => {
      const t = -Math.PI / 2 + 2 * Math.PI * k / members.length;
      out[i] = { a: pts[i], x: mx + ring * Math.cos(t), y: my + ring * Math.sin(t), moved: true };
    });
  }
  return out;
}

// -- the plan's geometry: a room label's anchor inside its room, a scale bar ------------------------------------
const insidePolygon = ([x, y], poly) => {
  let inside = false;
  for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
    const [xi, yi] = poly[i], [xj, yj] = poly[j];
    if ((yi > y) !== (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
};

// The area centroid where it lies inside the room (a rectangle, an L seen square-on); else the
// middle of the widest inside stretch of the horizontal lines through the room (a U's label
// sits in one of its arms, not in the courtyard between them).
function labelPoint(poly) {
  let a = 0, cx = 0, cy = 0;
  for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
    const f = poly[j][0] * poly[i][1] - poly[i][0] * poly[j][1];
    a += f; cx += (poly[j][0] + poly[i][0]) * f; cy += (poly[j][1] + poly[i][1]) * f;
  }
  if (Math.abs(a) > 1e-9 && insidePolygon([cx / (3 * a), cy / (3 * a)], poly)) return [cx / (3 * a), cy / (3 * a)];
  const ys = poly.map((p) => p[1]), y0 = Math.min(...ys), y1 = Math.max(...ys);
  let best = [poly[0][0], poly[0][1]], width = -1;
  for (let k = 1; k < 20; k++) {
    const y = y0 + (y1 - y0) * k / 20, xs = [];
    for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
      const [xi, yi] = poly[i], [xj, yj] = poly[j];
      if ((yi > y) !== (yj > y)) xs.push(xi + (y - yi) * (xj - xi) / (yj - yi));
    }
    xs.sort((p, q) => p - q);
    for (let i = 0; i + 1 < xs.length; i += 2) if (xs[i + 1] - xs[i] > width) { width = xs[i + 1] - xs[i]; best = [(xs[i] + xs[i + 1]) / 2, y]; }
  }
  return best;
}

const roomTitle = (r) => `${r.name}${r.name !== r.id ? ` (${r.id})` : ""}${r.area_m2 != null ? `, ${(+r.area_m2).toFixed(1)} m²` : ""}`;

// A scale bar of a round length (1, 2 or 5 × 10^n m) about a fifth of the plan, at its lower left.
function scaleBar(left, bottom, span, k) {
  const raw = span / 5, p = 10 ** Math.floor(Math.log10(raw)), len = [1, 2, 5, 10].map((m) => m * p).filter((v) => v <= raw).pop() || p;
  const x = left + span * .03, y = bottom - span * .03, h = .12 * k;
  return `<g class="scalebar" data-metres="${len}"><rect x="${x}" y="${y - h}" width="${len}" height="${h}"/><text x="${x + len / 2}" y="${y - h * 1.6}" text-anchor="middle" style="font-size:${.35 * k}px">${len} m</text></g>`;
}

async function renderScan(scanId, params) {
  const t0 = performance.now();
  const main = $main();
  main.innerHTML = `<p class="muted">Loading the inventory…</p>`;
  const latest = optional(api(`/v1/scans/${scanId}/jobs?limit=1`)).then((j) => j?.items?.[0] || null);
  const [scan, ov, formats] = await Promise.all([api(`/v1/scans/${scanId}`), api(`/v1/scans/${scanId}/overview`), exportFormats()]);
  let job = null;
  const style = classStyle([...scan.classes, ...Object.keys(ov.by_label).filter((l) => !scan.classes.includes(l))]);
  const rooms = Object.fromEntries(ov.rooms.map((r) => [r.id, r]));
  const storeys = ov.storeys.length ? ov.storeys.map((s) => s.id) : [...new Set(ov.assets.map((a) => a.storey).filter(Boolean))];
  const tab = params.get("view") === "3d" ? "3d" : "plan";
  const roomName = (id) => id ? (rooms[id] ? `${rooms[id].name}` : id) : "—";
  // every class the scan looks for, none found included (an inspector must see "0 fire extinguishers")
  const labels = [...new Set([...scan.classes, ...Object.keys(ov.by_label)])].sort();
  const count = (l) => ov.by_label[l] || 0;
  main.innerHTML = `
  <nav aria-label="Breadcrumb"><a href="#/">Scans</a> › ${esc(scan.name)}</nav>
  <h1>${esc(scan.name)} <span class="muted" style="font-size:14px">${ov.assets.length} assets${ov.job_id ? ` · inventory of job ${esc(ov.job_id.slice(0, 8))}` : ""}</span></h1>
  <section class="card" data-testid="scan-job" aria-labelledby="job-h"><h2 id="job-h">Latest job</h2><div id="job-body"><p class="muted">Reading the latest job…</p></div>
    ${ov.job_id ? "" : `<p class="muted">No inventory yet: it appears once a job has run the codebook stage.</p>`}</section>
  <section class="card" aria-label="Filters"><div class="filters" role="search">
    <div><label for="f-class">Class</label><select id="f-class" data-testid="class-filter"><option value="">All classes</option>${labels.map((l) => `<option value="${esc(l)}">${esc(l)} (${count(l)})</option>`).join("")}</select></div>
    <div><label for="f-room">Room</label><select id="f-room"><option value="">All rooms</option>${ov.rooms.map((r) => `<option value="${esc(r.id)}">${esc(r.name)}${r.name !== r.id ? ` (${esc(r.id)})` : ""}</option>`).join("")}${ov.register ? `<option value="__none">No room</option>` : ""}</select></div>
    <div><label for="f-conf">Min. confidence <output id="f-conf-v" for="f-conf">0.00</output> <span class="help" title="${esc(CONFIDENCE_HELP)}" aria-hidden="true">?</span></label><input id="f-conf" type="range" min="0" max="1" step="0.01" value="0" aria-describedby="conf-help"></div>
    <div><label for="f-text">Search</label><input id="f-text" type="search" placeholder="id, class, room…"></div>
    <div><span id="f-count" class="muted" role="status" aria-live="polite"></span></div>
  </div><p id="conf-help" class="muted hint" data-testid="confidence-help">${esc(CONFIDENCE_HELP)}</p></section>
  <div class="row" role="group" aria-label="View"><button type="button" id="tab-plan" aria-pressed="${tab === "plan"}">Floor plan</button><button type="button" id="tab-3d" aria-pressed="${tab === "3d"}">3D view</button></div>
  <div class="grid">
    <section class="card" aria-labelledby="map-h">
      <div id="plan-pane" ${tab === "plan" ? "" : "hidden"}>
        <h2 id="map-h">Floor plan</h2>
        ${storeys.length > 1 ? `<div class="row"><label for="f-storey">Storey</label><select id="f-storey">${storeys.map((s) => `<option>${esc(s)}</option>`).join("")}</select></div>` : ""}
        <svg id="plan" class="plan" data-testid="floor-plan" role="img" aria-label="Floor plan: rooms, assets by class and the camera path"></svg>
        <ul class="legend" aria-label="Legend">${labels.map((l) => `<li>${symbol(style(l))} ${esc(l)}</li>`).join("")}<li><svg class="sym" viewBox="0 0 3 3" aria-hidden="true"><path d="M0 1.5H3" stroke="#8e44ad" stroke-width=".4" stroke-dasharray=".6 .4"/></svg> camera path</li></ul>
      </div>
      <div id="3d-pane" ${tab === "3d" ? "" : "hidden"}><h2>3D view</h2><div id="view3d-host"></div></div>
    </section>
    <div class="side"><section class="card" aria-labelledby="tbl-h"><h2 id="tbl-h">Assets</h2>
      <div class="tablewrap"><table id="assets"><caption class="sr">Assets; select a row to highlight it on the map, Enter opens it</caption>
      <thead><tr><th scope="col">ID</th><th scope="col">Class</th><th scope="col" title="${esc(CONFIDENCE_HELP)}">Confidence</th><th scope="col">Room</th><th scope="col">Storey</th></tr></thead>
      <tbody>${ov.assets.map((a) => `<tr data-testid="asset-row" data-id="${a.id}" tabindex="0" aria-selected="false"><td><a href="#/scans/${esc(scanId)}/assets/${a.id}">${a.id}</a></td><td>${symbol(style(a.label))} ${esc(a.label)}${a.edited ? ' <span class="badge" title="changed by an inspector (see Edits)">edited</span>' : ""}</td><td>${a.confidence.toFixed(2)}</td><td>${esc(roomName(a.room))}</td><td>${esc(a.storey || "—")}</td></tr>`).join("")}</tbody></table></div>
    </section>
    <section id="design-host" class="card design" data-testid="design-layer" aria-labelledby="design-h" ${tab === "plan" ? "" : "hidden"}></section>
    <section id="merge-card" class="card" data-testid="merge-card" aria-labelledby="merge-h" hidden></section></div>
  </div>
  <section class="card" aria-labelledby="counts-h"><h2 id="counts-h">Counts</h2><div class="counts">
    <table><caption>Per class</caption><thead><tr><th scope="col">Class</th><th scope="col">Assets</th></tr></thead><tbody>${labels.map((l) => `<tr data-class="${esc(l)}" data-count="${count(l)}"${count(l) ? "" : ' class="zero"'}><td>${symbol(style(l))} ${esc(l)}</td><td>${count(l)}</td></tr>`).join("")}</tbody></table>
    ${ov.register ? `<table><caption>Per room</caption><thead><tr><th scope="col">Room</th><th scope="col">Assets</th></tr></thead><tbody>${ov.rooms.map((r) => `<tr><td>${esc(roomTitle(r))}</td><td>${ov.by_room[r.id] || 0}</td></tr>`).join("")}<tr><td>No room</td><td>${ov.unassigned}</td></tr></tbody></table>` : `<p class="muted">No rooms: the register stage has not run on this inventory.</p>`}
  </div></section>
  <section class="card" id="checks-card" data-testid="scan-checks" aria-labelledby="chk-h" hidden><h2 id="chk-h">Inspection checks</h2><div id="checks-body"></div></section>
  <section class="card" id="edits-card" data-testid="scan-edits" aria-labelledby="edits-h" hidden></section>
  <section class="card" aria-labelledby="dl-h"><h2 id="dl-h">Downloads</h2><div class="downloads">${exportButtons(ov, formats)}</div><p id="dl-msg" role="status" aria-live="polite"></p></section>`;

  const rowsById = new Map([...main.querySelectorAll("tr[data-testid=asset-row]")].map((tr) => [+tr.dataset.id, tr]));
  const assetsById = new Map(ov.assets.map((a) => [a.id, a]));
  let selected = null, view3d = null, path = null, storey = storeys[0] || null, design = null, corr = null;
  const search = ov.assets.map((a) => `${a.id} ${a.label} ${a.room || ""} ${roomName(a.room)} ${a.storey || ""} ${a.global_id || ""}`.toLowerCase());

  const visible = () => {
    const cls = document.getElementById("f-class").value, room = document.getElementById("f-room").value;
    const conf = +document.getElementById("f-conf").value, text = document.getElementById("f-text").value.trim().toLowerCase();
    return ov.assets.filter((a, i) => (!cls || a.label === cls) && (!room || (room === "__none" ? !a.room : a.room === room))
      && a.confidence >= conf && (!text || search[i].includes(text)));
  };
  const drawPlan = (shown) => {
    const svg = document.getElementById("plan");
    const onStorey = (a) => !storeys.length || !a.storey || a.storey === storey;
    const pts = shown.filter(onStorey);
    const rms = ov.rooms.filter((r) => !storey || r.storey === storey);
    const xs = [], ys = [];
    rms.forEach((r) => r.polygon.forEach(([x, y]) => { xs.push(x); ys.push(y); }));
    ov.assets.filter(onStorey).forEach((a) => { xs.push(a.plan[0]); ys.push(a.plan[1]); });
    if (path) path.plan.forEach(([x, y]) => { xs.push(x); ys.push(y); });
    (design ? design.points(storey) : []).forEach(([x, y]) => { xs.push(x); ys.push(y); });
    if (!xs.length) { xs.push(0, 1); ys.push(0, 1); }
    const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
    const span = Math.max(x1 - x0, y1 - y0, 1), pad = span * .06, r = Math.max(span / 90, 0.05);
    svg.setAttribute("viewBox", `${x0 - pad} ${-y1 - pad} ${x1 - x0 + 2 * pad} ${y1 - y0 + 2 * pad}`);
    const k = span / 20; // label and stroke scale
    let s = `<g style="--k:${k}">`;
    s += rms.map((r) => { const [cx, cy] = labelPoint(r.polygon), title = roomTitle(r);
      return `<polygon class="room" style="stroke-width:${.04 * k}" points="${r.polygon.map(([x, y]) => `${x},${-y}`).join(" ")}"><title>${esc(title)}</title></polygon><text class="room-label" data-room="${esc(r.id)}" style="font-size:${.4 * k}px" x="${cx}" y="${-cy}" text-anchor="middle"><tspan x="${cx}">${esc(r.name)}</tspan>${r.area_m2 != null ? `<tspan x="${cx}" dy="1.15em">${(+r.area_m2).toFixed(1)} m²</tspan>` : ""}</text>`; }).join("");
    s += scaleBar(x0 - pad, -y0 + pad, span, k);
    if (path && path.plan.length > 1) s += `<polyline class="path" style="stroke-width:${.05 * k};stroke-dasharray:${.15 * k} ${.1 * k}" points="${path.plan.map(([x, y]) => `${x},${-y}`).join(" ")}"><title>camera path</title></polyline>`;
    if (design) s += design.svg(storey, r, k); // under the asset markers
    const placed = spreadMarkers(pts, r);
    s += placed.filter((m) => m.moved).map((m) => `<line class="leader" x1="${m.a.plan[0]}" y1="${-m.a.plan[1]}" x2="${m.x}" y2="${-m.y}" style="stroke-width:${.02 * k}"/><circle class="true-pos" cx="${m.a.plan[0]}" cy="${-m.a.plan[1]}" r="${r * .3}"/>`).join("");
    s += placed.map(({ a, x, y, moved }) => { const st = style(a.label);
      const attrs = `class="marker${a.id === selected ? " selected" : ""}" data-id="${a.id}" data-x="${x.toFixed(3)}" data-y="${y.toFixed(3)}"${moved ? ' data-spread="1"' : ""}`;
      return `${glyph(st, x, -y, r, attrs, (a.id === selected ? .09 : .02) * k)}><title>#${a.id} ${esc(a.label)} ${a.confidence.toFixed(2)}${moved ? " (spread from a crowd: the line leads to where it is)" : ""}</title></${shapeTag(st.shape)}>${st.fill === "dot" ? `<circle class="glyph-dot" cx="${x}" cy="${-y}" r="${r * .38}" fill="#fff" pointer-events="none"/>` : ""}`; }).join("");
    const sp = selected != null ? placed.find((m) => m.a.id === selected) : null;
    if (sp) s += `<circle class="halo" cx="${sp.x}" cy="${-sp.y}" r="${r * 2.4}" style="stroke-width:${.08 * k}"/>`;
    svg.innerHTML = s + "</g>";
    if (corr) corr.decorate(svg); // the assets picked to merge
    svg.setAttribute("aria-label", `Floor plan: rooms, assets by class and the camera path${design ? design.summary(storey) : ""}`);
  };
  const apply = () => {
    const shown = visible(), ids = new Set(shown.map((a) => a.id));
    rowsById.forEach((tr, id) => { tr.hidden = !ids.has(id); });
    document.getElementById("f-count").textContent = `${shown.length} of ${ov.assets.length} shown`;
    document.getElementById("f-conf-v").textContent = (+document.getElementById("f-conf").value).toFixed(2);
    drawPlan(shown);
    if (view3d) view3d.setVisible(ids);
  };
  const select = (id, scroll) => {
    if (selected != null && rowsById.get(selected)) rowsById.get(selected).setAttribute("aria-selected", "false");
    selected = id;
    const tr = rowsById.get(id);
    if (tr) { tr.setAttribute("aria-selected", "true"); if (scroll) tr.scrollIntoView({ block: "nearest" }); }
    const a = assetsById.get(id);
    if (a && a.storey && storeys.length > 1 && a.storey !== storey) { storey = a.storey; document.getElementById("f-storey").value = storey; }
    drawPlan(visible());
    if (view3d) view3d.select(id);
  };
  ["f-class", "f-room", "f-conf", "f-text"].forEach((id) => ["input", "change"].forEach((ev) => document.getElementById(id).addEventListener(ev, apply)));
  document.getElementById("f-storey")?.addEventListener("change", (e) => { storey = e.target.value; apply(); });
  document.getElementById("plan").addEventListener("click", (ev) => {
    if (design?.click(ev.target)) return;
    const m = ev.target.closest("[data-id]"); if (m && !corr?.pick(ev, +m.dataset.id)) select(+m.dataset.id, true);
  });
  const tbody = document.querySelector("#assets tbody");
  tbody.addEventListener("click", (ev) => { if (ev.target.closest("a")) return; const tr = ev.target.closest("tr"); if (tr && !corr?.pick(ev, +tr.dataset.id)) select(+tr.dataset.id, false); });
  tbody.addEventListener("focusin", (ev) => { const tr = ev.target.closest("tr"); if (tr && +tr.dataset.id !== selected) select(+tr.dataset.id, false); });
  tbody.addEventListener("keydown", (ev) => {
    const tr = ev.target.closest("tr"); if (!tr) return;
    if (ev.key === "Enter" && ev.target === tr) location.hash = `#/scans/${scanId}/assets/${tr.dataset.id}`;
    if (ev.key === " " && ev.target === tr && corr) { ev.preventDefault(); corr.toggle(+tr.dataset.id); } // pick to merge
    if (ev.key === "ArrowDown" || ev.key === "ArrowUp") {
      ev.preventDefault();
      let n = ev.key === "ArrowDown" ? tr.nextElementSibling : tr.previousElementSibling;
      while (n && n.hidden) n = ev.key === "ArrowDown" ? n.nextElementSibling : n.previousElementSibling;
      if (n) n.focus();
    }
  });
  const show3d = async (on) => {
    document.getElementById("tab-plan").setAttribute("aria-pressed", String(!on));
    document.getElementById("tab-3d").setAttribute("aria-pressed", String(on));
    document.getElementById("plan-pane").hidden = on; document.getElementById("3d-pane").hidden = !on;
    document.getElementById("design-host").hidden = on || !ov.job_id; // a layer of the floor plan
    history.replaceState(null, "", `#/scans/${scanId}${on ? "?view=3d" : ""}`);
    const onScreen = () => document.getElementById("3d-pane").scrollIntoView({ block: "nearest" }); // the whole view
    if (on && view3d) onScreen();
    if (on && !view3d) {
      view3d = new View3D(document.getElementById("view3d-host"), { api, scanId, assets: ov.assets, style, hasScene: scan.has_reconstruction, onSelect: (id) => select(id, true), focus: selected,
        open: (id) => { location.hash = `#/scans/${scanId}/assets/${id}`; } });
      const started = view3d.start(); // lays out the view at once, then reads the points
      onScreen();
      await started;
      view3d.setVisible(new Set(visible().map((a) => a.id)));
      if (selected != null) view3d.select(selected);
    }
  };
  document.getElementById("tab-plan").addEventListener("click", () => show3d(false));
  document.getElementById("tab-3d").addEventListener("click", () => show3d(true));
  latest.then((j) => { job = j; const b = document.getElementById("job-body"); if (b) b.innerHTML = jobCard(j, scan); }).catch(() => {});
  document.getElementById("job-body").addEventListener("click", async (ev) => {
    if (!ev.target.closest("[data-testid=resume-job]")) return;
    openJobDialog(scan, job, (nj) => { job = nj; document.getElementById("job-body").innerHTML = jobCard(nj, scan); });
  });
  document.querySelector(".downloads").addEventListener("click", async (ev) => {
    const b = ev.target.closest("button[data-export]"); if (!b) return;
    const msg = document.getElementById("dl-msg"); msg.textContent = `Preparing ${b.textContent}…`;
    try {
      const r = await api(b.dataset.export === "result" ? `/v1/scans/${scanId}/result` : `/v1/scans/${scanId}/exports/${b.dataset.export}`, { raw: true });
      const cd = r.headers.get("Content-Disposition") || "";
      const name = decodeURIComponent((cd.match(/filename\*=UTF-8''([^;]+)/i) || [])[1] || "") || (cd.match(/filename="([^"]+)"/) || [])[1] || `${scan.name}-${b.dataset.export}`;
      const a = document.createElement("a"); a.href = URL.createObjectURL(await r.blob()); a.download = name; document.body.append(a); a.click(); a.remove();
      msg.textContent = `Downloaded ${name}`;
    } catch (e) { msg.innerHTML = `<span class="error">${esc(b.textContent)}: ${esc(e.message)}</span>`; }
  });
  apply();
  design = new DesignLayer(document.getElementById("design-host"), { api, scanId, jobId: ov.job_id, assets: ov.assets, storeys: ov.storeys,
    onSelectAsset: (id) => select(id, true), redraw: () => drawPlan(visible()), storey: () => storey,
    setStorey: (st) => { storey = st; const f = document.getElementById("f-storey"); if (f) f.value = st; drawPlan(visible()); } });
  if (ov.job_id) design.start(!!ov.has_design_check); else document.getElementById("design-host").hidden = true;
  if (ov.job_id && offersCorrections(scan)) {
    corr = scanCorrections({ api, scanId, ov, mergeHost: document.getElementById("merge-card"), editsHost: document.getElementById("edits-card"),
      selected: () => selected, redraw: () => drawPlan(visible()), reload: route });
  }
  performance.mark("scan-painted");
  document.body.dataset.scanPaintMs = String(Math.round(performance.now() - t0));
  const asked = Number(params.get("asset")); // ?asset=N: that asset selected (the 3D view starts looking at it)
  if (assetsById.has(asked)) select(asked, true);
  if (tab === "3d") show3d(true);
  if (ov.job_id) checksKnown.set(`${scanId}:${ov.job_id}`, !!ov.has_checks);
  const rerun = (body, what) => submitJob(scan, body).then((nj) => { job = nj; document.getElementById("job-body").innerHTML = jobCard(nj, scan); toast(`Job ${nj.id.slice(0, 8)} started: ${what}`); return nj; });
  if (ov.has_checks) checksOf(scanId, ov.job_id).then((c) => { if (c) { showScanChecks(c); markMissingClasses(c); checksEdited(c, document.getElementById("checks-body"), rerun); } }).catch(() => {});
  if (scan.has_reconstruction) optional(api(`/v1/scans/${scanId}/camera-path`)).then((p) => { if (p) { path = p; drawPlan(visible()); } }).catch(() => {});
}

// The scan's checks in short: per rule its status and how many items failed (or could not be decided).
function showScanChecks(c) {
  const card = document.getElementById("checks-card"), body = document.getElementById("checks-body");
  if (!card || !body) return;
  const rules = c.rules || [], failed = rules.filter((r) => r.status === "fail").length;
  const n = (r, k) => r.counts?.[k] ?? (r.items || []).filter((i) => i.status === k).length;
  body.innerHTML = `<p>${failed ? `${failed} of ${rules.length} rules fail` : `All ${rules.length} rules pass or cannot be decided`}; items: ${c.summary?.items?.fail ?? 0} fail, ${c.summary?.items?.cannot_decide ?? 0} cannot decide, ${c.summary?.items?.pass ?? 0} pass.</p>
    <table><caption class="sr">Inspection checks per rule</caption><thead><tr><th scope="col">Rule</th><th scope="col">Severity</th><th scope="col">Status</th><th scope="col">Failures</th><th scope="col">Cannot decide</th></tr></thead><tbody>${rules.map((r) => `<tr data-rule="${esc(r.id)}"><td><code>${esc(r.id)}</code>${r.description ? ` <span class="muted">${esc(r.description)}</span>` : ""}</td><td>${esc(r.severity || "—")}</td><td>${statusBadge(r.status)}</td><td>${n(r, "fail")}</td><td>${n(r, "cannot_decide")}</td></tr>`).join("")}</tbody></table>`;
  card.hidden = false;
}

// A class with no asset whose check fails: its count row is highlighted and names the rule.
function markMissingClasses(c) {
  (c.rules || []).filter((r) => r.status === "fail").forEach((r) => (r.applies_to || []).forEach((cls) => {
    const tr = [...document.querySelectorAll(".counts tr[data-class]")].find((t) => t.dataset.class === cls);
    if (!tr || tr.dataset.count !== "0") return;
    tr.classList.add("zero-fail");
    tr.cells[0].insertAdjacentHTML("beforeend", `<div class="error" data-rule="${esc(r.id)}">none found; check <code>${esc(r.id)}</code> fails</div>`);
  }));
}

// -- an asset ---------------------------------------------------------------------------------------------------
function drawSighting(canvas, img, bbox, label) {
  canvas.width = img.naturalWidth; canvas.height = img.naturalHeight;
  const g = canvas.getContext("2d"); g.drawImage(img, 0, 0); canvas.dataset.drawn = "1";
  const [x, y, w, h] = bbox, lw = Math.max(2, img.naturalWidth / 160);
  g.lineWidth = lw; g.strokeStyle = "#ffeb3b"; g.strokeRect(x, y, w, h);
  g.lineWidth = lw / 2; g.strokeStyle = "#000"; g.strokeRect(x - lw, y - lw, w + 2 * lw, h + 2 * lw);
}

// The asset's change since the baseline (the latest comparison's class and the baseline's asset
// id on the asset detail); for a moved asset, how far, from that comparison's change record.
async function displacement(scanId, jobId, oid) {
  const list = await optional(api(`/v1/scans/${scanId}/comparisons`));
  const c = (list?.items || []).find((x) => x.result_job_id === jobId && x.status === "succeeded");
  if (!c) return null;
  const full = await optional(api(`/v1/scans/${scanId}/comparisons/${c.id}?change=moved`));
  const r = (full?.changes || []).find((x) => x.new_id === oid);
  return r && Array.isArray(r.displacement_m) ? Math.hypot(...r.displacement_m) : null;
}

function changeText(a, moved) {
  const base = a.baseline_asset_id != null ? ` since baseline asset ${esc(a.baseline_asset_id)}` : " since the baseline";
  switch (a.change) {
    case "moved": return `moved${moved != null ? ` ${moved.toFixed(2)} m` : ""}${base}`;
    case "unchanged": return `unchanged${base}`;
    case "relabelled": return `relabelled${base}`;
    case "added": return "added since the baseline (no baseline asset matches it)";
    case undefined: case null: return '<span class="muted">no baseline comparison for this asset</span>';
    default: return `${esc(a.change)}${base}`;
  }
}

// The check results that name the asset: one row per item (a rule can name it more than once).
function assetChecks(checks, oid) {
  if (!checks) return '<p class="muted">No inspection checks for this scan\'s result.</p>';
  const rows = [];
  (checks.rules || []).forEach((r) => (r.items || []).forEach((it) => { if ((it.assets || []).includes(oid)) rows.push([r, it]); }));
  (checks.rules || []).forEach((r) => { if ((r.unconfirmed || []).includes(oid) && !rows.some(([q]) => q === r)) rows.push([r, { status: "unconfirmed", reason: "an unconfirmed detection (below the checks' minimum confidence): no finding rests on it" }]); });
  if (!rows.length) return '<p class="muted">No inspection checks involve this asset.</p>';
  return `<table class="cards"><caption class="sr">Inspection check results that involve this asset</caption><thead><tr><th scope="col">Rule</th><th scope="col">Status</th><th scope="col">Measured</th><th scope="col">Limit</th><th scope="col">Severity</th><th scope="col">Reason</th></tr></thead><tbody>${rows.map(([r, it]) => `<tr data-rule="${esc(r.id)}" data-status="${esc(it.status)}">
    <td data-label="Rule"><code>${esc(r.id)}</code>${r.description ? `<div class="muted">${esc(r.description)}</div>` : ""}${r.source?.standard ? `<div class="muted">${esc(r.source.standard)}${r.source.clause ? ` ${esc(r.source.clause)}` : ""}</div>` : ""}</td>
    <td data-label="Status">${statusBadge(it.status)}</td><td data-label="Measured">${esc(fmtPairs(it.measured)) || "—"}</td><td data-label="Limit">${esc(fmtPairs(it.limit)) || "—"}</td>
    <td data-label="Severity">${esc(r.severity || "—")}</td><td data-label="Reason">${esc(it.reason || "")}</td></tr>`).join("")}</tbody></table>`;
}

async function renderAsset(scanId, oid) {
  performance.mark("asset-start");
  const main = $main();
  main.innerHTML = `<p class="muted">Loading asset ${oid}…</p>`;
  // in parallel: the first page of sightings and, unless known, whether the current result has checks
  const firstSightings = optional(api(`/v1/scans/${scanId}/assets/${oid}/sightings?offset=0&limit=${SIGHTING_PAGE}`)).catch(() => null);
  const known = [...checksKnown.keys()].some((k) => k.startsWith(`${scanId}:`));
  const current = known ? Promise.resolve(null) : optional(api(`/v1/scans/${scanId}/overview`)).catch(() => null);
  const currentChecks = current.then((o) => o?.has_checks ? checksOf(scanId, o.job_id) : null).catch(() => null); // the current result's
  const [scan, a, ov] = await Promise.all([api(`/v1/scans/${scanId}`), api(`/v1/scans/${scanId}/assets/${oid}`), current]);
  if (ov && ov.job_id) checksKnown.set(`${scanId}:${ov.job_id}`, !!ov.has_checks);
  const job = `job=${a.job_id}`;
  const [evidence, rooms, checks, moved] = await Promise.all([
    a.evidence_url ? optional(api(`/v1/scans/${scanId}/assets/${oid}/evidence?${job}`)) : null,
    a.room ? optional(api(`/v1/scans/${scanId}/rooms/${encodeURIComponent(a.room)}?${job}`)) : null,
    ov && ov.job_id === a.job_id ? currentChecks : hasChecks(scanId, a.job_id).then((y) => y ? checksOf(scanId, a.job_id) : null),
    a.change === "moved" ? displacement(scanId, a.job_id, oid) : null]);
  const ob = a.obox, d = (v) => `${v.toFixed(2)} m`;
  const dims = ob ? `${d(ob.size[0])} × ${d(ob.size[1])} × ${d(ob.size[2])} (length × width × height), yaw ${ob.yaw_deg.toFixed(1)}°`
    : `${d(a.box.max[0] - a.box.min[0])} × ${d(a.box.max[1] - a.box.min[1])} × ${d(a.box.max[2] - a.box.min[2])} (axis-aligned box, scan frame)`;
  // the register's evidence sightings where it has them, else the asset's own (as GET …/sightings pages them)
  const sightings = evidence?.sightings?.length ? evidence.sightings : a.views;
  const scores = Object.entries(a.label_scores || {}).sort((p, q) => q[1] - p[1]);
  main.innerHTML = `
  <nav aria-label="Breadcrumb"><a href="#/">Scans</a> › <a href="#/scans/${esc(scanId)}">${esc(scan.name)}</a> › asset ${oid}</nav>
  <article class="card" data-testid="asset-detail" aria-labelledby="asset-h">
    <h1 id="asset-h">Asset ${oid}: ${esc(a.label)}${a.deleted ? " (deleted)" : ""}${a.edited ? ' <span class="badge">edited</span>' : ""}</h1>
    <dl class="facts">
      <dt>Class</dt><dd>${esc(a.label)}</dd>
      <dt>Confidence</dt><dd>${a.confidence.toFixed(3)} <span class="muted" data-testid="score-aggregate">(score aggregate ${(+(a.score_aggregate ?? 0)).toFixed(2)} over ${a.n_masks} masks)</span>${scores.length > 1 ? ` <span class="muted" title="${esc(VOTES_HELP)}">(votes: ${scores.map(([l, s]) => `${esc(l)} ${(+s).toFixed(2)}`).join(", ")})</span>` : ""}
        <div class="muted hint" data-testid="confidence-help">${esc(CONFIDENCE_HELP)}${scores.length > 1 ? ` ${esc(VOTES_HELP)}` : ""}</div></dd>
      <dt>Storey</dt><dd>${esc(a.storey || "—")}</dd>
      <dt>Room</dt><dd>${a.room ? `${esc(rooms?.name || a.room)} <span class="muted">(${esc(a.room)})</span>` : (a.obox ? "not in a room" : '<span class="muted">no register yet</span>')}</dd>
      <dt>Dimensions</dt><dd>${dims}</dd>
      <dt>Centre</dt><dd>${(a.building_center || a.center).map((v) => v.toFixed(2)).join(", ")} <span class="muted">${a.building_center ? "(building frame, m)" : "(scan frame)"}</span></dd>
      <dt>Id across re-scans</dt><dd>${a.global_id ? `<code>${esc(a.global_id)}</code>` : '<span class="muted">none yet (the register gives one)</span>'}</dd>
      <dt>Masks, Gaussians</dt><dd>${a.n_masks}, ${a.n_gaussians}</dd>
      ${Object.keys(a.attributes || {}).length ? `<dt>Attributes</dt><dd data-testid="asset-attributes">${Object.entries(a.attributes).map(([k, v]) => `${esc(k)}: ${esc(v)}`).join("; ")}</dd>` : ""}
    </dl>
    <section id="corrections" data-testid="asset-edit" aria-labelledby="corr-h" hidden></section>
    <section data-testid="asset-change" aria-labelledby="change-h"><h2 id="change-h">Change since baseline</h2>
      <p>${changeText(a, moved)}</p></section>
    <section data-testid="asset-checks" aria-labelledby="checks-h"><h2 id="checks-h">Inspection checks</h2>
      ${assetChecks(checks, oid)}</section>
    <h2>Evidence</h2>
    <div class="crops" id="crops">${evidence?.best_view?.crop_url ? `<figure><img id="crop" alt="Evidence crop of asset ${oid} (${esc(a.label)}) from view ${esc(evidence.best_view.view)}"><figcaption>best view ${esc(evidence.best_view.view)}, score ${evidence.best_view.score.toFixed(2)}</figcaption></figure>` : ""}
      ${a.thumbnail_url && !evidence?.best_view?.crop_url ? `<figure><img id="thumb" alt="Thumbnail of asset ${oid}"><figcaption>thumbnail</figcaption></figure>` : ""}</div>
    <h2>Sightings (${sightings.length})</h2>
    <div class="crops" id="sightings">${sightings.map((s, i) => `<figure data-page="${Math.floor(i / SIGHTING_PAGE)}" data-view="${esc(s.view)}" data-bbox="${esc(JSON.stringify(s.bbox))}"><canvas id="s-${i}" role="img" aria-label="View ${esc(s.view)} with the asset's box drawn"></canvas><figcaption>${esc(s.view)} · box ${s.bbox.map((v) => Math.round(v)).join(", ")}${s.score != null ? ` · score ${(+s.score).toFixed(2)}` : ""}</figcaption></figure>`).join("") || '<p class="muted">No sightings recorded.</p>'}</div>
    ${evidence?.source_frame ? `<p class="muted">Source 360° frame ${esc(evidence.source_frame.frame)}${evidence.source_frame.time_s != null ? ` at ${evidence.source_frame.time_s.toFixed(1)} s` : ""}.</p>` : ""}
    <p><a href="#/scans/${esc(scanId)}">Back to the scan</a> · <a href="#/scans/${esc(scanId)}?view=3d&amp;asset=${oid}">Show in 3D</a></p>
  </article>`;
  if (evidence?.best_view?.crop_url) { const u = new URL(evidence.best_view.crop_url); blobUrl(u.pathname + u.search).then((b) => { document.getElementById("crop").src = b; }).catch(() => {}); }
  if (a.thumbnail_url && !evidence?.best_view?.crop_url) { const u = new URL(a.thumbnail_url); blobUrl(u.pathname + u.search).then((b) => { document.getElementById("thumb").src = b; }).catch(() => {}); }
  if (sightings.length) drawSightings(scanId, a, oid, sightings.length, firstSightings);
  if (offersCorrections(a)) assetCorrections(document.getElementById("corrections"), { api, scanId, oid, classes: scan.classes, reload: route, figures: [...document.querySelectorAll("#sightings figure[data-view]")] });
}

// Every sighting, a page of crops per request (GET …/assets/{oid}/sightings): the first page at
// once, the others as their frames come near the viewport.
const SIGHTING_PAGE = 12;
function drawSightings(scanId, a, oid, count, first) {
  const host = document.getElementById("sightings"), pages = new Map();
  const load = (page) => {
    if (pages.has(page)) return pages.get(page);
    const url = `/v1/scans/${scanId}/assets/${oid}/sightings?job=${a.job_id}&offset=${page * SIGHTING_PAGE}&limit=${SIGHTING_PAGE}`;
    const got = page === 0 ? first.then((r) => r && r.job_id === a.job_id ? r : api(url)) : api(url);
    const p = got.then((r) => Promise.all(r.items.map((it) => drawCrop(it, a.label)))).catch((e) => {
        if (e.status !== 401) host.querySelectorAll(`[data-page="${page}"] figcaption`).forEach((c) => { c.append(" · the crop could not be loaded"); });
      });
    pages.set(page, p); return p;
  };
  load(0).then(() => { performance.mark("sightings-first"); host.dataset.firstMs = String(Math.round(performance.now())); });
  if (count <= SIGHTING_PAGE) return;
  const seen = new IntersectionObserver((entries) => entries.forEach((e) => {
    if (e.isIntersecting) { seen.unobserve(e.target); load(+e.target.dataset.page); }
  }), { rootMargin: "300px" });
  host.querySelectorAll("figure[data-page]").forEach((f) => { if (+f.dataset.page > 0) seen.observe(f); });
}

function drawCrop(it, label) {
  const c = document.getElementById(`s-${it.index}`); if (!c) return null;
  if (!it.image) { c.replaceWith(Object.assign(document.createElement("p"), { className: "muted", textContent: "no image stored for this view" })); return null; }
  const img = new Image();
  return img.decode ? (img.src = it.image, img.decode().then(() => drawSighting(c, img, it.box, label)))
    : new Promise((ok) => { img.onload = () => { drawSighting(c, img, it.box, label); ok(); }; img.src = it.image; });
}

// -- start ------------------------------------------------------------------------------------------------------
document.getElementById("sign-out").addEventListener("click", () => signOut("Signed out."));
window.addEventListener("hashchange", route);
route();
