// The splat's drawing for the 3D view (view3d.js): the vendored gsplat.js on a canvas, in a worker
// where the browser can hand the canvas over (OffscreenCanvas), else on the page. In a worker a
// frame that takes the GPU long (software WebGL: seconds for a few 100 000 Gaussians, whatever
// the size of the view) never holds up the page: without a GPU the browser copies each WebGL
// frame back for the compositor on the thread that drew it.
//
// Messages in: {canvas, gsplat} once (the canvas, the module's URL), {view: {eye, r, down, f, focal,
// far, width, height}} when the camera or the size changed, {stage, bytes} for each pass of the
// splat (32-byte rows, GET …/splat). Out: {ready} or {error} once the painter is made (in a
// worker), {picture: stage, at, coverage} when a pass is first on screen in depth order (at:
// epoch ms; coverage: the share of the view it covers).
const FENCE_POLL_MS = 15; // while the GPU draws a frame: how often to look whether it is done
const SORT_WAIT_MS = 1000; // after a move, how long at least to look for the sorter's answer

const nextFrame = (f) => (typeof requestAnimationFrame === "function" ? requestAnimationFrame(f) : setTimeout(f, 16));

export class SplatPainter {
  constructor(SPLAT, canvas, post) {
    if (!("clientWidth" in canvas)) { // an OffscreenCanvas: what gsplat reads of a page's canvas
      canvas.style = {};
      Object.defineProperties(canvas, { clientWidth: { get: () => canvas.width }, clientHeight: { get: () => canvas.height } });
    }
    const renderer = new SPLAT.WebGLRenderer(canvas, []); // no fade-in pass: a frame only when something changed
    Object.assign(this, { SPLAT, canvas, post, renderer, gl: renderer.gl, scene: new SPLAT.Scene(), camera: new SPLAT.Camera() });
    this.view = null; this.object = null; this.stage = null; this.count = 0;
    this.pose = 0; this.drawn = -1; this.index = null; this.texCount = 0; // the Gaussians in gsplat's texture
    this.postedAt = 0; this.sortMs = 0; this.until = 0; this.wake = 0;
    this.fence = null; this.reading = null; this.pictured = new Set(); this.focalAt = null; this.offscreen = null;
  }

  handle(m) {
    if (m.view) { this.view = m.view; this.pose++; this.schedule(); }
    else if (m.bytes) this.show(this.SPLAT.SplatData.Deserialize(new Uint8Array(m.bytes)), m.stage);
  }

  // a pass replaces the last: gsplat packs its Gaussians (a frame hands them to the sorter)
  show(data, stage) {
    const obj = new this.SPLAT.Splat(data);
    if (this.object) this.scene.removeObject(this.object);
    this.scene.addObject(obj);
    Object.assign(this, { object: obj, stage, count: data.vertexCount });
    this.schedule();
  }

  // the next look: at the next animation frame, or soon while a frame is being drawn
  schedule() {
    if (this.wake) return;
    const wake = () => { this.wake = 0; this.tick(); };
    this.wake = this.fence ? setTimeout(wake, FENCE_POLL_MS) : nextFrame(wake);
  }

  // gsplat draws what it was last given, so a frame is drawn when gsplat has packed new Gaussians
  // (that frame uploads them and hands them to the sorter, a worker of its own: nothing reaches
  // the sorter without a frame), when the sorter has answered and when the camera moved. On
  // screen only while the sorter's order is that of the Gaussians in the texture (else off it: a
  // stale order would draw the wrong ones). One frame at a time: the next waits for the GPU to
  // finish the last. Once the data is sorted for the view, nothing runs until the next change.
  tick() {
    if (!this.object || !this.view) return;
    if (this.fence && !this.frameDone()) { this.schedule(); return; }
    const rp = this.renderer.renderProgram, rd = rp.renderData, index = rp.depthIndex, now = performance.now();
    const packed = !!rd && (rd.dataChanged || rd.transformsChanged || rd.colorTransformsChanged);
    const tex = packed ? rd.vertexCount : this.texCount, ready = index.length === tex;
    const moved = this.pose !== this.drawn, sorted = index !== this.index;
    if (sorted && this.postedAt) this.sortMs = now - this.postedAt; // how long the sorter takes, to know how long to look
    if (moved) this.until = now + Math.max(SORT_WAIT_MS, 4 * this.sortMs);
    if (packed || (ready && (moved || sorted))) {
      this.texCount = tex; this.index = index; this.postedAt = now;
      if (ready) this.drawn = this.pose;
      this.render(ready);
    }
    if (this.fence || index.length !== this.count || performance.now() < this.until) this.schedule(); // drawing, unsorted, or an answer due
  }

  render(onScreen) {
    const { SPLAT, camera, renderer, gl, canvas } = this, v = this.view;
    if (canvas.width !== v.width || canvas.height !== v.height) renderer.setSize(v.width, v.height);
    camera.data.fx = v.focal; camera.data.fy = v.focal; camera.data.far = v.far;
    camera.position = new SPLAT.Vector3(...v.eye);
    // gsplat's camera: x right, y down, z forward (the columns of its rotation)
    camera.rotation = SPLAT.Quaternion.FromMatrix3(new SPLAT.Matrix3(v.r[0], v.down[0], v.f[0], v.r[1], v.down[1], v.f[1], v.r[2], v.down[2], v.f[2]));
    const program = renderer.renderProgram.program; // gsplat sets the splats' focal length once: keep it the camera's
    this.focalAt ??= gl.getUniformLocation(program, "focal");
    gl.useProgram(program); gl.uniform2fv(this.focalAt, new Float32Array([v.focal, v.focal]));
    if (!onScreen) gl.bindFramebuffer(gl.FRAMEBUFFER, this.offscreenTarget());
    renderer.render(this.scene, camera);
    if (!onScreen) gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    else if (this.index.length === this.count && !this.pictured.has(this.stage)) this.readBack();
    this.fence = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0); gl.flush();
  }

  // where a frame goes that must not reach the screen (one pixel: gsplat sets the viewport)
  offscreenTarget() {
    if (this.offscreen) return this.offscreen;
    const gl = this.gl, fb = gl.createFramebuffer(), rb = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, rb); gl.renderbufferStorage(gl.RENDERBUFFER, gl.RGBA8, 1, 1);
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb); gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, rb);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null); gl.bindRenderbuffer(gl.RENDERBUFFER, null);
    return (this.offscreen = fb);
  }

  // The pass's first picture copied into a buffer as it is drawn; read once the GPU is done
  // (frameDone), so that reading it never waits on the GPU.
  readBack() {
    const gl = this.gl, buf = gl.createBuffer(), w = this.canvas.width, h = this.canvas.height;
    this.pictured.add(this.stage);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, buf); gl.bufferData(gl.PIXEL_PACK_BUFFER, w * h * 4, gl.STREAM_READ);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, 0); gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    this.reading = { stage: this.stage, buf, size: w * h * 4 };
  }

  // whether the last frame is drawn; a picture read back then says when it came and how much of the view it fills
  frameDone() {
    const gl = this.gl;
    if (gl.getSyncParameter(this.fence, gl.SYNC_STATUS) !== gl.SIGNALED) return false;
    gl.deleteSync(this.fence); this.fence = null;
    if (this.reading) {
      const { stage, buf, size } = this.reading, px = new Uint8Array(size);
      this.reading = null;
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, buf); gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, 0, px);
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null); gl.deleteBuffer(buf);
      let lit = 0, all = 0;
      for (let i = 3; i < px.length; i += 16) { all++; if (px[i] > 8) lit++; }
      this.post({ picture: stage, at: performance.timeOrigin + performance.now(), coverage: lit / Math.max(all, 1) });
    }
    return true;
  }
}

// in a worker: the page's messages drive one painter
if (typeof WorkerGlobalScope !== "undefined" && self instanceof WorkerGlobalScope) {
  let painter = null;
  const early = [];
  self.onmessage = async ({ data: m }) => {
    if (m.canvas) {
      try {
        painter = new SplatPainter(await import(m.gsplat), m.canvas, (r) => self.postMessage(r));
      } catch (e) { // no WebGL2 here, say: the page draws instead
        self.postMessage({ error: String(e && e.message || e) }); return;
      }
      self.postMessage({ ready: true });
      early.splice(0).forEach((x) => painter.handle(x));
    } else if (painter) painter.handle(m);
    else early.push(m);
  };
}
