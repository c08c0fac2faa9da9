// Camera controls written for the two views rather than general-purpose orbiting:
//   GlobeControls  the camera looks at the centre from (lat, lon, distance); dragging turns the
//                  globe under the cursor at a speed that shrinks near the surface, the wheel zooms
//                  towards the surface, and a released drag coasts (inertia) before it stops.
//   FlatControls   the camera looks straight down on the plane; dragging pans, the wheel zooms.
// Data coordinates have z pointing north (sphere) or up (plane), so the camera's up is +z / +y.


const DEG = Math.PI / 180;
const DAMPING = 0.9;  // fraction of the velocity kept per frame after release

class DragTracker {
  constructor(element, onDrag, onRelease) {
    this.element = element;
    let last = null;
    element.addEventListener('pointerdown', (e) => {
      if (e.button !== 0) return;
      last = [e.clientX, e.clientY, performance.now()];
      element.setPointerCapture(e.pointerId);
    });
    element.addEventListener('pointermove', (e) => {
      if (!last) return;
      const now = performance.now();
      onDrag(e.clientX - last[0], e.clientY - last[1], Math.max(1, now - last[2]));
      last = [e.clientX, e.clientY, now];
    });
    const end = () => { if (last) { last = null; onRelease(); } };
    element.addEventListener('pointerup', end);
    element.addEventListener('pointercancel', end);
  }
}

export class GlobeControls {
  static DEFAULT = { lat: 20, lon: 10, distance: 3.2 };

  constructor(camera, element, onChange) {
    this.camera = camera;
    this.onChange = onChange;
    Object.assign(this, GlobeControls.DEFAULT);
    this.velocity = [0, 0];  // degrees per frame (lon, lat)
    this.dragging = false;
    new DragTracker(element, (dx, dy) => {
      this.dragging = true;
      const degPerPixel = (60 * (this.distance - 1)) / element.clientHeight;
      this.velocity = [-dx * degPerPixel, dy * degPerPixel];
      this.rotate(...this.velocity);
    }, () => { this.dragging = false; });
    element.addEventListener('wheel', (e) => {
      e.preventDefault();
      const surface = this.distance - 1;
      this.distance = 1 + Math.min(12, Math.max(0.02, surface * Math.exp(e.deltaY * 0.0015)));
      this.apply();
    }, { passive: false });
    this.apply();
  }

  rotate(dLon, dLat) {
    this.lon = ((this.lon + dLon + 540) % 360) - 180;
    this.lat = Math.max(-89, Math.min(89, this.lat + dLat));
    this.apply();
  }

  // Called every frame: coasting after a release.
  tick() {
    if (this.dragging) return;
    if (Math.hypot(...this.velocity) < 1e-3) { this.velocity = [0, 0]; return; }
    this.velocity = this.velocity.map((v) => v * DAMPING);
    this.rotate(...this.velocity);
  }

  reset() {
    Object.assign(this, GlobeControls.DEFAULT);
    this.velocity = [0, 0];
    this.apply();
  }

  apply() {
    const la = this.lat * DEG, lo = this.lon * DEG, d = this.distance;
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(d * Math.cos(la) * Math.cos(lo), d * Math.cos(la) * Math.sin(lo), d * Math.sin(la));
    this.camera.near = Math.max(1e-4, (d - 1) * 0.3);
    this.camera.far = d + 2;
    this.camera.lookAt(0, 0, 0);
    this.camera.updateProjectionMatrix();
    this.onChange?.();
  }

  get state() { return [this.lat, this.lon, this.distance].map((x) => +x.toFixed(3)); }
  set state([lat, lon, distance]) {
    if ([lat, lon, distance].every(Number.isFinite)) Object.assign(this, { lat, lon, distance: Math.max(1.02, distance) });
    this.apply();
  }
}

export class FlatControls {
  constructor(camera, element, bounds, onChange) {
    this.camera = camera;
    this.onChange = onChange;
    this.element = element;
    this.bounds = bounds;  // {minX, maxX, minY, maxY}
    this.reset();
    new DragTracker(element, (dx, dy) => {
      const unitsPerPixel = (2 * this.height * Math.tan((camera.fov * DEG) / 2)) / element.clientHeight;
      this.x -= dx * unitsPerPixel;
      this.y += dy * unitsPerPixel;
      this.apply();
    }, () => {});
    element.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.height = Math.max(1e-3 * this.span, Math.min(10 * this.span, this.height * Math.exp(e.deltaY * 0.0015)));
      this.apply();
    }, { passive: false });
  }

  get span() { return Math.max(this.bounds.maxX - this.bounds.minX, this.bounds.maxY - this.bounds.minY) || 1; }

  tick() {}

  reset() {
    this.x = (this.bounds.minX + this.bounds.maxX) / 2;
    this.y = (this.bounds.minY + this.bounds.maxY) / 2;
    // The whole plane in view: visible height at distance h is 2 h tan(fov / 2).
    this.height = (this.span * 1.1) / (2 * Math.tan((this.camera.fov * DEG) / 2));
    this.apply();
  }

  apply() {
    this.camera.up.set(0, 1, 0);
    this.camera.position.set(this.x, this.y, this.height);
    this.camera.near = this.height * 0.01;
    this.camera.far = this.height * 10 + this.span;
    this.camera.lookAt(this.x, this.y, 0);
    this.camera.updateProjectionMatrix();
    this.onChange?.();
  }

  get state() { return [this.x, this.y, this.height].map((v) => +v.toPrecision(6)); }
  set state([x, y, height]) {
    if ([x, y, height].every(Number.isFinite) && height > 0) Object.assign(this, { x, y, height });
    this.apply();
  }
}

