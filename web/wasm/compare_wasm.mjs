// Runs the WebAssembly refiner under node on a .lod built natively and compares its values with the
// native refiner's at several vertex counts: identical within 1e-12 relative to the value range.
//   node compare_wasm.mjs refiner.mjs refiner.wasm FILE.lod native.bin N [N...]
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';

const [moduleJs, wasmPath, lodPath, nativePath, ...counts] = process.argv.slice(2);
const { default: createModule } = await import(pathToFileURL(moduleJs).href);
const mod = await createModule({ wasmBinary: readFileSync(wasmPath) });

const lod = readFileSync(lodPath);
const ptr = mod._malloc(lod.length);
mod.HEAPU8.set(lod, ptr);
if (mod._lg_open(ptr, lod.length) !== 0) {
  console.error('wasm: lg_open failed:', mod.UTF8ToString(mod._lg_error()));
  process.exit(1);
}
mod._free(ptr);
const n = Number(mod._lg_full_vertices());
const native = new Float64Array(readFileSync(nativePath).buffer.slice(0));
let failures = 0, passes = 0;
let lo = Infinity, hi = -Infinity;
for (let i = 0; i < n; ++i) { lo = Math.min(lo, native[i]); hi = Math.max(hi, native[i]); }
const range = Math.max(hi - lo, 1e-300);
counts.forEach((c, index) => {
  const before = Number(mod._lg_vertices());
  const t0 = process.hrtime.bigint();
  const status = mod._lg_refine_to(Number(c));
  const seconds = Number(process.hrtime.bigint() - t0) / 1e9;
  const records = Number(c) - before;
  if (records > 1000) console.log(`  ${records} records applied in ${seconds.toFixed(3)} s: ${(records / seconds).toFixed(0)} records/s (wasm, node)`);
  if (status !== 0) {
    console.error(`wasm: refine_to(${c}) failed:`, mod.UTF8ToString(mod._lg_error()));
    failures++;
    return;
  }
  const values = new Float64Array(mod.HEAPF64.buffer, mod._lg_values(), n);
  let worst = 0;
  for (let v = 0; v < n; ++v) worst = Math.max(worst, Math.abs(values[v] - native[index * n + v]));
  const rel = worst / range;
  const ok = rel <= 1e-12;
  console.log(`N = ${c}: max |wasm - native| = ${worst.toExponential(3)} (${rel.toExponential(3)} of the range) ${ok ? 'ok' : 'FAIL'}`);
  if (ok) passes++; else failures++;
});
console.log(`wasm refiner: ${passes} passed, ${failures} failed`);
process.exit(failures === 0 ? 0 : 1);
