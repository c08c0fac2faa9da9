// Runs the WebAssembly stream decoder under node on a .lod built natively, with the base mesh the
// native side decoded with Draco, and compares its values with the native decoder's at several
// vertex counts: bit-identical (the same code, scalar floating point on both sides).
//   node compare_wasm.mjs refiner.mjs refiner.wasm FILE.lod base.bin native.bin N [N...]
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';

const [moduleJs, wasmPath, lodPath, basePath, nativePath, ...counts] = process.argv.slice(2);
const { default: createModule } = await import(pathToFileURL(moduleJs).href);
const mod = await createModule({ wasmBinary: readFileSync(wasmPath) });

function copyIn(bytes) {
  const ptr = mod._malloc(bytes.length);
  mod.HEAPU8.set(bytes, ptr);
  return ptr;
}
const lod = readFileSync(lodPath);
let ptr = copyIn(lod);
if (mod._lg_open(ptr, lod.length) !== 0) {
  console.error('wasm: lg_open failed:', mod.UTF8ToString(mod._lg_error()));
  process.exit(1);
}
mod._free(ptr);
const base = readFileSync(basePath);
const view = new DataView(base.buffer, base.byteOffset, base.byteLength);
const m = Number(view.getBigUint64(0, true)), t = Number(view.getBigUint64(8, true));
const posBytes = base.subarray(16, 16 + m * 24), valBytes = base.subarray(16 + m * 24, 16 + m * 28);
const triBytes = base.subarray(16 + m * 28, 16 + m * 28 + t * 12);
const [pp, vp, tp] = [copyIn(posBytes), copyIn(valBytes), copyIn(triBytes)];
if (mod._lg_set_base(pp, vp, m, tp, t) !== 0) {
  console.error('wasm: lg_set_base failed:', mod.UTF8ToString(mod._lg_error()));
  process.exit(1);
}
[pp, vp, tp].forEach((p) => mod._free(p));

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
console.log(`wasm refiner: ${passes} passed, ${failures} failed`);
process.exit(failures === 0 ? 0 : 1);
