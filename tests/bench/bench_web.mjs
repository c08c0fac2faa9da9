// bench_web: the browser client in headless Chromium against `lodglobe serve` on loopback, ETOPO5
// on the level-8 icosphere (or --level L). Measures: navigation → first rendered base mesh,
// navigation → fully refined globe, records applied per second by the browser's refiner (in the
// worker: per second of decoding, and per second of wall time), and frame times while refining
// (requestAnimationFrame intervals on the main thread). Prints the figures, writes CSV and two
// screenshots (the refined globe, compare mode).
//   node tests/bench/bench_web.mjs --lodglobe build/server/lodglobe --web build/web/dist \
//        --chromium /usr/bin/chromium --out build/bench [--level 8] [--lod FILE] [--loads 7] [--workers 1]
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { parseArgs, buildLod, startServer, launchBrowser, waitFor } from '../e2e/harness.mjs';

const args = parseArgs(process.argv.slice(2));
const level = Number(args.level ?? 8);
// --workers 1: the page decodes in one worker instead of two (web/README.md, "Two workers").
const workersParam = args.workers ? `&workers=${Number(args.workers)}` : '';
const out = path.resolve(args.out ?? 'build/bench');
const data = path.join(out, `bench_web-data-l${level}`);
fs.mkdirSync(data, { recursive: true });
// The demo's hierarchy (Makefile, demo-data): what a user of `make demo` streams.
const lod = path.join(data, `etopo5-l${level}-l2-k1.lod`);
if (args.lod) fs.copyFileSync(args.lod, lod);
const demoArgs = ['--grid', '/usr/share/ferret-vis/data/etopo5.cdf:ROSE', '--icosphere', String(level),
  '--keep-isovalue', '0', '--locks', 'tiered', '--unlock-below', '2x', '--base-vertices', '4000', '--max-error', '0.5',
  '--cost', 'l2', '--cost-refresh', 'lazy', '--k', '1'];
// Rebuilt when missing or made with other options (an older demo's file), unless given with --lod.
const madeWith = (file) => {
  try {
    return JSON.parse(execFileSync(args.lodglobe, ['info', '--json', file], { encoding: 'utf8' })).command ?? '';
  } catch { return ''; }
};
if (!args.lod && !(fs.existsSync(lod) && madeWith(lod).includes(` ${demoArgs.join(' ')} `))) {
  console.log(`building ${lod} (ETOPO5, icosphere level ${level}, as make demo does; minutes at level 8)`);
  const t0 = Date.now();
  buildLod(args.lodglobe, demoArgs, lod);
  console.log(`  built in ${((Date.now() - t0) / 1000).toFixed(1)} s`);
}
const id = path.basename(lod, '.lod');
const server = await startServer({ lodglobe: args.lodglobe, data, web: args.web });
const info = await (await fetch(`${server.url}/api/v1/datasets/${id}`)).json();
if (!info.n) throw new Error(`the server does not list ${id}: ${JSON.stringify(info)}`);
const browser = await launchBrowser(args.chromium ?? '/usr/bin/chromium');
const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
// Every animation frame's timestamp from the start, for frame times while refining.
await page.addInitScript(() => {
  window.__frames = [];
  const tick = (t) => { window.__frames.push(t); requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
});
const state = () => page.evaluate(() => window.lodglobe.state());

const t0 = Date.now();
await page.goto(`${server.url}/?dataset=${id}${workersParam}`);
const base = await waitFor('the base mesh', async () => { const s = await state(); return s.timings.baseShownMs && s; }, 60000, 20);
// Refined when the page has drawn the frame with the final update (completeShownMs); completeMs is
// when it learnt that the worker was complete.
const done = await waitFor('the refined globe', async () => { const s = await state(); return s.worker?.complete && s.timings.completeShownMs && s; }, 600000, 50);
const wallS = (Date.now() - t0) / 1000;
// The animation-frame timestamps while refining; the intervals between them are the frame times.
const stamps = await page.evaluate(([from, to]) => window.__frames.filter((t) => t >= from && t <= to),
  [base.timings.baseShownMs, done.timings.completeMs]);
const frames = stamps.slice(1).map((t, i) => t - stamps[i]);
const sorted = [...frames].sort((a, b) => a - b);
// The longest frames with when they ended (ms since navigation), to set beside the buffer growths.
const longFrames = frames.map((d, i) => [Math.round(stamps[i + 1]), Math.round(d)]).sort((a, b) => b[1] - a[1]).slice(0, 5);
const pct = (p) => sorted[Math.min(sorted.length - 1, Math.floor(p * sorted.length))] ?? 0;
const records = info.n - info.m;
const refineS = (done.timings.completeMs - base.timings.baseShownMs) / 1000;
const fig = {
  level,
  n: info.n,
  m: info.m,
  stream_bytes: info.bytes,
  base_shown_ms: base.timings.baseShownMs,
  complete_ms: done.timings.completeMs,
  complete_shown_ms: done.timings.completeShownMs,
  refine_s: refineS,
  records,
  records_per_s_wall: records / refineS,
  records_per_s_decoder: done.worker.decodeRecordsPerSecond,
  workers: done.worker.workers ?? 1,
  gpu_updates: done.worker.updatesPosted ?? 0,
  update_interval_end_ms: done.worker.updateIntervalMs ?? 0,
  frames: frames.length,
  frame_mean_ms: frames.reduce((a, b) => a + b, 0) / Math.max(1, frames.length),
  frame_p50_ms: pct(0.5),
  frame_p95_ms: pct(0.95),
  frame_max_ms: sorted[sorted.length - 1] ?? 0,
  navigation_to_done_wall_s: wallS,
};
await page.waitForTimeout(500);
// Turning the refined globe: the view redraws the whole mesh in every frame for 3 s (as while the
// camera moves); the frame intervals are the draw's cost on this machine's rasterizer.
const redraws = await page.evaluate(() => new Promise((resolve) => {
  const view = window.lodglobe.app.view, out = [];
  let last = null;
  const end = performance.now() + 3000;
  const tick = (t) => {
    if (last != null) out.push(t - last);
    last = t;
    view.dirty = true;
    if (t < end) requestAnimationFrame(tick); else resolve(out);
  };
  requestAnimationFrame(tick);
}));
const redrawSorted = [...redraws].sort((a, b) => a - b);
fig.redraw_frames = redraws.length;
fig.redraw_median_ms = redrawSorted[redrawSorted.length >> 1] ?? 0;
fig.redraw_mean_ms = redraws.reduce((a, b) => a + b, 0) / Math.max(1, redraws.length);
await page.screenshot({ path: path.join(out, `bench_web-refined-l${level}.png`) });
await page.screenshot({ path: path.join(out, `bench_web-refined-l${level}.jpg`), type: 'jpeg', quality: 82 });
console.log(`bench_web: ETOPO5 level ${level}, n = ${fig.n.toLocaleString()}, base m = ${fig.m.toLocaleString()}, stream ${(fig.stream_bytes / 1e6).toFixed(2)} MB`);
console.log(`  navigation → base mesh drawn      ${fig.base_shown_ms.toFixed(0)} ms`);
// Where the start-up time went (ms since navigation): the page's steps, the worker's, the first draws.
// The marks of window.lodglobe.state().timings, [label, key], for this line and the medians below.
const PAGE_STEPS = [['script', 'scriptStartMs'], ['view module', 'viewModuleMs'], ['view created', 'viewCreatedMs'],
  ['shader compiled', 'compiledMs'], ['data sets', 'datasetsMs'], ['metadata', 'detailMs'], ['view ready', 'viewAllocatedMs'],
  ['first update', 'firstUpdateMs']];
const WORKER_STEPS = [['started', 'workerStarted'], ['wasm', 'wasmLoaded'], ['draco', 'dracoLoaded'], ['open', 'open'],
  ['hello', 'hello'], ['base received', 'baseReceived'], ['decoded', 'baseDecoded'], ['posted', 'baseUpdatePosted']];
// "label ms, label ms, ..." with value(key) for each step ('–' when a mark is missing).
const listSteps = (steps, value) => steps.map(([label, key]) => {
  const x = value(key);
  return `${label} ${x == null ? '–' : Math.round(x)}`;
}).join(', ');
const t = base.timings;
console.log(`    page: ${listSteps(PAGE_STEPS, (k) => t[k])}`);
console.log(`    worker: ${listSteps(WORKER_STEPS, (k) => t.worker?.[k])}`);
console.log(`    first draws [start, ms]: ${JSON.stringify(base.firstRenders ?? [])}`);
console.log(`  navigation → fully refined        ${(fig.complete_shown_ms / 1000).toFixed(2)} s (drawn; the page knew it complete at ${(fig.complete_ms / 1000).toFixed(2)} s)`);
console.log(`  refiner (${fig.workers} worker${fig.workers > 1 ? 's' : ''})               ${fig.records_per_s_decoder.toFixed(0)} records/s of decoding, ${fig.records_per_s_wall.toFixed(0)} records/s wall`);
console.log(`    GPU updates posted by the worker: ${fig.gpu_updates} (at least ${Math.round(fig.update_interval_end_ms)} ms apart by the end: the view's data-draw interval)`);
console.log(`    longest frames [end, ms]: ${JSON.stringify(longFrames)}; GPU buffer growths [at, vertices, slots]: ${JSON.stringify(done.growths ?? [])}; complete at ${Math.round(fig.complete_ms)}`);
console.log(`  frame time turning the full globe median ${fig.redraw_median_ms.toFixed(1)} ms, mean ${fig.redraw_mean_ms.toFixed(1)} (${fig.redraw_frames} frames in 3 s, every frame a draw of ${(2 * fig.n - 4).toLocaleString()} triangles)`);
console.log(`  frame time while refining         mean ${fig.frame_mean_ms.toFixed(1)} ms, p50 ${fig.frame_p50_ms.toFixed(1)}, p95 ${fig.frame_p95_ms.toFixed(1)}, max ${fig.frame_max_ms.toFixed(1)} (${fig.frames} frames)`);
// The first render again on fresh page loads (the stream stops at the base: ?target=v:m), because
// one load's figure moves by a few hundred ms with this machine's load: the median of --loads.
// The refined page is closed first: its 655k-vertex globe would share the CPU with every load.
// Beside each load, alternating, the floor: a page of a few lines that only creates a WebGL2
// context on a canvas of the view's size and, in its first animation frame, draws 8,000 triangles
// (the base's face count) with a trivial shader; its time is taken where the client's is, when the
// draw call returns. No page that draws with WebGL here can show anything sooner.
await page.close();
const FLOOR_HTML = `<!doctype html><body style="margin:0;background:#0b0f17"><canvas id="c" style="width:980px;height:800px"></canvas><script>
const c = document.getElementById('c'); c.width = 980; c.height = 800;
const gl = c.getContext('webgl2');
const shader = (type, src) => { const s = gl.createShader(type); gl.shaderSource(s, '#version 300 es\\n' + src); gl.compileShader(s); return s; };
const prog = gl.createProgram();
gl.attachShader(prog, shader(gl.VERTEX_SHADER, 'in vec2 p; in float v; out float w; void main() { w = v; gl_Position = vec4(p, 0.0, 1.0); }'));
gl.attachShader(prog, shader(gl.FRAGMENT_SHADER, 'precision highp float; in float w; out vec4 o; void main() { o = vec4(w, 0.5, 1.0 - w, 1.0); }'));
gl.bindAttribLocation(prog, 0, 'p'); gl.bindAttribLocation(prog, 1, 'v'); gl.linkProgram(prog);
const rings = 40, segs = 100, data = [];
const at = (r, a) => [0.75 * r * Math.cos(a) * 800 / 980, 0.75 * r * Math.sin(a), r];
for (let i = 0; i < rings; i++) for (let j = 0; j < segs; j++) {
  const a0 = 2 * Math.PI * j / segs, a1 = 2 * Math.PI * (j + 1) / segs, r0 = i / rings, r1 = (i + 1) / rings;
  data.push(...at(r0, a0), ...at(r1, a0), ...at(r1, a1), ...at(r0, a0), ...at(r1, a1), ...at(r0, a1));
}
const buf = gl.createBuffer(); gl.bindBuffer(gl.ARRAY_BUFFER, buf); gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(data), gl.STATIC_DRAW);
gl.enableVertexAttribArray(0); gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 12, 0);
gl.enableVertexAttribArray(1); gl.vertexAttribPointer(1, 1, gl.FLOAT, false, 12, 8);
requestAnimationFrame(() => {
  gl.clearColor(0.04, 0.06, 0.09, 1); gl.clear(gl.COLOR_BUFFER_BIT); gl.useProgram(prog);
  gl.drawArrays(gl.TRIANGLES, 0, data.length / 3);
  window.floorMs = performance.now();
});
</script>`;
const floorUrl = `${server.url}/__bench_web_floor.html`;
const loads = [], floors = [], loadTimings = [];
for (let i = 0; i < Number(args.loads ?? 7); ++i) {
  const p = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  await p.goto(`${server.url}/?dataset=${id}&target=v:${info.m}${workersParam}`);
  const s = await waitFor('the base mesh', async () => { const x = await p.evaluate(() => window.lodglobe.state()); return x.timings.baseShownMs && x; }, 60000, 20);
  loads.push(s.timings.baseShownMs);
  loadTimings.push({ ...s.timings, firstDraw: s.firstRenders?.[0]?.[1] });
  await p.close();
  const f = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  await f.route(floorUrl, (route) => route.fulfill({ contentType: 'text/html', body: FLOOR_HTML }));  // never reaches the server
  await f.goto(floorUrl);
  floors.push(await waitFor('the floor page\'s frame', () => f.evaluate(() => window.floorMs), 60000, 20));
  await f.close();
}
const byTime = [...loads].sort((a, b) => a - b);
fig.base_shown_loads = loads.length;
fig.base_shown_median_ms = byTime[byTime.length >> 1] ?? 0;
fig.base_shown_min_ms = byTime[0] ?? 0;
fig.base_shown_max_ms = byTime[byTime.length - 1] ?? 0;
const floorSorted = [...floors].sort((a, b) => a - b);
fig.floor_median_ms = floorSorted[floorSorted.length >> 1] ?? 0;
if (loads.length) {
  console.log(`  navigation → base mesh drawn, ${loads.length} more page loads: median ${fig.base_shown_median_ms.toFixed(0)} ms, min ${fig.base_shown_min_ms.toFixed(0)}, max ${fig.base_shown_max_ms.toFixed(0)} (${loads.map((x) => x.toFixed(0)).join(' ')})`);
  // Each step's median over the loads (ms since navigation): where the first render's time goes,
  // steadier than the single cold load's breakdown above.
  const med = (get) => {
    const xs = loadTimings.map(get).filter((x) => x != null).sort((a, b) => a - b);
    return xs.length ? xs[xs.length >> 1] : null;
  };
  console.log(`    medians — page: ${listSteps([...PAGE_STEPS, ['first draw', 'firstDraw']], (k) => med((x) => x[k]))} ms long`);
  console.log(`      worker: ${listSteps(WORKER_STEPS, (k) => med((x) => x.worker?.[k]))}`);
  console.log(`  the floor, loaded after each: a bare WebGL2 page's first frame of 8,000 triangles: median ${fig.floor_median_ms.toFixed(0)} ms, min ${floorSorted[0].toFixed(0)}, max ${floorSorted.at(-1).toFixed(0)} (${floors.map((x) => x.toFixed(0)).join(' ')}); target for the client: 300 ms`);
}
const csv = path.join(out, 'bench_web.csv');
fs.writeFileSync(csv, `${Object.keys(fig).join(',')}\n${Object.values(fig).map((v) => (typeof v === 'number' ? +v.toFixed(3) : v)).join(',')}\n`);
console.log(`  CSV: ${csv}`);

// Compare mode where it shows something: a shared link to 2 % of the vertices, side by side. Slow
// the first time at level 8: the server makes /mesh?vertices=n&format=json (78 MB) uncached.
const compareAt = Math.max(info.m, Math.round(0.02 * info.n));
const page2 = await browser.newPage({ viewport: { width: 1280, height: 800 } });
await page2.goto(`${server.url}/?dataset=${id}&target=v:${compareAt}&compare=split&cam=35,15,2.4${workersParam}`);
await waitFor('compare values', async () => {
  const s2 = await page2.evaluate(() => window.lodglobe.state());
  return s2.finalValuesLoaded && s2.worker?.atTarget;
}, 400000, 500);
await page2.waitForTimeout(800);
await page2.screenshot({ path: path.join(out, `bench_web-compare-l${level}.png`) });
await page2.screenshot({ path: path.join(out, `bench_web-compare-l${level}.jpg`), type: 'jpeg', quality: 82 });
await browser.close();
await server.stop();


