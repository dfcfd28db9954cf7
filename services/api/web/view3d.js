// The scan in 3D (docs/web.md): the Gaussian centres as a point cloud with the asset boxes (a 2D
// canvas: works without WebGL), or the splat itself through the vendored gsplat.js (WebGL2) under
// the same boxes. One camera for both: it starts at the capture camera that saw the selected
// asset best, looking at it, or fitted to the scan. Boxes are depth-tested against the Gaussian
// centres (an edge behind a wall is not drawn) and labelled without overlaps. The world's up is
// the axis the cameras vary least along, or where that is open the views' image-up (GET
// …/camera-path). The splat loads in two passes (GET …/splat?part=preview, a decimated first
// pass, then part=full) and is drawn by splat-painter.js, in a worker where the browser allows
// (the page keeps answering however long a frame takes), only when the camera or the data changed.
const GSPLAT = "/web/vendor/gsplat/gsplat-1.2.9.es.js";
const EDGES = [[0, 1], [1, 3], [3, 2], [2, 0], [4, 5], [5, 7], [7, 6], [6, 4], [0, 4], [1, 5], [2, 6], [3, 7]];
const CELL = 5; // px: the depth buffer's cell
const MAX_LABELS = 60;
const PAINTER = "/web/splat-painter.js";
const PREVIEW_WAIT_MS = 30000; // the most the rest of the splat waits for the first pass's picture
const cross = (p, q) => [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]];
const norm = (p) => { const n = Math.hypot(...p) || 1; return p.map((v) => v / n); };

export function hasWebGL2() {
  try { return !!document.createElement("canvas").getContext("webgl2"); } catch { return false; }
}

const corners = ([x0, y0, z0, x1, y1, z1]) => [[x0, y0, z0], [x1, y0, z0], [x0, y1, z0], [x1, y1, z0], [x0, y0, z1], [x1, y0, z1], [x0, y1, z1], [x1, y1, z1]];
const overlaps = (a, b, m = 2) => a[0] < b[2] + m && b[0] < a[2] + m && a[1] < b[3] + m && b[1] < a[3] + m;

export class View3D {
  constructor(host, { api, scanId, assets, style, onSelect, open, hasScene, focus = null }) {
    Object.assign(this, { host, api, scanId, assets, style, onSelect, open, hasScene });
    this.visible = new Set(assets.map((a) => a.id));
    this.selected = focus;
    this.yaw = 0.6; this.pitch = 0.5; this.dist = 10; this.target = [0, 0, 0]; this.up = 2; this.upSign = 1;
    this.points = null; this.cams = null; this.mode = "points"; this.gs = null;
  }

  async start() {
    const webgl = hasWebGL2();
    this.host.innerHTML = `
      <div class="row" role="group" aria-label="3D renderer">
        <button type="button" data-mode="points" aria-pressed="true">Points and boxes</button>
        <button type="button" data-mode="splat" aria-pressed="false" ${webgl ? "" : "disabled"}>Splat (WebGL)</button>
        <button type="button" data-testid="view-focus" disabled>Look at the selected asset</button>
        <span class="muted">${webgl ? "" : "This browser has no WebGL: showing the Gaussian centres as points."}</span>
      </div>
      <div class="view3d" data-testid="view-3d" data-mode="points">
        <canvas class="pts" tabindex="0" aria-label="3D view with asset boxes: drag or arrow keys to orbit, wheel or +/- to zoom, click a box to select it, Enter opens the selected asset"></canvas>
        <div class="hud" aria-live="polite"></div>
      </div>`;
    this.box = this.host.querySelector(".view3d");
    this.canvas = this.host.querySelector("canvas.pts");
    this.hud = this.host.querySelector(".hud");
    this.focusButton = this.host.querySelector("[data-testid=view-focus]");
    this.host.querySelector("[role=group]").addEventListener("click", (ev) => {
      const b = ev.target.closest("button"); if (!b || b.disabled) return;
      if (b.dataset.mode) this.setMode(b.dataset.mode);
      else if (b === this.focusButton && this.selected != null) this.lookAt(this.selected).then(() => this.changed());
    });
    this.bindControls();
    const [pts, cams] = this.hasScene ? await Promise.all([
      this.api(`/v1/scans/${this.scanId}/points?limit=40000`).catch(() => null),
      this.api(`/v1/scans/${this.scanId}/camera-path`).catch(() => null)]) : [null, null];
    if (!this.hasScene) this.host.querySelector("[data-mode=splat]").disabled = true;
    this.points = pts; this.cams = cams;
    if (cams) this.up = this.upAxis(cams.world, cams.up);
    if (Math.abs(cams?.up?.[this.up] ?? 0) > 0.5) this.upSign = Math.sign(cams.up[this.up]); // e.g. SfM's y down
    this.fit();
    if (this.selected != null) await this.lookAt(this.selected);
    this.draw();
    this.box.dataset.ready = "1";
    this.status = `${pts ? `${pts.count.toLocaleString()} of ${pts.total.toLocaleString()} Gaussian centres` : "no Gaussians"} · ${this.assets.length} boxes`;
    this.hud.textContent = this.status;
  }

  // The world's up axis: the one the capture's cameras vary least along (a walk or a flight keeps
  // about one height); where their centres leave it open (they lie on a line, or there is one),
  // of those axes the one the views' image-up axes point along (an upright capture).
  upAxis(world, viewsUp) {
    const span = [0, 1, 2].map((k) => (world.length ? Math.max(...world.map((c) => c[k])) - Math.min(...world.map((c) => c[k])) : 0));
    const low = Math.min(...span), open = [0, 1, 2].filter((k) => span[k] <= low + 0.2 * Math.max(...span));
    const along = (k) => Math.abs(viewsUp?.[k] ?? 0);
    if (open.length > 1 && open.some((k) => along(k) > 0.5)) return open.reduce((p, q) => (along(q) > along(p) ? q : p));
    return world.length > 1 ? span.indexOf(low) : this.up;
  }

  // the whole scan in view: the boxes of the assets and the capture (else the Gaussians), seen from above at an angle
  fit() {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    const add = (x, y, z) => { const p = [x, y, z]; for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); } };
    this.assets.forEach((a) => { add(a.box[0], a.box[1], a.box[2]); add(a.box[3], a.box[4], a.box[5]); });
    if (this.points && !this.assets.length) { const p = this.points.positions; for (let i = 0; i < p.length; i += 3) add(p[i], p[i + 1], p[i + 2]); }
    if (this.cams) this.cams.world.forEach((c) => add(...c));
    if (!isFinite(lo[0])) { lo.fill(-1); hi.fill(1); }
    this.target = lo.map((v, k) => (v + hi[k]) / 2);
    const radius = Math.hypot(...hi.map((v, k) => v - lo[k])) / 2;
    this.dist = Math.max(1, radius / Math.sin(Math.atan(1 / 1.8))); // the focal length is 0.9 × the shorter side
    this.yaw = 0.6; this.pitch = 0.75;
  }

  // Start at the capture camera that saw asset `id` best (its highest-scored sighting), looking at
  // the asset; without a sighting or a camera path, orbit the asset from a few box sizes away.
  async lookAt(id) {
    const a = this.assets.find((x) => x.id === id); if (!a) return;
    const c = [0, 1, 2].map((k) => (a.box[k] + a.box[k + 3]) / 2);
    const diag = Math.hypot(a.box[3] - a.box[0], a.box[4] - a.box[1], a.box[5] - a.box[2]);
    let eye = null;
    if (this.cams && this.cams.views) {
      const detail = await this.api(`/v1/scans/${this.scanId}/assets/${id}`).catch(() => null);
      const best = (detail?.views || []).slice().sort((p, q) => (q.score ?? 0) - (p.score ?? 0))[0];
      const k = best ? this.cams.views.indexOf(best.view) : -1;
      if (k >= 0) eye = this.cams.world[k];
    }
    this.target = c;
    let d = eye ? eye.map((v, k) => v - c[k]) : null;
    if (!d || Math.hypot(...d) < 1e-3) { this.yaw = 0.6; this.pitch = 0.5; this.dist = Math.max(1.5, 3 * diag); return; }
    const u = this.up, A = (u + 1) % 3, B = (u + 2) % 3, n = Math.hypot(...d);
    d = d.map((v) => v / n);
    this.dist = Math.max(n, 1.2 * diag, 0.3);
    this.pitch = Math.asin(Math.max(-1, Math.min(1, this.upSign * d[u]))); this.yaw = Math.atan2(d[B], d[A]);
  }

  // world → camera basis (orbit around target; `up` the world's up axis, `upSign` which way along it is up)
  basis() {
    const u = this.up, a = (u + 1) % 3, b = (u + 2) % 3;
    const dir = [0, 0, 0];
    dir[a] = Math.cos(this.pitch) * Math.cos(this.yaw); dir[b] = Math.cos(this.pitch) * Math.sin(this.yaw); dir[u] = this.upSign * Math.sin(this.pitch);
    const eye = this.target.map((t, k) => t + this.dist * dir[k]);
    const f = dir.map((v) => -v);
    const worldUp = [0, 0, 0]; worldUp[u] = this.upSign;
    const r = norm(cross(f, worldUp)), up = cross(r, f);
    return { eye, f, r, up };
  }

  size() { const c = this.canvas; return [c.clientWidth || 600, c.clientHeight || 400]; }
  focal(W, H) { return 0.9 * Math.min(W, H); }

  project(B, W, H, x, y, z) {
    const d = [x - B.eye[0], y - B.eye[1], z - B.eye[2]];
    const zc = d[0] * B.f[0] + d[1] * B.f[1] + d[2] * B.f[2];
    if (zc <= 0.05) return null;
    const s = this.focal(W, H) / zc;
    return [W / 2 + s * (d[0] * B.r[0] + d[1] * B.r[1] + d[2] * B.r[2]), H / 2 - s * (d[0] * B.up[0] + d[1] * B.up[1] + d[2] * B.up[2]), zc];
  }

  // The nearest Gaussian centre per screen cell, closed over its neighbours: what hides a box edge
  // behind it. The points of a wall are a few pixels apart, so some of its cells hold none of
  // them, or only something farther behind (the hidden box's own Gaussians): a cell farther than
  // at least 5 of its 8 neighbours is a hole in a nearer surface and takes the depth of the fifth
  // nearest of them. Three times, to close where a row and a column of holes cross.
  depthBuffer(B, W, H, g) {
    const gw = Math.ceil(W / CELL), gh = Math.ceil(H / CELL), z = new Float32Array(gw * gh).fill(Infinity);
    if (!this.points) return { gw, gh, z };
    const p = this.points.positions, col = this.points.colors;
    for (let i = 0; i < p.length; i += 3) {
      const q = this.project(B, W, H, p[i], p[i + 1], p[i + 2]); if (!q) continue;
      if (g) { g.fillStyle = `rgb(${col[i]},${col[i + 1]},${col[i + 2]})`; g.fillRect(q[0], q[1], 1.6, 1.6); }
      const cx = Math.floor(q[0] / CELL), cy = Math.floor(q[1] / CELL);
      if (cx < 0 || cy < 0 || cx >= gw || cy >= gh) continue;
      const k = cy * gw + cx; if (q[2] < z[k]) z[k] = q[2];
    }
    const nb = new Float32Array(8);
    const close = (src) => {
      const out = new Float32Array(src.length);
      for (let y = 0; y < gh; y++) for (let x = 0; x < gw; x++) {
        let n = 0;
        for (let dy = -1; dy <= 1; dy++) for (let dx = -1; dx <= 1; dx++) {
          const xx = x + dx, yy = y + dy;
          if (!(dx || dy) || xx < 0 || yy < 0 || xx >= gw || yy >= gh) continue;
          let i = n++; const v = src[yy * gw + xx];
          while (i > 0 && nb[i - 1] > v) { nb[i] = nb[i - 1]; i--; } // kept sorted
          nb[i] = v;
        }
        const m = src[y * gw + x];
        out[y * gw + x] = n >= 5 && nb[4] < m ? nb[4] : m;
      }
      return out;
    };
    return { gw, gh, z: close(close(close(z))) };
  }

  draw() {
    const c = this.canvas, [W, H] = this.size(), dpr = window.devicePixelRatio || 1;
    if (c.width !== W * dpr || c.height !== H * dpr) { c.width = W * dpr; c.height = H * dpr; }
    const g = c.getContext("2d"); g.setTransform(dpr, 0, 0, dpr, 0, 0);
    const splat = this.mode === "splat";
    if (splat) g.clearRect(0, 0, W, H); else { g.fillStyle = "#15181c"; g.fillRect(0, 0, W, H); }
    const B = this.basis();
    const zb = this.depthBuffer(B, W, H, splat ? null : g);
    if (!splat && this.cams && this.cams.world.length > 1) {
      g.strokeStyle = "#c39bd3"; g.setLineDash([5, 4]); g.lineWidth = 1.2; g.beginPath();
      let first = true;
      for (const w of this.cams.world) { const q = this.project(B, W, H, ...w); if (!q) { first = true; continue; } first ? g.moveTo(q[0], q[1]) : g.lineTo(q[0], q[1]); first = false; }
      g.stroke(); g.setLineDash([]);
    }
    this.screen = [];
    let focusRect = null;
    for (const a of this.assets) {
      if (!this.visible.has(a.id)) continue;
      const cs = corners(a.box), qs = cs.map((p) => this.project(B, W, H, ...p));
      if (qs.some((q) => !q)) continue;
      const xs = qs.map((q) => q[0]), ys = qs.map((q) => q[1]);
      const rect = [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
      if (rect[2] < 0 || rect[3] < 0 || rect[0] > W || rect[1] > H) continue;
      const sel = a.id === this.selected;
      const shown = this.drawBox(g, B, W, H, zb, a, cs, sel);
      if (sel) focusRect = rect.map((v) => Math.round(v));
      if (shown > 0.2 || sel) this.screen.push({ id: a.id, rect, depth: Math.min(...qs.map((q) => q[2])), shown, label: a.label, conf: a.confidence });
    }
    this.placeLabels(g, W, H);
    this.box.dataset.hits = JSON.stringify(this.hits().slice(0, 50));
    this.box.dataset.camera = JSON.stringify({ eye: B.eye.map((v) => +v.toFixed(3)), target: this.target.map((v) => +v.toFixed(3)), f: B.f.map((v) => +v.toFixed(4)), focal: this.focal(W, H), width: W, height: H });
    if (focusRect) this.box.dataset.focusRect = JSON.stringify(focusRect); else delete this.box.dataset.focusRect;
    if (this.selected != null) this.box.dataset.selected = String(this.selected); else delete this.box.dataset.selected;
    if (this.focusButton) this.focusButton.disabled = this.selected == null;
  }

  // A box's edges, each sampled along its length: a sample behind the nearest Gaussian of its
  // screen cell by more than the box's own size is hidden (the asset's own Gaussians never hide
  // it). Hidden parts are left out, or dashed for the selected box. Returns the visible share.
  drawBox(g, B, W, H, zb, a, cs, sel) {
    const st = this.style(a.label), tol = Math.hypot(a.box[3] - a.box[0], a.box[4] - a.box[1], a.box[5] - a.box[2]) + 0.05;
    let seen = 0, total = 0;
    const hidden = [];
    g.strokeStyle = sel ? "#ffd54a" : st.color; g.lineWidth = sel ? 3 : 1.6; g.beginPath();
    for (const [i, j] of EDGES) {
      const p = cs[i], q = cs[j], a0 = this.project(B, W, H, ...p), a1 = this.project(B, W, H, ...q);
      const n = Math.max(2, Math.min(40, Math.ceil(Math.hypot(a1[0] - a0[0], a1[1] - a0[1]) / 6)));
      let prev = null;
      for (let s = 0; s <= n; s++) {
        const t = s / n, w = [0, 1, 2].map((k) => p[k] + t * (q[k] - p[k])), r = this.project(B, W, H, ...w);
        const cx = Math.floor(r[0] / CELL), cy = Math.floor(r[1] / CELL);
        const inside = cx >= 0 && cy >= 0 && cx < zb.gw && cy < zb.gh;
        const vis = !inside || r[2] <= zb.z[cy * zb.gw + cx] + tol;
        total++; if (vis) seen++;
        if (prev) { if (vis && prev.vis) { g.moveTo(prev.r[0], prev.r[1]); g.lineTo(r[0], r[1]); } else hidden.push([prev.r, r]); }
        prev = { r, vis };
      }
    }
    g.stroke();
    if (sel && hidden.length) {
      g.save(); g.setLineDash([4, 4]); g.lineWidth = 1.2; g.globalAlpha = 0.7; g.beginPath();
      hidden.forEach(([u, v]) => { g.moveTo(u[0], u[1]); g.lineTo(v[0], v[1]); }); g.stroke(); g.restore();
    }
    return total ? seen / total : 0;
  }

  // "#id class" above each shown box, the selected first, then the nearer: a label that would
  // overlap one already placed tries the box's other corners and is left out where none is free.
  placeLabels(g, W, H) {
    g.font = "12px system-ui, sans-serif"; g.textBaseline = "alphabetic";
    const order = this.screen.slice().sort((p, q) => (q.id === this.selected) - (p.id === this.selected) || p.depth - q.depth);
    const placed = [];
    for (const s of order) {
      if (placed.length >= MAX_LABELS) break;
      const sel = s.id === this.selected;
      const text = sel ? `#${s.id} ${s.label} ${s.conf.toFixed(2)}` : `#${s.id} ${s.label}`;
      const w = g.measureText(text).width + 8, h = 16, [x0, y0, x1, y1] = s.rect;
      const spots = [[x0, y0 - h - 2], [x0, y1 + 2], [x1 - w, y0 - h - 2], [x1 - w, y1 + 2], [x0 + 2, y0 + 2]];
      const spot = spots.map(([x, y]) => [Math.max(0, Math.min(W - w, x)), Math.max(0, Math.min(H - h, y))])
        .map(([x, y]) => [x, y, x + w, y + h]).find((r) => !placed.some((p) => overlaps(p.rect, r)));
      if (!spot) continue;
      placed.push({ id: s.id, rect: spot });
      g.fillStyle = sel ? "rgba(255,213,74,.92)" : "rgba(16,20,26,.78)"; g.fillRect(spot[0], spot[1], w, h);
      g.fillStyle = sel ? "#111" : "#f2f4f7"; g.fillText(text, spot[0] + 4, spot[1] + 12);
    }
    this.box.dataset.labels = JSON.stringify(placed.map((p) => ({ id: p.id, rect: p.rect.map((v) => Math.round(v)) })));
  }

  // the boxes' screen rectangles (CSS pixels), for picking and for the tests
  hits() { return (this.screen || []).map((s) => ({ id: s.id, x: (s.rect[0] + s.rect[2]) / 2, y: (s.rect[1] + s.rect[3]) / 2, shown: +s.shown.toFixed(2) })); }

  pick(x, y) {
    const hits = (this.screen || []).filter((s) => x >= s.rect[0] - 3 && x <= s.rect[2] + 3 && y >= s.rect[1] - 3 && y <= s.rect[3] + 3);
    hits.sort((p, q) => (p.rect[2] - p.rect[0]) * (p.rect[3] - p.rect[1]) - (q.rect[2] - q.rect[0]) * (q.rect[3] - q.rect[1]) || p.depth - q.depth);
    return hits.length ? hits[0].id : null;
  }

  // the camera moved or the boxes changed: the overlay now, the splat at the next frame
  changed() { this.draw(); if (this.gs) this.sendView(); }

  bindControls() {
    const c = this.canvas;
    let drag = null, moved = false;
    c.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; moved = false; c.setPointerCapture(e.pointerId); });
    c.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag[0], dy = e.clientY - drag[1];
      if (Math.abs(dx) + Math.abs(dy) > 2) moved = true;
      this.yaw -= this.upSign * dx * 0.01; this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + dy * 0.01)); drag = [e.clientX, e.clientY]; this.changed();
    });
    c.addEventListener("pointerup", (e) => {
      drag = null;
      if (moved) return;
      const r = c.getBoundingClientRect(), id = this.pick(e.clientX - r.left, e.clientY - r.top);
      if (id != null) { this.select(id); this.onSelect(id); }
    });
    c.addEventListener("dblclick", () => { if (this.selected != null) this.open(this.selected); });
    c.addEventListener("wheel", (e) => { e.preventDefault(); this.dist *= Math.exp(e.deltaY * 0.001); this.changed(); }, { passive: false });
    c.addEventListener("keydown", (e) => {
      const k = { ArrowLeft: () => { this.yaw += this.upSign * 0.1; }, ArrowRight: () => { this.yaw -= this.upSign * 0.1; }, ArrowUp: () => { this.pitch = Math.min(1.5, this.pitch + 0.1); },
        ArrowDown: () => { this.pitch = Math.max(-1.5, this.pitch - 0.1); }, "+": () => { this.dist *= 0.9; }, "=": () => { this.dist *= 0.9; }, "-": () => { this.dist *= 1.1; },
        Enter: () => { if (this.selected != null) this.open(this.selected); } }[e.key];
      if (k) { e.preventDefault(); k(); this.changed(); }
    });
    new ResizeObserver(() => this.changed()).observe(c);
  }

  setVisible(ids) { this.visible = ids; this.draw(); }
  select(id) { this.selected = id; this.draw(); }

  async setMode(mode) {
    this.mode = mode; this.box.dataset.mode = mode;
    this.host.querySelectorAll("button[data-mode]").forEach((b) => b.setAttribute("aria-pressed", String(b.dataset.mode === mode)));
    if (this.gs?.canvas) this.gs.canvas.hidden = mode !== "splat";
    this.draw();
    if (mode === "points") { this.hud.textContent = this.status || ""; return; }
    if (!this.gs) await this.startSplat(); else this.sendView();
  }

  // -- the splat -----------------------------------------------------------------------------------------------
  async fetchSplat(part, onProgress) {
    const r = await this.api(`/v1/scans/${this.scanId}/splat?part=${part}`, { raw: true });
    const total = +r.headers.get("Content-Length") || 0;
    let bytes;
    if (r.body && total) { // read in chunks, saying how far it got
      const out = new Uint8Array(total), reader = r.body.getReader();
      let at = 0;
      for (;;) { const { done, value } = await reader.read(); if (done) break; out.set(value, at); at += value.length; onProgress?.(at / total); }
      bytes = out.subarray(0, at);
    } else bytes = new Uint8Array(await r.arrayBuffer());
    return { bytes, total: +r.headers.get("X-Splat-Total") || 0 };
  }

  // The splat: drawn by splat-painter.js (openPainter). The first pass stays until it has been on
  // screen once (on a fast network the rest comes before that), then the rest.
  async startSplat() {
    const t0 = performance.now();
    performance.mark("splat-start");
    const gs = this.gs = { canvas: null, t0, send: null, pictured: {}, stage: null };
    const say = (t) => { if (this.mode === "splat" && !gs.failed) this.hud.textContent = t; };
    say("loading the splat: a first pass…");
    const [send, preview] = await Promise.all([this.openPainter(), this.fetchSplat("preview")]), shown = this.pictured("preview");
    gs.send = send;
    this.sendView();
    this.showPass("preview", preview.bytes);
    say(`first pass: ${(preview.bytes.length / 32).toLocaleString()} of ${preview.total.toLocaleString()} Gaussians; loading the rest…`);
    const full = await this.fetchSplat("full", (p) => say(`first pass loaded; loading the rest: ${Math.round(p * 100)}%`));
    await Promise.race([shown, new Promise((ok) => setTimeout(ok, PREVIEW_WAIT_MS))]);
    this.showPass("full", full.bytes);
    say(`splat: ${full.total.toLocaleString()} Gaussians (gsplat.js 1.2.9) · boxes depth-tested against the Gaussian centres`);
  }

  splatCanvas() {
    const canvas = document.createElement("canvas");
    canvas.className = "splat";
    canvas.setAttribute("aria-hidden", "true"); // the boxes and the controls are on the canvas above it
    canvas.hidden = this.mode !== "splat";
    this.box.prepend(canvas);
    return (this.gs.canvas = canvas);
  }

  // The painter, and how to tell it things: in a worker where the browser hands the canvas over
  // (the page keeps answering however long a frame takes), else (or where that worker cannot
  // draw) on the page.
  async openPainter() {
    const heard = (m) => this.painted(m);
    let canvas = this.splatCanvas();
    if (canvas.transferControlToOffscreen && typeof Worker === "function") {
      const worker = new Worker(PAINTER, { type: "module" }), off = canvas.transferControlToOffscreen();
      const ready = await new Promise((done) => {
        worker.onmessage = (e) => { if (e.data.ready || e.data.error) done(!!e.data.ready); };
        worker.onerror = (e) => { e.preventDefault(); done(false); };
        worker.postMessage({ canvas: off, gsplat: new URL(GSPLAT, location.href).href }, [off]);
      });
      if (ready) {
        worker.onmessage = (e) => heard(e.data);
        worker.onerror = (e) => heard({ error: e.message || "the splat's worker stopped" });
        const gone = new MutationObserver(() => { if (!this.box.isConnected) { worker.terminate(); gone.disconnect(); } });
        gone.observe(document.body, { childList: true, subtree: true }); // the page moved on: the worker and its sorter go
        return (m, transfer = []) => worker.postMessage(m, transfer);
      }
      worker.terminate(); canvas.remove(); canvas = this.splatCanvas();
    }
    const [{ SplatPainter }, SPLAT] = await Promise.all([import(PAINTER), import(GSPLAT)]);
    const painter = new SplatPainter(SPLAT, canvas, heard);
    return (m) => painter.handle(m);
  }

  showPass(stage, bytes) {
    const gs = this.gs, buf = bytes.byteOffset === 0 && bytes.byteLength === bytes.buffer.byteLength ? bytes.buffer : bytes.slice().buffer;
    gs.stage = stage;
    this.box.dataset.splatStage = stage; this.box.dataset.splatCount = String(bytes.byteLength / 32);
    gs.send({ stage, bytes: buf }, [buf]);
  }

  // the camera and the size, for the painter (CSS pixels)
  sendView() {
    const gs = this.gs, c = gs.canvas, W = c?.clientWidth, H = c?.clientHeight;
    if (!gs.send || !W || !H || this.mode !== "splat") return;
    const B = this.basis();
    gs.send({ view: { eye: B.eye, r: B.r, down: B.up.map((v) => -v), f: B.f, focal: this.focal(W, H), far: Math.max(100, 4 * this.dist), width: W, height: H } });
  }

  // a promise of the pass's first picture
  pictured(stage) {
    const p = this.gs.pictured;
    if (!p[stage]) { let done; p[stage] = { promise: new Promise((ok) => { done = ok; }), done }; }
    return p[stage].promise;
  }

  // what the painter says: a pass first on screen (when, how much of the view it fills), or that it cannot draw
  painted(m) {
    const gs = this.gs;
    if (m.error) { gs.failed = true; this.hud.textContent = `the splat cannot be drawn here (${m.error}); the points and boxes still can`; return; }
    if (!m.picture) return;
    const first = m.picture === "preview";
    this.box.dataset[first ? "firstPictureMs" : "fullPictureMs"] = String(Math.round(m.at - (performance.timeOrigin + gs.t0)));
    this.box.dataset[first ? "firstCoverage" : "fullCoverage"] = m.coverage.toFixed(3);
    performance.mark(`splat-${m.picture}-drawn`);
    this.pictured(m.picture); gs.pictured[m.picture].done();
  }
}
