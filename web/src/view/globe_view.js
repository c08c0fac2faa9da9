// The three.js side: one mesh whose buffers are allocated once for the whole stream (n vertices,
// 2n + slack triangle slots) and then patched with the ranges the worker reports, so a batch of
// records costs a few bufferSubData calls instead of a re-upload. Free face slots hold (0, 0, 0),
// a degenerate triangle the rasterizer skips; the draw range covers the slots in use.
// Also: side-by-side rendering (left: the L2 values, right: the original values at the same
// vertices), the wireframe overlay, relief, picking rays and frame-time statistics.
import * as THREE from 'three';
import { createSurfaceMaterial, setColormap, setNoData } from './surface_material.js';
import { GlobeControls, FlatControls } from './camera_controls.js';
import { dataDrawDue, dataDrawInterval } from './draw_schedule.js';

const SLOT_SLACK = 1024;  // face slots beyond 2n: freed slots are reused first, so few are needed
// Vertices the buffers first hold: the base and the first records (4 × the base's m, at least
// 8,192). The first draw uploads the buffers whole; at 65,536 (3 MB with the face slots) that
// upload came before the base's first frame, for a base of 4,000 vertices.
const firstCapacity = (n, m) => Math.min(n, Math.max(8192, 4 * (m ?? 16384)));

// Pixel i of an RGBA read-back is the page's background colour (#0b0f17), within a small tolerance.
function isBackground(px, i) {
  return Math.abs(px[4 * i] - 11) + Math.abs(px[4 * i + 1] - 15) + Math.abs(px[4 * i + 2] - 23) <= 30;
}

export class GlobeView {
  constructor(container, onCameraChange) {
    this.container = container;
    // boot.js's context (made while the modules loaded) when there is one; three's otherwise.
    const boot = globalThis.lodglobeBoot, early = boot?.gl ? { canvas: boot.canvas, context: boot.gl } : {};
    if (boot) boot.canvas = boot.gl = null;  // one view owns it
    this.renderer = new THREE.WebGLRenderer({ antialias: new URLSearchParams(location.search).get('aa') === '1', ...early });
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio));
    this.renderer.setClearColor(0x0b0f17);
    container.appendChild(this.renderer.domElement);
    this.canvas = this.renderer.domElement;
    this.canvas.style.visibility = 'hidden';  // until its first frame (the page's colour meanwhile)
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
    this.onCameraChange = onCameraChange;
    this.mesh = null;
    this.wire = null;
    this.compare = 'off';  // off | final | split
    this.frameTimes = [];
    this.framesRendered = 0;
    this.firstRenders = [];
    this.growths = [];
    this.dirty = true;      // the view changed (camera, settings): draw on the next frame
    this.dataDirty = false; // new records: draw when the throttle allows
    this.afterNextRender = []; // called once the next frame has been drawn (whenDrawn)
    this.finishAt = null;   // when the refinement should reach its target (setFinishEstimate)
    this.atTarget = false;  // the worker holds the target: no more updates are coming
    this.lastDataRender = 0;
    this.renderCost = 16;   // ms: the frame interval that follows a draw (SwiftShader draws on the CPU)
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    let renderedAt = null;
    const loop = (t) => {
      if (renderedAt != null) this.renderCost = 0.7 * this.renderCost + 0.3 * (t - renderedAt);
      renderedAt = null;
      this.frameTimes.push(t);
      if (this.frameTimes.length > 240) this.frameTimes.shift();
      this.controls?.tick();
      // Stream updates are throttled while records flow (draw_schedule.js says when and why).
      const dataDue = dataDrawDue({ dirty: this.dataDirty, atTarget: this.atTarget, t, lastDataRender: this.lastDataRender,
        renderCost: this.renderCost, finishAt: this.finishAt });
      // Nothing is drawn before the base mesh: on a software rasterizer every frame the page
      // shows costs a read-back of the whole canvas (127 ms in a trace of a level-8 start), and an
      // empty frame drawn while the base was on its way held the base's own frame back by that.
      if ((this.dirty || dataDue) && this.drawIfReady(t)) renderedAt = t;
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
    this.compileSurface();
  }

  // The surface's shader program is compiled at once, before any data set is known: the domain
  // and the wireframe are uniforms, so one program serves them all. On a software rasterizer the
  // compile takes 100-250 ms, and the first draw used to wait for it after the data had arrived;
  // now it runs while the metadata and the base mesh are on their way (three's compileAsync; no
  // frame is drawn until it is done). Measured by bench_web's "first draws".
  compileSurface() {
    this.material = createSurfaceMaterial({ sphere: true });
    this.wireMaterial = createSurfaceMaterial({ sphere: true, wireframe: true });
    const probe = new THREE.Scene();
    probe.add(new THREE.Mesh(new THREE.BufferGeometry(), this.material));
    // Without KHR_parallel_shader_compile (SwiftShader has none) nothing can tell when the GPU
    // process is done, and compileAsync only waits 10 ms after issuing the compile (and warns on
    // the console): issue it with compile(), and the first draw waits for the link as it would.
    const parallel = this.renderer.extensions.has('KHR_parallel_shader_compile');
    const compiled = parallel ? this.renderer.compileAsync(probe, this.camera)
      : new Promise((resolve) => resolve(this.renderer.compile(probe, this.camera)));
    this.compiling = compiled.catch(() => {}).then(() => {
      this.compiling = null;
      this.dirty = true;
    });
  }

  get gl() { return this.renderer.getContext(); }

  // The least time between two data draws at the current draw cost (draw_schedule.js).
  get dataDrawInterval() { return dataDrawInterval(this.renderCost); }

  // Sets up the view for a data set of n vertices (m in its base); `sphere` picks the globe or the flat view.
  allocate({ n, m, sphere, bounds, valueRange }) {
    if (this.mesh) {
      this.scene.remove(this.mesh, this.wire);
      this.mesh.geometry.dispose();
      this.mesh = this.wire = null;
    }
    this.n = n;
    this.sphere = sphere;
    this.valueRange = valueRange;
    this.positions = this.values = this.finalValues = this.index = null;
    this.finalAll = null;
    this.vcap = this.scap = this.slots = 0;
    // Known bounds: three would otherwise recompute them from the whole position array.
    const r = sphere ? 2 : Math.hypot(bounds.maxX - bounds.minX, bounds.maxY - bounds.minY);
    this.boundingSphere = new THREE.Sphere(new THREE.Vector3(sphere ? 0 : (bounds.minX + bounds.maxX) / 2,
      sphere ? 0 : (bounds.minY + bounds.maxY) / 2, 0), r);
    const first = firstCapacity(n, m);
    const g = this.reserve(first, 2 * first + SLOT_SLACK);
    for (const mat of [this.material, this.wireMaterial]) mat.uniforms.sphere.value = sphere;
    this.mesh = new THREE.Mesh(g, this.material);
    this.wire = new THREE.Mesh(g, this.wireMaterial);
    this.mesh.frustumCulled = this.wire.frustumCulled = false;
    this.wire.visible = false;
    this.scene.add(this.mesh, this.wire);
    const changed = () => { this.dirty = true; this.onCameraChange?.(); };
    if (!this.controls || (this.controls instanceof GlobeControls) !== sphere) {
      this.controls = sphere ? new GlobeControls(this.camera, this.canvas, changed)
        : new FlatControls(this.camera, this.canvas, bounds, changed);
    }
    this.dirty = true;
  }

  // One update from the worker (see stream_worker.js postUpdateFrom).
  applyUpdate(u) {
    if (!this.mesh) return;
    this.reserve(u.firstNewVertex + u.positions.length / 3, u.slots + SLOT_SLACK);
    if (u.positions.length) {
      this.positions.array.set(u.positions, 3 * u.firstNewVertex);
      this.positions.addUpdateRange(3 * u.firstNewVertex, u.positions.length);
      this.positions.needsUpdate = true;
    }
    for (const r of u.valueRanges) {
      this.values.array.set(r.data, r.first);
      this.values.addUpdateRange(r.first, r.data.length);
    }
    if (u.valueRanges.length) this.values.needsUpdate = true;
    for (const r of u.faceRanges) {
      this.index.array.set(r.data, 3 * r.first);
      this.index.addUpdateRange(3 * r.first, r.data.length);
    }
    if (u.faceRanges.length) this.index.needsUpdate = true;
    this.mesh.geometry.setDrawRange(0, 3 * u.slots);
    this.slots = u.slots;
    this.dataDirty = true;
  }

  // Room for `vertices` vertices and `slots` face slots, keeping what the buffers hold. The buffers
  // grow with what has arrived (at least doubling each time) instead of being sized for n at once:
  // a level-8 globe's full buffers are ~30 MB, whose first upload held the base mesh back by a
  // second on a software rasterizer. Growing makes a new geometry (three uploads it whole on the
  // next draw) and frees the old one's GPU buffers. Returns the geometry.
  reserve(vertices, slots) {
    if (vertices <= this.vcap && slots <= this.scap) return this.mesh.geometry;
    const vcap = vertices > this.vcap ? Math.max(vertices, Math.min(this.n, 2 * this.vcap)) : this.vcap;
    // A closed surface never needs more than 2n face slots (plus the few freed ones in flight):
    // doubling past that would upload tens of MB for nothing at the last growth.
    const slotCap = Math.max(slots, 2 * this.n + SLOT_SLACK);
    const scap = slots > this.scap ? Math.min(slotCap, Math.max(slots, 2 * this.scap)) : this.scap;
    const grown = (Type, size, old) => {
      const a = new Type(size);
      if (old) a.set(old.array.subarray(0, Math.min(size, old.array.length)));
      return a;
    };
    const attribute = (array, itemSize) => new THREE.BufferAttribute(array, itemSize).setUsage(THREE.DynamicDrawUsage);
    this.positions = attribute(grown(Float32Array, 3 * vcap, this.positions), 3);
    this.values = attribute(grown(Float32Array, vcap, this.values), 1);
    const finals = new Float32Array(vcap);
    if (this.finalAll) finals.set(this.finalAll.subarray(0, vcap));
    this.finalValues = attribute(finals, 1);
    this.index = attribute(grown(Uint32Array, 3 * scap, this.index), 1);
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', this.positions);
    g.setAttribute('value', this.values);
    g.setAttribute('finalValue', this.finalValues);
    g.setIndex(this.index);
    g.setDrawRange(0, 3 * this.slots);
    g.boundingSphere = this.boundingSphere;
    if (this.mesh) {
      const old = this.mesh.geometry;
      this.mesh.geometry = this.wire.geometry = g;
      old.dispose();
    }
    this.vcap = vcap;
    this.scap = scap;
    this.growths.push([Math.round(performance.now()), vcap, scap]);  // for bench_web: when, to what
    return g;
  }

  setFinalValues(values) {
    this.finalAll = values;
    this.finalValues.array.set(values.subarray(0, this.vcap));
    this.finalValues.needsUpdate = true;
    this.dirty = true;
  }

  setColormap(name, min, max) {
    this.colormap = { name, min, max };
    for (const m of [this.material, this.wireMaterial]) if (m) setColormap(m, name, min, max);
    this.dirty = true;
  }

  // Where the source grid had no data (no_data.js decodeNoDataMask; null: everywhere has data).
  setNoData(mask) {
    this.noData = mask;
    for (const m of [this.material, this.wireMaterial]) if (m) setNoData(m, mask);
    this.dirty = true;
  }

  // Relief: exaggeration × (the value in the data's units converted to the mesh's units).
  setRelief(exaggeration, liftPerUnit) {
    this.lift = exaggeration * liftPerUnit;
    for (const m of [this.material, this.wireMaterial]) if (m) m.uniforms.lift.value = this.lift;
    this.dirty = true;
  }

  setWireframe(on) {
    if (this.wire) this.wire.visible = on;
    this.dirty = true;
  }

  setCompare(mode) {
    this.compare = mode;
    this.dirty = true;
    this.resize();
  }

  resize() {
    const w = this.container.clientWidth, h = this.container.clientHeight;
    this.renderer.setSize(w, h, false);
    this.canvas.style.width = `${w}px`;
    this.canvas.style.height = `${h}px`;
    this.camera.aspect = (this.compare === 'split' ? w / 2 : w) / Math.max(1, h);
    // A narrow viewport (the halves of the split view) widens the vertical field of view so that
    // the horizontal one stays 40 degrees and the whole globe still fits.
    const halfTan = Math.tan((20 * Math.PI) / 180);
    this.camera.fov = this.camera.aspect < 1 ? (360 / Math.PI) * Math.atan(halfTan / this.camera.aspect) : 40;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // The viewports in CSS pixels: [{x, width, useFinal}].
  viewports() {
    const w = this.container.clientWidth;
    if (this.compare === 'split') return [{ x: 0, width: w / 2, useFinal: 0 }, { x: w / 2, width: w / 2, useFinal: 1 }];
    return [{ x: 0, width: w, useFinal: this.compare === 'final' ? 1 : 0 }];
  }

  // fn() once the next frame has been drawn.
  whenDrawn(fn) { this.afterNextRender.push(fn); }

  // When the refinement should reach its target (performance.now() ms), or null (paused, at the
  // target, or no rate yet).
  setFinishEstimate(t, atTarget) {
    this.finishAt = t;
    this.atTarget = atTarget;
  }

  // Draws now unless the program is still compiling or there is nothing to show yet; a draw with
  // new data counts as the data's draw. From the frame loop, and at once for the base's update
  // (main.js), so that the next frame does not draw the same again. Returns whether it drew.
  drawIfReady(t = performance.now()) {
    if (this.compiling || (this.framesRendered === 0 && this.slots === 0)) return false;
    this.render();
    if (this.dataDirty) this.lastDataRender = t;
    this.dataDirty = false;
    return true;
  }

  render() {
    const started = performance.now();
    this.dirty = false;
    const h = this.container.clientHeight;
    this.renderer.setScissorTest(true);
    for (const vp of this.viewports()) {
      this.renderer.setViewport(vp.x, 0, vp.width, h);
      this.renderer.setScissor(vp.x, 0, vp.width, h);
      for (const m of [this.material, this.wireMaterial]) if (m) m.uniforms.useFinal.value = vp.useFinal;
      this.renderer.render(this.scene, this.camera);
    }
    this.renderer.setScissorTest(false);
    if (this.framesRendered === 0) this.canvas.style.visibility = '';
    this.framesRendered += 1;
    // The first draws' start and duration (ms since navigation): where start-up time goes.
    if (this.firstRenders.length < 8) this.firstRenders.push([Math.round(started), Math.round(performance.now() - started)]);
    const after = this.afterNextRender;
    this.afterNextRender = [];
    for (const fn of after) fn();
  }

  // The picking ray through a point of the canvas (CSS pixels), in data coordinates, and which
  // viewport it is in (the right half of the split view shows the original values).
  rayAt(clientX, clientY) {
    const rect = this.canvas.getBoundingClientRect();
    const x = clientX - rect.left, y = clientY - rect.top;
    const vp = this.viewports().find((v) => x >= v.x && x < v.x + v.width) ?? this.viewports()[0];
    const ndc = new THREE.Vector2(((x - vp.x) / vp.width) * 2 - 1, -(y / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    return { origin: ray.ray.origin.toArray(), dir: ray.ray.direction.toArray(), useFinal: vp.useFinal };
  }

  // Renders now and reads the frame back (in the same task as the render, so no
  // preserveDrawingBuffer is needed): RGBA rows bottom up.
  readFrame() {
    this.render();
    const gl = this.gl, w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return { px, w, h };
  }

  // Renders now and counts pixels that differ from the background (a test and a sanity check that
  // the mesh is drawn).
  countColouredPixels() {
    const { px, w, h } = this.readFrame();
    let coloured = 0;
    for (let i = 0; i < w * h; ++i) if (!isBackground(px, i)) coloured += 1;
    return { coloured, total: w * h };
  }

  // Pixels drawn in the no-data grey (any shade: r = g = b, unlike every colour map's colours) and
  // in colour, each with one pixel well inside such a region (7 x 7 pixels of its kind around it), in
  // CSS pixels from the canvas's top left, for a hover there (null when there is none).
  findNoDataPixels() {
    const { px, w, h } = this.readFrame();
    const kind = new Uint8Array(w * h);  // 0 background, 1 colour, 2 grey
    let grey = 0, coloured = 0;
    for (let i = 0; i < w * h; ++i) {
      if (isBackground(px, i)) continue;
      coloured += 1;
      const r = px[4 * i], g = px[4 * i + 1], b = px[4 * i + 2];
      const isGrey = Math.abs(r - g) <= 2 && Math.abs(g - b) <= 2 && r > 40;
      kind[i] = isGrey ? 2 : 1;
      if (isGrey) grey += 1;
    }
    const scale = this.canvas.clientWidth / w;
    const inside = (k) => {
      for (let y = 3; y + 3 < h; y += 2)
        for (let x = 3; x + 3 < w; x += 2) {
          let all = true;
          for (let dy = -3; dy <= 3 && all; ++dy) for (let dx = -3; dx <= 3 && all; ++dx) all = kind[(y + dy) * w + x + dx] === k;
          if (all) return [x * scale, (h - 1 - y) * scale];  // readPixels rows run bottom up
        }
      return null;
    };
    return { grey, coloured, total: w * h, greyAt: grey ? inside(2) : null, colourAt: inside(1) };
  }

  // Frame intervals (ms) over the last few seconds.
  frameStats() {
    const t = this.frameTimes;
    const d = t.slice(1).map((x, i) => x - t[i]);
    if (!d.length) return { mean: 0, max: 0, p95: 0 };
    const sorted = [...d].sort((a, b) => a - b);
    return { mean: d.reduce((a, b) => a + b, 0) / d.length, max: sorted[sorted.length - 1], p95: sorted[Math.floor(0.95 * (sorted.length - 1))] };
  }
}
