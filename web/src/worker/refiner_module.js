// The stream decoder (codec/ compiled to WebAssembly, web/wasm/refiner_api.cpp) behind a small JS
// class: copies arrays in and out of the module's heap and turns status codes into exceptions.
// Heap views are made afresh after every call because ALLOW_MEMORY_GROWTH may replace the buffer.
import { loadEmscripten } from './wasm_loader.js';

export class WasmRefiner {
  static async load() {
    const mod = await loadEmscripten(() => import('../refiner.mjs'), new URL('../refiner.wasm', import.meta.url), {
      locateFile: (file) => new URL(`../${file}`, import.meta.url).href,
    });
    return new WasmRefiner(mod);
  }

  constructor(mod) {
    this.mod = mod;
  }

  fail(what) {
    throw new Error(`${what}: ${this.mod.UTF8ToString(this.mod._lg_error())}`);
  }

  copyIn(typedArray) {
    const bytes = new Uint8Array(typedArray.buffer, typedArray.byteOffset, typedArray.byteLength);
    const ptr = this.mod._malloc(Math.max(1, bytes.length));
    this.mod.HEAPU8.set(bytes, ptr);
    return ptr;
  }

  // streamParams: the metadata's "stream" object (what the decoder needs besides the bytes).
  init(streamParams) {
    const text = JSON.stringify(streamParams);
    const size = this.mod.lengthBytesUTF8(text) + 1;
    const ptr = this.mod._malloc(size);
    this.mod.stringToUTF8(text, ptr, size);
    const status = this.mod._lg_init(ptr);
    this.mod._free(ptr);
    if (status !== 0) this.fail('lg_init');
  }

  // The base mesh exactly as Draco decoded it: Float64Array positions (3m), Int32Array values (m),
  // Uint32Array triangles (3t).
  setBase(positions, values, triangles) {
    const ptrs = [this.copyIn(positions), this.copyIn(values), this.copyIn(triangles)];
    const status = this.mod._lg_set_base(ptrs[0], ptrs[1], values.length, ptrs[2], triangles.length / 3);
    ptrs.forEach((p) => this.mod._free(p));
    if (status !== 0) this.fail('lg_set_base');
  }

  beginChunk(index, bytes) {
    const ptr = this.copyIn(bytes);
    const status = this.mod._lg_begin_chunk(index, ptr, bytes.length);
    this.mod._free(ptr);
    if (status !== 0) this.fail(`chunk ${index}`);
  }

  // Applies up to maxRecords records of the current chunk; returns how many were applied.
  step(maxRecords) {
    const applied = Number(this.mod._lg_step(maxRecords));
    if (applied < 0) this.fail('lg_step');
    return applied;
  }

  // Two workers: the reading decoder exports each record's synthesis inputs instead of applying
  // them (takeExported hands over the bytes so far); the applying one takes them in applyRecords.
  setExport(on) {
    if (this.mod._lg_set_export(on ? 1 : 0) !== 0) this.fail('lg_set_export');
  }

  takeExported() {
    const size = Number(this.mod._lg_exported_size());
    const bytes = new Uint8Array(this.mod.HEAPU8.buffer, this.mod._lg_exported(), size).slice();
    this.mod._lg_clear_exported();
    return bytes;
  }

  // Applies up to maxRecords of the exported records in `bytes` (a Uint8Array); returns
  // { applied, consumed } (consumed: the bytes those records took).
  applyRecords(bytes, maxRecords) {
    const ptr = this.copyIn(bytes);
    const applied = Number(this.mod._lg_apply_records(ptr, bytes.length, maxRecords));
    this.mod._free(ptr);
    if (applied < 0) this.fail('lg_apply_records');
    return { applied, consumed: Number(this.mod._lg_applied_bytes()) };
  }

  get inChunk() { return this.mod._lg_in_chunk() === 1; }
  get vertices() { return Number(this.mod._lg_vertices()); }
  get complete() { return this.mod._lg_complete() === 1; }

  // Brings the float32 GPU mirror up to date; returns what changed, copied out of the heap:
  // { vertices, slots, positions: {first, data}, valueRuns: [[first, count]], faceRuns, values, faces }
  // where values and faces are views to slice from (valid until the next call into the module).
  sync() {
    const before = Number(this.mod._lg_mirror_vertices());
    const slots = Number(this.mod._lg_sync());
    if (slots < 0) this.fail('lg_sync');
    const m = this.mod;
    const vertices = Number(m._lg_mirror_vertices());
    const runs = (ptr, count) => Array.from({ length: count },
      (_, i) => [m.HEAPU32[(ptr >> 2) + 2 * i], m.HEAPU32[(ptr >> 2) + 2 * i + 1]]);
    return {
      vertices,
      slots,
      firstNewVertex: before,
      positions: new Float32Array(m.HEAPF32.buffer, m._lg_mirror_positions(), 3 * vertices),
      values: new Float32Array(m.HEAPF32.buffer, m._lg_mirror_values(), vertices),
      faces: new Uint32Array(m.HEAPU32.buffer, m._lg_mirror_faces(), 3 * slots),
      valueRuns: runs(m._lg_value_runs(), Number(m._lg_value_run_count())),
      faceRuns: runs(m._lg_face_runs(), Number(m._lg_face_run_count())),
    };
  }

  // The decoder's values (doubles, stream order) as a copy.
  values() {
    const nv = Number(this.mod._lg_snapshot());
    return new Float64Array(this.mod.HEAPF64.buffer, this.mod._lg_values(), nv).slice();
  }

  raycast(origin, dir, lift) {
    const face = Number(this.mod._lg_raycast(origin[0], origin[1], origin[2], dir[0], dir[1], dir[2], lift));
    if (face < 0) return null;
    const r = new Float64Array(this.mod.HEAPF64.buffer, this.mod._lg_raycast_result(), 8);
    return { face, t: r[0], bary: [r[1], r[2], r[3]], ids: [r[4], r[5], r[6]], value: r[7] };
  }
}
