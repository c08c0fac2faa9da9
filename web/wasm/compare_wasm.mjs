// Runs the WebAssembly stream decoder under node on a .lod built natively, with the base mesh the
// native side decoded with Draco, and compares its values with the native decoder's at several
// vertex counts: bit-identical (the same code, scalar floating point on both sides).
//   node compare_wasm.mjs refiner.mjs refiner.wasm FILE.lod base.bin native.bin N [N...]
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import { WasmRefiner } from '../src/worker/refiner_module.js';
import { MAX_UPDATE_RUNS, sliceRuns } from '../src/worker/update_runs.js';

const [moduleJs, wasmPath, lodPath, basePath, nativePath, ...counts] = process.argv.slice(2);
const { default: createModule } = await import(pathToFileURL(moduleJs).href);
const mod = await createModule({ wasmBinary: readFileSync(wasmPath) });

function copyIn(bytes) {
  const ptr = mod._malloc(bytes.length);
  mod.HEAPU8.set(bytes, ptr);
  return ptr;
}
const lod = readFileSync(lodPath);
const base = readFileSync(basePath);
const view = new DataView(base.buffer, base.byteOffset, base.byteLength);
const m = Number(view.getBigUint64(0, true)), t = Number(view.getBigUint64(8, true));
const posBytes = base.subarray(16, 16 + m * 24), valBytes = base.subarray(16 + m * 24, 16 + m * 28);
const triBytes = base.subarray(16 + m * 28, 16 + m * 28 + t * 12);
// A module instance with the file opened (lg_open) and the natively decoded base set: 0, or the
// failing call's status.
function openWithBase(module) {
  const put = (bytes) => { const q = module._malloc(bytes.length); module.HEAPU8.set(bytes, q); return q; };
  const pl = put(lod);
  let status = module._lg_open(pl, lod.length);
  module._free(pl);
  if (status !== 0) return status;
  const [bp, bv, bt] = [put(posBytes), put(valBytes), put(triBytes)];
  status = module._lg_set_base(bp, bv, m, bt, t);
  [bp, bv, bt].forEach((q) => module._free(q));
  return status;
}
if (openWithBase(mod) !== 0) {
  console.error('wasm: opening the file and setting the base failed:', mod.UTF8ToString(mod._lg_error()));
  process.exit(1);
}

const native = new Float64Array(readFileSync(nativePath).buffer.slice(0));
let failures = 0, passes = 0, offset = 0;
counts.forEach((c) => {
  const N = Number(c);
  const before = Number(mod._lg_vertices());
  const t0 = process.hrtime.bigint();
  const status = mod._lg_refine_to(N);
  const seconds = Number(process.hrtime.bigint() - t0) / 1e9;
  const records = N - before;
  if (records > 1000) console.log(`  ${records} records applied in ${seconds.toFixed(3)} s: ${(records / seconds).toFixed(0)} records/s (wasm, node)`);
  if (status !== 0) {
    console.error(`wasm: refine_to(${c}) failed:`, mod.UTF8ToString(mod._lg_error()));
    failures++;
    return;
  }
  const nv = Number(mod._lg_snapshot());
  const values = new Float64Array(mod.HEAPF64.buffer, mod._lg_values(), nv);
  let differ = 0, worst = 0;
  if (nv !== N) differ = N;
  for (let v = 0; v < nv && v < N; ++v) {
    const d = Math.abs(values[v] - native[offset + v]);
    if (values[v] !== native[offset + v]) differ++;
    worst = Math.max(worst, d);
  }
  offset += N;
  const ok = differ === 0;
  console.log(`N = ${c}: ${differ} of ${nv} values differ from native (max |difference| ${worst.toExponential(3)}) ${ok ? 'ok' : 'FAIL'}`);
  if (ok) passes++; else failures++;
});
// Bad input takes the error path (a C++ exception caught at the C ABI, which is how the module is
// built to unwind: -fwasm-exceptions): a clear message, and the module still works afterwards.
{
  const bad = Buffer.from(lod);
  bad[Math.floor(bad.length * 0.6)] ^= 0x5a;
  const p1 = copyIn(bad);
  let status = mod._lg_open(p1, bad.length);
  if (status === 0) status = mod._lg_refine_to(Number(mod._lg_full_vertices()));
  mod._free(p1);
  const message = mod.UTF8ToString(mod._lg_error());
  const named = /chunk|CRC|corrupt/i.test(message);
  console.log(`corrupt file: status ${status}, "${message}" ${status !== 0 && named ? 'ok' : 'FAIL'}`);
  if (status !== 0 && named) passes++; else failures++;
  const p2 = copyIn(lod);
  const again = mod._lg_open(p2, lod.length);
  mod._free(p2);
  const ok = again === 0 && Number(mod._lg_full_vertices()) > 0;
  console.log(`the module opens a good file after the error: ${ok ? 'ok' : 'FAIL'}`);
  if (ok) passes++; else failures++;
}
// The GPU mirror: what the worker sends the page (WasmRefiner.sync, packed by sliceRuns as
// stream_worker.js packs it) applied to arrays as the view applies it to its buffers must be the
// decoder's mesh after every step: the page draws only what it is told changed. Decoded in uneven
// steps with a sync after each, checked at several points against lg_snapshot (values as float32,
// triangles as a set).
{
  let status = openWithBase(mod);
  const n = Number(mod._lg_full_vertices());
  const refiner = new WasmRefiner(mod);
  let gpuValues = new Float32Array(0), gpuPositions = new Float32Array(0), gpuFaces = new Uint32Array(0);
  let slots = 0, mismatch = '';
  const grow = (a, size) => { if (a.length >= size) return a; const b = new a.constructor(Math.max(size, 2 * a.length)); b.set(a); return b; };
  const sync = () => {
    const u = refiner.sync();
    slots = u.slots;
    gpuValues = grow(gpuValues, u.vertices); gpuPositions = grow(gpuPositions, 3 * u.vertices); gpuFaces = grow(gpuFaces, 3 * slots);
    gpuPositions.set(u.positions.subarray(3 * u.firstNewVertex), 3 * u.firstNewVertex);
    for (const r of sliceRuns(u.valueRuns, u.values, 1, MAX_UPDATE_RUNS).ranges) gpuValues.set(r.data, r.first);
    for (const r of sliceRuns(u.faceRuns, u.faces, 3, MAX_UPDATE_RUNS).ranges) gpuFaces.set(r.data, 3 * r.first);
  };
  const check = (where) => {
    const nv = Number(mod._lg_snapshot());
    const values = new Float64Array(mod.HEAPF64.buffer, mod._lg_values(), nv);
    const positions = new Float64Array(mod.HEAPF64.buffer, mod._lg_positions(), 3 * nv);
    for (let v = 0; v < nv; ++v)
      if (gpuValues[v] !== Math.fround(values[v])) return `${where}: vertex ${v}'s value ${gpuValues[v]} on the GPU, ${Math.fround(values[v])} in the decoder`;
    for (let i = 0; i < 3 * nv; ++i)
      if (gpuPositions[i] !== Math.fround(positions[i])) return `${where}: position component ${i} differs`;
    const key = (a, b, c) => { const r = a <= b && a <= c ? [a, b, c] : b <= a && b <= c ? [b, c, a] : [c, a, b]; return r.join(','); };
    const tc = Number(mod._lg_triangle_count());
    const tris = new Uint32Array(mod.HEAPU32.buffer, mod._lg_triangles(), 3 * tc);
    const want = new Set(); for (let f = 0; f < tc; ++f) want.add(key(tris[3 * f], tris[3 * f + 1], tris[3 * f + 2]));
    const got = new Set(); let drawn = 0;
    for (let f = 0; f < slots; ++f) {
      const a = gpuFaces[3 * f], b = gpuFaces[3 * f + 1], c = gpuFaces[3 * f + 2];
      if (a === b && b === c) continue;  // a free slot: (0, 0, 0)
      drawn++; got.add(key(a, b, c));
    }
    if (drawn !== tc || got.size !== want.size || [...want].some((k) => !got.has(k)))
      return `${where}: the GPU draws ${drawn} triangles (${got.size} distinct), the decoder has ${tc}`;
    return '';
  };
  if (status === 0) sync();
  let v = m, step = 7, checks = 0;
  while (status === 0 && !mismatch && v < n) {
    v = Math.min(n, v + step);
    step = Math.min(5000, Math.ceil(step * 1.7));
    status = mod._lg_refine_to(v);
    if (status !== 0) break;
    sync();
    if (checks < 3 && (v - m) * 4 >= (n - m) * (checks + 1)) { mismatch = check(`at ${v} vertices`); checks++; }
  }
  if (status === 0 && !mismatch) mismatch = check(`at n = ${n}`);
  const ok = status === 0 && !mismatch;
  console.log(`the GPU mirror equals the decoder after every sync (${checks + 1} checks): ${ok ? 'ok' : `FAIL ${status !== 0 ? mod.UTF8ToString(mod._lg_error()) : mismatch}`}`);
  if (ok) passes++; else failures++;
}
// Two workers (web/README.md): a module instance in export mode reads every record, a second one
// applies the exported bytes in uneven parts and then the final chunk; its values at n must be the
// native decoder's, bit for bit (the last count given is n). The times show how the work splits.
{
  const n = Number(mod._lg_full_vertices());
  const reader = await createModule({ wasmBinary: readFileSync(wasmPath) });
  const applier = await createModule({ wasmBinary: readFileSync(wasmPath) });
  let status = openWithBase(reader) || openWithBase(applier);
  let exported = new Uint8Array(0), readSeconds = 0, applySeconds = 0;
  if (status === 0) {
    const a = new WasmRefiner(reader);
    a.setExport(true);
    const t0 = process.hrtime.bigint();
    status = reader._lg_refine_to(n);
    readSeconds = Number(process.hrtime.bigint() - t0) / 1e9;
    if (status === 0) exported = a.takeExported();
  }
  let message = status === 0 ? '' : 'setup';
  if (status === 0) {
    const b = new WasmRefiner(applier);
    let offset = 0, part = 1;
    const t0 = process.hrtime.bigint();
    try {
      while (offset < exported.length) {
        const { applied, consumed } = b.applyRecords(exported.subarray(offset), part);
        if (applied === 0) throw new Error(`no progress at byte ${offset}`);
        offset += consumed;
        part = (part * 7 + 3) % 4001 + 1;
      }
    } catch (e) {
      message = e.message;
    }
    applySeconds = Number(process.hrtime.bigint() - t0) / 1e9;
    if (!message && applier._lg_refine_to(n) !== 0) message = applier.UTF8ToString(applier._lg_error());
  }
  let differ = -1;
  if (!message) {
    const nv = Number(applier._lg_snapshot());
    const values = new Float64Array(applier.HEAPF64.buffer, applier._lg_values(), nv);
    const want = native.subarray(native.length - n);
    differ = nv === n ? 0 : n;
    for (let v = 0; v < nv && v < n; ++v) if (values[v] !== want[v]) differ++;
  }
  const ok = !message && differ === 0;
  const records = n - m;
  console.log(`two instances (one reads, one applies ${exported.length} bytes of records): ${ok ? 'ok' : `FAIL ${message || `${differ} values differ`}`}` +
    (records > 1000 ? `; reading ${(records / readSeconds).toFixed(0)} records/s, applying ${(records / applySeconds).toFixed(0)} records/s` : ''));
  if (ok) passes++; else failures++;
}
console.log(`wasm refiner: ${passes} passed, ${failures} failed`);
process.exit(failures === 0 ? 0 : 1);
