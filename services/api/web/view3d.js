// The scan in 3D: the Gaussian centres as a point cloud with the asset boxes (drawn with a 2D
// canvas: works without WebGL; boxes clickable), or the splat itself through the vendored
// gsplat.js viewer (WebGL2) where the browser has WebGL.
const GSPLAT = "/web/vendor/gsplat/gsplat-1.2.9.es.js";

export function hasWebGL2() {
  try { return !!document.createElement("canvas").getContext("webgl2"); } catch { return false; }
}

export class View3D {
  constructor(host, { api, blobUrl, scanId, assets, style, onSelect, open, hasScene }) {
    Object.assign(this, { host, api, blobUrl, scanId, assets, style, onSelect, open, hasScene });
    this.visible = new Set(assets.map((a) => a.id));
    this.selected = null;
    this.yaw = 0.6; this.pitch = 0.5; this.dist = 10; this.target = [0, 0, 0]; this.up = 2;
    this.points = null; this.cams = null; this.mode = "points";
  }

  async start() {
    const webgl = hasWebGL2();
    this.host.innerHTML = `
      <div class="row" role="group" aria-label="3D renderer">
        <button type="button" data-mode="points" aria-pressed="true">Points and boxes</button>
        <button type="button" data-mode="splat" aria-pressed="false" ${webgl ? "" : "disabled"}>Splat (WebGL)</button>
        <span class="muted">${webgl ? "" : "This browser has no WebGL: showing the Gaussian centres as points."}</span>
      </div>
      <div class="view3d" data-testid="view-3d" data-mode="points">
        <canvas class="pts" tabindex="0" aria-label="3D point cloud with asset boxes: drag or arrow keys to orbit, wheel or +/- to zoom, click a box to select it, Enter opens the selected asset"></canvas>
        <div class="hud" aria-live="polite"></div>
      </div>`;
    this.box = this.host.querySelector(".view3d");
    this.canvas = this.host.querySelector("canvas.pts");
    this.hud = this.host.querySelector(".hud");
    this.host.querySelector("[role=group]").addEventListener("click", (ev) => { const b = ev.target.closest("button[data-mode]"); if (b && !b.disabled) this.setMode(b.dataset.mode); });
    this.bindControls();
    const [pts, cams] = this.hasScene ? await Promise.all([
      this.api(`/v1/scans/${this.scanId}/points?limit=40000`).catch(() => null),
      this.api(`/v1/scans/${this.scanId}/camera-path`).catch(() => null)]) : [null, null];
    if (!this.hasScene) this.host.querySelector("[data-mode=splat]").disabled = true;
    this.points = pts; this.cams = cams;
    if (cams && cams.frame && cams.frame.axes) this.up = [0, 1, 2].find((i) => !cams.frame.axes.includes(i));
    this.fit();
    this.draw();
    this.box.dataset.ready = "1";
    this.hud.textContent = `${pts ? `${pts.count.toLocaleString()} of ${pts.total.toLocaleString()} Gaussian centres` : "no Gaussians"} · ${this.assets.length} boxes`;
  }

  fit() {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    const add = (x, y, z) => { const p = [x, y, z]; for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); } };
    this.assets.forEach((a) => { add(a.box[0], a.box[1], a.box[2]); add(a.box[3], a.box[4], a.box[5]); });
    if (this.points && !this.assets.length) { const p = this.points.positions; for (let i = 0; i < p.length; i += 3) add(p[i], p[i + 1], p[i + 2]); }
    if (this.cams) this.cams.world.forEach((c) => add(...c));
    if (!isFinite(lo[0])) { lo.fill(-1); hi.fill(1); }
    this.target = lo.map((v, k) => (v + hi[k]) / 2);
    this.dist = 1.6 * Math.max(...hi.map((v, k) => v - lo[k]), 1);
  }

  // world → camera basis (orbit around target, `up` the world's up axis)
  basis() {
    const u = this.up, a = (u + 1) % 3, b = (u + 2) % 3;
    const dir = [0, 0, 0];
    dir[a] = Math.cos(this.pitch) * Math.cos(this.yaw); dir[b] = Math.cos(this.pitch) * Math.sin(this.yaw); dir[u] = Math.sin(this.pitch);
    const eye = this.target.map((t, k) => t + this.dist * dir[k]);
    const f = dir.map((v) => -v);
    const worldUp = [0, 0, 0]; worldUp[u] = 1;
    const cross = (p, q) => [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]];
    const norm = (p) => { const n = Math.hypot(...p) || 1; return p.map((v) => v / n); };
    const r = norm(cross(f, worldUp)), up = cross(r, f);
    return { eye, f, r, up };
  }

  project(B, W, H, x, y, z) {
    const d = [x - B.eye[0], y - B.eye[1], z - B.eye[2]];
    const zc = d[0] * B.f[0] + d[1] * B.f[1] + d[2] * B.f[2];
    if (zc <= 0.05) return null;
    const s = 0.9 * Math.min(W, H) / zc;
    return [W / 2 + s * (d[0] * B.r[0] + d[1] * B.r[1] + d[2] * B.r[2]), H / 2 - s * (d[0] * B.up[0] + d[1] * B.up[1] + d[2] * B.up[2]), zc];
  }

  draw() {
    if (this.mode !== "points") return;
    const c = this.canvas, W = c.clientWidth || 600, H = c.clientHeight || 400, dpr = window.devicePixelRatio || 1;
    if (c.width !== W * dpr) { c.width = W * dpr; c.height = H * dpr; }
    const g = c.getContext("2d"); g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = "#15181c"; g.fillRect(0, 0, W, H);
    const B = this.basis();
    if (this.points) {
      const p = this.points.positions, col = this.points.colors;
      for (let i = 0, j = 0; i < p.length; i += 3, j += 3) {
        const q = this.project(B, W, H, p[i], p[i + 1], p[i + 2]); if (!q) continue;
        g.fillStyle = `rgb(${col[j]},${col[j + 1]},${col[j + 2]})`; g.fillRect(q[0], q[1], 1.6, 1.6);
      }
    }
    if (this.cams && this.cams.world.length > 1) {
      g.strokeStyle = "#c39bd3"; g.setLineDash([5, 4]); g.lineWidth = 1.2; g.beginPath();
      let first = true;
      for (const w of this.cams.world) { const q = this.project(B, W, H, ...w); if (!q) { first = true; continue; } first ? g.moveTo(q[0], q[1]) : g.lineTo(q[0], q[1]); first = false; }
      g.stroke(); g.setLineDash([]);
    }
    this.screen = [];
    const E = [[0, 1], [1, 3], [3, 2], [2, 0], [4, 5], [5, 7], [7, 6], [6, 4], [0, 4], [1, 5], [2, 6], [3, 7]];
    for (const a of this.assets) {
      if (!this.visible.has(a.id)) continue;
      const [x0, y0, z0, x1, y1, z1] = a.box;
      const corners = [[x0, y0, z0], [x1, y0, z0], [x0, y1, z0], [x1, y1, z0], [x0, y0, z1], [x1, y0, z1], [x0, y1, z1], [x1, y1, z1]].map((p) => this.project(B, W, H, ...p));
      if (corners.some((q) => !q)) continue;
      const sel = a.id === this.selected, st = this.style(a.label);
      g.strokeStyle = sel ? "#ffd54a" : st.color; g.lineWidth = sel ? 3 : 1.4; g.beginPath();
      for (const [i, j] of E) { g.moveTo(corners[i][0], corners[i][1]); g.lineTo(corners[j][0], corners[j][1]); }
      g.stroke();
      const xs = corners.map((q) => q[0]), ys = corners.map((q) => q[1]);
      const rect = [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
      this.screen.push({ id: a.id, rect, depth: Math.min(...corners.map((q) => q[2])) });
      if (sel) { g.fillStyle = "#ffd54a"; g.font = "13px system-ui, sans-serif"; g.fillText(`#${a.id} ${a.label} ${a.confidence.toFixed(2)}`, rect[0], rect[1] - 4); }
    }
    this.box.dataset.hits = JSON.stringify(this.hits().slice(0, 50));
    if (this.selected != null) this.box.dataset.selected = String(this.selected); else delete this.box.dataset.selected;
  }

  // the boxes' screen rectangles (CSS pixels), for picking and for the tests
  hits() { return (this.screen || []).map((s) => ({ id: s.id, x: (s.rect[0] + s.rect[2]) / 2, y: (s.rect[1] + s.rect[3]) / 2 })); }

  pick(x, y) {
    const hits = (this.screen || []).filter((s) => x >= s.rect[0] - 3 && x <= s.rect[2] + 3 && y >= s.rect[1] - 3 && y <= s.rect[3] + 3);
    hits.sort((p, q) => (p.rect[2] - p.rect[0]) * (p.rect[3] - p.rect[1]) - (q.rect[2] - q.rect[0]) * (q.rect[3] - q.rect[1]) || p.depth - q.depth);
    return hits.length ? hits[0].id : null;
  }

  bindControls() {
    const c = this.canvas;
    let drag = null, moved = false;
    c.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; moved = false; c.setPointerCapture(e.pointerId); });
    c.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag[0], dy = e.clientY - drag[1];
      if (Math.abs(dx) + Math.abs(dy) > 2) moved = true;
      this.yaw -= dx * 0.01; this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + dy * 0.01)); drag = [e.clientX, e.clientY]; this.draw();
    });
    c.addEventListener("pointerup", (e) => {
      drag = null;
      if (moved) return;
      const r = c.getBoundingClientRect(), id = this.pick(e.clientX - r.left, e.clientY - r.top);
      if (id != null) { this.select(id); this.onSelect(id); }
    });
    c.addEventListener("dblclick", () => { if (this.selected != null) this.open(this.selected); });
    c.addEventListener("wheel", (e) => { e.preventDefault(); this.dist *= Math.exp(e.deltaY * 0.001); this.draw(); }, { passive: false });
    c.addEventListener("keydown", (e) => {
      const k = { ArrowLeft: () => { this.yaw += 0.1; }, ArrowRight: () => { this.yaw -= 0.1; }, ArrowUp: () => { this.pitch = Math.min(1.5, this.pitch + 0.1); },
        ArrowDown: () => { this.pitch = Math.max(-1.5, this.pitch - 0.1); }, "+": () => { this.dist *= 0.9; }, "=": () => { this.dist *= 0.9; }, "-": () => { this.dist *= 1.1; },
        Enter: () => { if (this.selected != null) this.open(this.selected); } }[e.key];
      if (k) { e.preventDefault(); k(); this.draw(); }
    });
    new ResizeObserver(() => this.draw()).observe(c);
  }

  setVisible(ids) { this.visible = ids; this.draw(); }
  select(id) { this.selected = id; this.draw(); }

  async setMode(mode) {
    this.mode = mode; this.box.dataset.mode = mode;
    this.host.querySelectorAll("button[data-mode]").forEach((b) => b.setAttribute("aria-pressed", String(b.dataset.mode === mode)));
    this.canvas.hidden = mode !== "points";
    if (mode === "points") { this.splat?.stop(); this.draw(); return; }
    if (!this.splat) this.splat = await this.startSplat();
    else this.splat.go();
  }

  async startSplat() {
    const SPLAT = await import(GSPLAT);
    const canvas = document.createElement("canvas");
    canvas.setAttribute("aria-label", "The Gaussian splat (drag to orbit); asset boxes and picking: the points view");
    this.box.append(canvas);
    const scene = new SPLAT.Scene(), camera = new SPLAT.Camera();
    const renderer = new SPLAT.WebGLRenderer(canvas), controls = new SPLAT.OrbitControls(camera, canvas);
    this.hud.textContent = "loading the splat…";
    const url = await this.blobUrl(`/v1/scans/${this.scanId}/gaussians.ply`);
    await SPLAT.PLYLoader.LoadAsync(url, scene, (p) => { this.hud.textContent = `loading the splat… ${Math.round(p * 100)}%`; });
    URL.revokeObjectURL(url);
    this.hud.textContent = "splat (gsplat.js 1.2.9)";
    let on = true;
    const frame = () => { if (!on) return; controls.update(); renderer.render(scene, camera); requestAnimationFrame(frame); };
    requestAnimationFrame(frame);
    return { stop: () => { on = false; canvas.hidden = true; }, go: () => { canvas.hidden = false; if (!on) { on = true; requestAnimationFrame(frame); } } };
  }
}
