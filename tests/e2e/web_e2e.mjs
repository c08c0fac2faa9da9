// End to end: the browser client (build/web/dist) against a real `lodglobe serve` on loopback, in
// headless Debian Chromium. Builds three small data sets (ETOPO20 on the level-4 icosphere, a planar
// random set, COADS sea-surface temperature on level 5 and on a planar window), then checks: the page loads with WebGL2, the base mesh is drawn (coloured pixels),
// a target is reached exactly and the refiner's values equal the server's /mesh at that count,
// pause holds, a killed server is survived by resuming from the last record (restart on the same
// port), the stream completes with the vertex count shown = n, compare mode, the hover readout, the
// flat view, no data shown as such (sea-surface temperature over land), and the messages for an
// unknown data set and an unreachable server.
//   node web_e2e.mjs --lodglobe BIN --web DIST --chromium /usr/bin/chromium --out DIR
import fs from 'node:fs';
import path from 'node:path';
import { parseArgs, buildLod, startServer, launchBrowser, waitFor, Checks } from './harness.mjs';

const args = parseArgs(process.argv.slice(2));
const out = path.resolve(args.out ?? 'build/web');
const shots = path.join(out, 'screenshots');
const data = path.join(out, 'e2e-data');
fs.mkdirSync(shots, { recursive: true });
fs.rmSync(data, { recursive: true, force: true });
fs.mkdirSync(data, { recursive: true });
const checks = new Checks();
const grid = '/usr/share/ferret-vis/data/etopo20.cdf:ROSE';

console.log('building the test data sets');
buildLod(args.lodglobe, ['--grid', grid, '--icosphere', '4', '--keep-isovalue', '0', '--locks', 'tiered',
  '--base-vertices', '300', '--chunk-records', '256'], path.join(data, 'tiny.lod'));
buildLod(args.lodglobe, ['--grid', grid, '--planar-random', '1500', '--window=-30,30,-20,20', '--keep-isovalue', '0',
  '--chunk-records', '256'], path.join(data, 'plane.lod'));
// Sea-surface temperature, whose land (and unobserved sea) the grid does not cover: a no-data mask.
buildLod(args.lodglobe, ['--grid', '/usr/share/ferret-vis/data/coads_climatology.cdf:SST:6', '--icosphere', '5',
  '--max-error', '0.01', '--base-vertices', '400', '--chunk-records', '1024'], path.join(data, 'sst.lod'));
buildLod(args.lodglobe, ['--grid', '/usr/share/ferret-vis/data/coads_climatology.cdf:SST:6', '--planar-random', '3000',
  '--window=-30,60,-40,50', '--max-error', '0.01', '--chunk-records', '1024'], path.join(data, 'sst-plane.lod'));
// Geoid heights (EGM96 from proj-data, a GTX grid): metres crossing 0 that are not a coastline.
buildLod(args.lodglobe, ['--grid', '/usr/share/proj/egm96_15.gtx', '--icosphere', '4', '--max-error', '0.01',
  '--base-vertices', '300', '--chunk-records', '1024'], path.join(data, 'geoid.lod'));

const serverLog = [];
let server = await startServer({ lodglobe: args.lodglobe, data, web: args.web, log: (s) => serverLog.push(s) });
const port = server.port;
const base = server.url;
const browser = await launchBrowser(args.chromium ?? '/usr/bin/chromium');
const context = await browser.newContext({ viewport: { width: 1100, height: 700 } });
const page = await context.newPage();
const pageErrors = [];
page.on('pageerror', (e) => pageErrors.push(String(e)));
page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(m.text()); });

const state = (values = false) => page.evaluate((v) => window.lodglobe.state({ values: v }), values);
const fetchMesh = async (id, n) => {
  const r = await fetch(`${base}/api/v1/datasets/${id}/mesh?vertices=${n}&format=json`);
  return r.json();
};
const info = await (await fetch(`${base}/api/v1/datasets/tiny`)).json();
const { n, m } = info;
const range = info.metadata.values.max - info.metadata.values.min;
console.log(`tiny: n = ${n}, m = ${m}, ${info.chunk_count} chunks; server at ${base}`);

function maxDifference(a, b) {
  if (a.length !== b.length) return Infinity;
  let worst = 0;
  for (let i = 0; i < a.length; ++i) worst = Math.max(worst, Math.abs(a[i] - b[i]));
  return worst;
}
// The view's GPU buffers (what is drawn): values and positions of the first `count` vertices and
// the face slots in use; canonical() makes a face list comparable (rotated to its smallest id,
// sorted, free slots (0, 0, 0) dropped), f32 rounds as a Float32Array does.
const gpuBuffers = (count) => page.evaluate((c) => {
  const v = window.lodglobe.app.view;
  return { values: Array.from(v.values.array.subarray(0, c)), positions: Array.from(v.positions.array.subarray(0, 3 * c)),
    faces: Array.from(v.index.array.subarray(0, 3 * v.slots)) };
}, count);
const canonical = (flat) => {
  const out = [];
  for (let i = 0; i < flat.length; i += 3) {
    const t = [flat[i], flat[i + 1], flat[i + 2]];
    if (t[0] === t[1]) continue;
    const r = t.indexOf(Math.min(...t));
    out.push(`${t[r]},${t[(r + 1) % 3]},${t[(r + 2) % 3]}`);
  }
  return out.sort().join(';');
};
const f32 = (xs) => xs.map((x) => Math.fround(x));
// The GPU buffers against a /mesh answer: [values' max difference, positions', same triangles].
const gpuAgainst = async (mesh, count) => {
  const gpu = await gpuBuffers(count);
  return [maxDifference(gpu.values, f32(mesh.values)), maxDifference(gpu.positions, f32(mesh.positions.flat())),
    canonical(gpu.faces) === canonical(mesh.triangles.flat())];
};
const atVertices = (count) => async () => {
  const s = await state();
  return s.worker && s.worker.vertices === count && s.worker.atTarget && s;
};
const isComplete = async () => {
  const s = await state();
  return s.worker?.complete && s;
};
// Opens `query` (a data set and what else the URL says), waits until its stream is complete and
// gives the page 300 ms to draw the last update; the page's state then.
const openComplete = async (query, what) => {
  await page.goto(`${base}/?${query}`);
  const s = await waitFor(what, isComplete, 30000);
  await page.waitForTimeout(300);
  return s;
};
// The vertex count the panel shows ("2,562 / 2,562" → 2562).
const shownCount = (s) => Number(s.shownVertices.split('/')[0].replace(/[^0-9]/g, ''));

await checks.step('base mesh', async () => {
  await page.goto(`${base}/?dataset=tiny&target=v:${m}`);
  await waitFor('the base mesh', atVertices(m), 30000);
  const webgl2 = await page.evaluate(() => {
    const gl = window.lodglobe.app.view?.renderer.getContext();
    return !!gl && typeof WebGL2RenderingContext !== 'undefined' && gl instanceof WebGL2RenderingContext && !gl.isContextLost();
  });
  checks.ok(webgl2, 'WebGL2 context exists');
  await page.waitForTimeout(300);
  const px = await page.evaluate(() => window.lodglobe.countColouredPixels());
  checks.ok(px.coloured > 0.05 * px.total, 'base mesh rendered (coloured pixels)', `${px.coloured} of ${px.total}`);
  // The panel is laid out only after the first frame (main.js, revealPanel): it must be shown now.
  const panel = await page.evaluate(() => ({ starting: document.getElementById('panel').classList.contains('starting'),
    width: document.getElementById('st-vertices').getBoundingClientRect().width }));
  checks.ok(!panel.starting && panel.width > 0, 'the panel is shown once the base is drawn', JSON.stringify(panel));
  await page.screenshot({ path: path.join(shots, 'base.png') });
  const s = await state(true);
  const server0 = await fetchMesh('tiny', m);
  const d = maxDifference(s.worker.values, server0.values);
  checks.ok(d <= 1e-9 * range, 'base values equal the server mesh at m', `max |difference| ${d}`);
  // What the GPU buffers hold: the base is posted from Draco's arrays before the decoder has it
  // (worker/stream_worker.js, postBaseUpdate), so they must be the server's mesh as float32 — the
  // positions and values in stream order and the same triangles (in any slot order and rotation).
  const [dv, dp, sameFaces] = await gpuAgainst(server0, m);
  checks.ok(dv === 0 && dp === 0 && sameFaces, 'the GPU buffers hold the server mesh at m (float32 values and positions, the same triangles)',
    `values ${dv}, positions ${dp}, faces ${sameFaces}`);
});

const mid = Math.round((m + n) / 2);
await checks.step('target', async () => {
  await page.fill('#target-value', String(mid));
  await page.click('#target-go');
  const s = await waitFor(`the target ${mid}`, atVertices(mid), 30000);
  checks.ok(s.worker.vertices === mid, 'stops exactly at the target', `${s.worker.vertices}`);
  const vs = await state(true);
  const serverMid = await fetchMesh('tiny', mid);
  const d = maxDifference(vs.worker.values, serverMid.values);
  checks.ok(d <= 1e-9 * range, `refiner values at N = ${mid} equal /mesh?vertices=${mid}`, `max |difference| ${d}`);
  await page.waitForTimeout(200);
  await page.screenshot({ path: path.join(shots, 'midway.png') });
  checks.ok(new URL(page.url()).searchParams.get('target') === `v:${mid}`, 'the target is in the URL', page.url());
  // A typo is reported, and the target stays (it used to mean 'all of them').
  await page.fill('#target-value', 'lots');
  await page.click('#target-go');
  await page.waitForTimeout(500);
  const typo = await page.evaluate(() => ({ text: document.querySelector('#messages [data-key="target"]')?.textContent ?? '',
    shown: !document.getElementById('messages').hidden }));
  const after = await state();
  checks.ok(typo.shown && /"lots" is not a vertex count/.test(typo.text) && after.worker.vertices === mid &&
    after.worker.targetVertices === mid && new URL(page.url()).searchParams.get('target') === `v:${mid}`,
  'a target that is not a number is reported and changes nothing', `${JSON.stringify(typo)}, ${after.worker.vertices} / ${after.worker.targetVertices}`);
});

await checks.step('pause, server killed, resume', async () => {
  await page.click('#pause');
  await page.selectOption('#target-kind', 'v');
  await page.fill('#target-value', String(n));
  await page.click('#target-go');
  const v1 = (await state()).worker.vertices;
  await page.waitForTimeout(800);
  const v2 = (await state()).worker.vertices;
  checks.ok(v1 === v2 && v2 < n, 'pause holds the refinement', `${v1} → ${v2}`);
  await server.kill();
  const lost = await waitFor('the connection-lost message', async () => {
    const s = await state();
    return s.messages.find((x) => x.key === 'connection' && /lost/i.test(x.text));
  }, 15000);
  checks.ok(!!lost, 'connection loss is shown', lost?.text);
  await page.waitForTimeout(600);
  server = await startServer({ lodglobe: args.lodglobe, data, web: args.web, port, log: (s) => serverLog.push(s) });
  await page.click('#resume');
  const s = await waitFor('the complete stream', isComplete, 60000);
  checks.ok(s.worker.reconnects >= 1 && s.worker.lastFrom > 0, 'resumed with from = last record received', `reconnects ${s.worker.reconnects}, from ${s.worker.lastFrom}`);
  checks.ok(!s.messages.some((x) => x.key === 'connection'), 'the connection message is cleared');
  checks.ok(shownCount(s) === n, 'the vertex count shown equals n', s.shownVertices);
  const full = await fetchMesh('tiny', n);
  // The incremental GPU updates (merged runs, posted at the view's pace) add up to the full mesh;
  // the page has applied the last one when it knows the stream complete.
  await waitFor('the page to know the stream complete', async () => (await state()).timings.completeMs, 10000);
  const [gv, gp, gf] = await gpuAgainst(full, n);
  checks.ok(gv === 0 && gp === 0 && gf, 'the GPU buffers hold the server mesh at n after the incremental updates', `values ${gv}, positions ${gp}, faces ${gf}`);
  const vs = await state(true);
  const d = maxDifference(vs.worker.values, full.values);
  checks.ok(d <= 1e-9 * range, 'final values equal /mesh?vertices=n', `max |difference| ${d}`);
  checks.ok(vs.worker.workers === 2, 'decoded by two workers (one reads the records, one applies them)', `${vs.worker.workers}`);
  await page.waitForTimeout(200);
  await page.screenshot({ path: path.join(shots, 'full.png') });
  // Compare mode once the stream is complete: the decoder's own values, without asking the server.
  await page.selectOption('#compare', 'final');
  await waitFor('the final values', async () => (await state()).finalValuesLoaded, 20000);
  const c = await state(true);
  const dc = maxDifference(c.worker.finalValues, full.values);
  checks.ok(c.worker.finalValuesSource === 'decoder' && dc === 0, 'compare on a complete stream: the decoder\'s values, equal to the server\'s',
    `source ${c.worker.finalValuesSource}, max |difference| ${dc}`);
  await page.selectOption('#compare', 'off');
});

await checks.step('one worker (?workers=1) decodes the same values', async () => {
  await page.goto(`${base}/?dataset=tiny&workers=1`);
  const s = await waitFor('the complete stream', isComplete, 30000);
  const full = await fetchMesh('tiny', n);
  const vs = await state(true);
  const d = maxDifference(vs.worker.values, full.values);
  checks.ok(vs.worker.workers === 1 && s.worker.complete && d <= 1e-9 * range, 'one worker: complete, values equal /mesh?vertices=n',
    `${vs.worker.workers} worker(s), max |difference| ${d}`);
});

await checks.step('a lower target decodes again from the base', async () => {
  // A fresh page whose stream completes, compare mode never asked for.
  await page.goto(`${base}/?dataset=tiny`);
  const before = await waitFor('the complete stream', isComplete, 30000);
  const low = Math.round((m + mid) / 2);
  const serverFull0 = await fetchMesh('tiny', n);
  await page.selectOption('#target-kind', 'v');
  await page.fill('#target-value', String(low));
  await page.click('#target-go');
  const s = await waitFor(`the lower target ${low}`, atVertices(low), 30000);
  checks.ok(before.worker.complete && s.worker.rewinds === before.worker.rewinds + 1 && !s.worker.complete,
    'a target below the vertices present starts again from the base', `rewinds ${before.worker.rewinds} → ${s.worker.rewinds}`);
  const vs = await state(true);
  const serverLow = await fetchMesh('tiny', low);
  const d = maxDifference(vs.worker.values, serverLow.values);
  checks.ok(d <= 1e-9 * range, `after it the values equal /mesh?vertices=${low}`, `max |difference| ${d}`);
  checks.ok(vs.worker.bytes === before.worker.bytes, 'nothing is downloaded again', `${before.worker.bytes} → ${vs.worker.bytes} bytes`);
  checks.ok(vs.stateText === 'at target' && shownCount(vs) === low,
    'the panel shows the lower count, at target', `${vs.shownVertices}, ${vs.stateText}`);
  await page.waitForTimeout(300);
  const px = await page.evaluate(() => window.lodglobe.countColouredPixels());
  checks.ok(px.coloured > 0.05 * px.total, 'the coarser mesh is drawn', `${px.coloured} of ${px.total}`);
  // Compare mode at the lower count: the values the complete decoder held, kept across the rewind.
  await page.selectOption('#compare', 'final');
  await waitFor('the final values', async () => (await state()).finalValuesLoaded, 20000);
  const c = await state(true);
  const dc = maxDifference(c.worker.finalValues, serverFull0.values.slice(0, low));
  checks.ok(c.worker.finalValuesSource === 'decoder' && dc === 0,
    'compare mode after the rewind: the complete decoder\'s values, kept', `source ${c.worker.finalValuesSource}, max |difference| ${dc}`);
  await page.selectOption('#compare', 'off');
  // And back to n from the chunks kept: complete again, the same values, still nothing downloaded.
  await page.fill('#target-value', String(n));
  await page.click('#target-go');
  const full = await waitFor('the complete stream again', isComplete, 30000);
  const fv = await state(true);
  const serverFull = await fetchMesh('tiny', n);
  const df = maxDifference(fv.worker.values, serverFull.values);
  checks.ok(full.worker.vertices === n && df <= 1e-9 * range && fv.worker.bytes === before.worker.bytes,
    'up again to n from the kept chunks: complete, values equal /mesh?vertices=n', `max |difference| ${df}, ${fv.worker.bytes} bytes`);
});

await checks.step('compare mode', async () => {
  await page.goto(`${base}/?dataset=tiny&target=v:${mid}`);
  await waitFor('the target', atVertices(mid), 30000);
  await page.selectOption('#compare', 'final');
  await waitFor('the final values', async () => (await state()).finalValuesLoaded, 20000);
  const s = await state(true);
  const full = await fetchMesh('tiny', n);
  const d = maxDifference(s.worker.finalValues, full.values.slice(0, mid));
  checks.ok(s.compare === 'final' && d === 0 && s.worker.finalValuesSource === 'server', 'compare: the original values at the first N vertices, from the server',
    `mode ${s.compare}, source ${s.worker.finalValuesSource}, max |difference| ${d}`);
  await page.waitForTimeout(200);
  await page.screenshot({ path: path.join(shots, 'compare.png') });
  await page.selectOption('#compare', 'split');
  await page.waitForTimeout(300);
  checks.ok((await state()).compare === 'split', 'side-by-side mode');
  await page.screenshot({ path: path.join(shots, 'compare-split.png') });
  await page.selectOption('#compare', 'off');
  // A shared link that opens in compare mode (asked for before the stream's hello).
  await page.goto(`${base}/?dataset=tiny&target=v:${mid}&compare=split`);
  const linked = await waitFor('compare from the URL', async () => { const st = await state(); return st.finalValuesLoaded && st.worker?.atTarget && st; }, 20000);
  checks.ok(linked.compare === 'split', 'compare mode from the URL', linked.compare);
});

await checks.step('hover readout', async () => {
  const box = await page.locator('#view canvas').boundingBox();
  await page.mouse.move(box.x + box.width / 2 + 20, box.y + box.height / 2 - 10);
  const s = await waitFor('the readout', async () => {
    const st = await state(true);
    return st.hover && st.readout.includes('°') && st;
  }, 10000);
  const h = s.hover;
  const interpolated = h.ids.reduce((a, v, i) => a + h.bary[i] * s.worker.values[v], 0);
  checks.ok(Math.abs(interpolated - h.value) <= 1e-9 * range && h.bary.every((b) => b >= -1e-12),
    'hover value is the barycentric interpolation of the triangle hit', s.readout);
  checks.ok(Math.abs(h.lat) <= 90 && Math.abs(h.lon) <= 180 && h.finalValue != null, 'hover latitude, longitude, original value', `${h.lat}, ${h.lon}`);
  await page.click('#wireframe');
  await page.waitForTimeout(200);
  const px = await page.evaluate(() => window.lodglobe.countColouredPixels());
  checks.ok(px.coloured > 0, 'wireframe draws');
  await page.screenshot({ path: path.join(shots, 'wireframe.png') });
});

await checks.step('error target and relief', async () => {
  await page.goto(`${base}/?dataset=tiny&target=e:0.1`);
  const s = await waitFor('the error target', async () => { const st = await state(); return st.done && st.worker?.atTarget && st; }, 30000);
  checks.ok(s.worker.vertices === s.done.target_vertices && s.worker.vertices > m && s.worker.vertices < n,
    'an error target stops where the server puts it', `${s.worker.vertices} (server ${s.done.target_vertices})`);
  await page.locator('#relief').fill('80');
  await page.waitForTimeout(300);
  const px = await page.evaluate(() => window.lodglobe.countColouredPixels());
  const lift = await page.evaluate(() => window.lodglobe.app.view.lift);
  checks.ok(lift > 0 && px.coloured > 0.05 * px.total, 'relief exaggeration draws', `lift ${lift}`);
  await page.screenshot({ path: path.join(shots, 'relief.png') });
});

await checks.step('flat view (planar data set)', async () => {
  const s = await openComplete('dataset=plane', 'the planar stream');
  const px = await page.evaluate(() => window.lodglobe.countColouredPixels());
  checks.ok(s.worker.vertices === s.n && px.coloured > 0.05 * px.total, 'planar data set drawn flat and complete', `${px.coloured} px`);
  await page.screenshot({ path: path.join(shots, 'plane.png') });
});

await checks.step('no data where the grid had none (COADS SST)', async () => {
  await openComplete('dataset=sst', 'the SST stream');
  const px = await page.evaluate(() => window.lodglobe.findNoDataPixels());
  checks.ok(px.grey > 0.15 * px.coloured && px.greyAt && px.colourAt, 'the missing cells (land) are drawn grey',
    `${px.grey} of ${px.coloured} px`);
  const ui = await page.evaluate(() => ({ cmap: document.getElementById('colormap').value, legend: document.querySelector('#legend .legend-nodata')?.textContent }));
  checks.ok(ui.cmap === 'sequential' && /no data/.test(ui.legend ?? ''), 'a temperature opens on the sequential map, the legend shows no data', JSON.stringify(ui));
  await page.screenshot({ path: path.join(shots, 'sst-no-data.png') });
  const box = await page.locator('#view canvas').boundingBox();
  const readoutAt = async ([x, y]) => {
    await page.mouse.move(box.x + x, box.y + y);
    return waitFor('the readout', async () => { const st = await state(); return st.hover && st.readout.includes('°') && st; }, 10000);
  };
  const land = await readoutAt(px.greyAt);
  checks.ok(/no data/.test(land.readout) && land.hover.noData, 'the hover readout says no data on a grey pixel', land.readout);
  const sea = await readoutAt(px.colourAt);
  checks.ok(/Deg C/.test(sea.readout) && !sea.hover.noData, 'and gives the temperature on a coloured one', sea.readout);
  // Without the mask the same frame has no grey: the grey is the mask's, not the colour map's.
  const without = await page.evaluate(() => { window.lodglobe.app.view.setNoData(null); return window.lodglobe.findNoDataPixels(); });
  checks.ok(without.grey < 0.01 * without.coloured, 'no grey without the mask', `${without.grey} px`);
  // The same on the plane: a window over the Atlantic and Africa, flat, its land grey.
  await openComplete('dataset=sst-plane', 'the planar SST stream');
  const flat = await page.evaluate(() => window.lodglobe.findNoDataPixels());
  checks.ok(flat.grey > 0.15 * flat.coloured && flat.greyAt, 'the planar set\'s land is grey too', `${flat.grey} of ${flat.coloured} px`);
  await page.screenshot({ path: path.join(shots, 'sst-plane-no-data.png') });
  const flatBox = await page.locator('#view canvas').boundingBox();
  await page.mouse.move(flatBox.x + flat.greyAt[0], flatBox.y + flat.greyAt[1]);
  const flatLand = await waitFor('the readout', async () => { const st = await state(); return st.hover && /x .*y/.test(st.readout) && st; }, 10000);
  checks.ok(/no data/.test(flatLand.readout), 'and the readout says no data there', flatLand.readout);
});

await checks.step('geoid heights (EGM96, a GTX grid) open on the diverging map', async () => {
  const s = await openComplete('dataset=geoid', 'the geoid stream');
  const px = await page.evaluate(() => window.lodglobe.countColouredPixels());
  checks.ok(s.worker.vertices === s.n && px.coloured > 0.05 * px.total, 'the geoid globe is drawn and complete', `${px.coloured} px`);
  const ui = await page.evaluate(() => ({ cmap: document.getElementById('colormap').value, legend: document.getElementById('legend').textContent }));
  checks.ok(ui.cmap === 'diverging' && /geoid height above the ellipsoid \(m\)/.test(ui.legend), 'the metadata\'s map (diverging) and the legend\'s label', JSON.stringify(ui));
  const box = await page.locator('#view canvas').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  const hover = await waitFor('the readout', async () => { const st = await state(); return st.hover && st.readout.includes('°') && st; }, 10000);
  const metres = Number(/(-?[\d.]+) m\b/.exec(hover.readout)?.[1]);
  checks.ok(metres > -108 && metres < 86, 'the readout gives a geoid height in metres', hover.readout);
  await page.screenshot({ path: path.join(shots, 'geoid.png') });
  // The colour range: -20..20 m saturates the high and the low (the legend says so), a typo is
  // reported and changes nothing, the range goes into the URL, and "Data" restores the data's.
  const before = await page.locator('#view canvas').screenshot();
  await page.fill('#range-min', '-20');
  await page.fill('#range-max', '20');
  await page.press('#range-max', 'Enter');
  const ranged = await waitFor('the new range', async () => { const st = await state(); return st.colourRange?.max === 20 && st; }, 5000);
  await page.waitForTimeout(400);  // the URL is written 200 ms after a change
  const legend = await page.evaluate(() => document.getElementById('legend').textContent);
  const after = await page.locator('#view canvas').screenshot();
  checks.ok(ranged.colourRange.min === -20 && /≤ -20/.test(legend) && /≥ 20/.test(legend) && !before.equals(after),
    'a colour range is applied, the legend marks both ends as clipped, the globe is drawn anew', legend);
  checks.ok(/[?&]range=-20,20(&|$)/.test(page.url()), 'the range is in the URL', page.url());
  await page.fill('#range-min', 'abc');
  await page.press('#range-min', 'Enter');
  const typo = await waitFor('the message', async () => { const st = await state(); return st.messages.find((x) => x.key === 'range') && st; }, 5000);
  checks.ok(typo.colourRange.min === -20 && /"abc" is not a number/.test(typo.messages.find((x) => x.key === 'range').text),
    'a typo in the range is reported and changes nothing', typo.messages.find((x) => x.key === 'range').text);
  await page.click('#range-reset');
  const reset = await waitFor('the data range', async () => { const st = await state(); return st.colourRange?.max > 80 && st; }, 5000);
  checks.ok(!reset.messages.some((x) => x.key === 'range') && reset.colourRange.min < -100, 'Data restores the data\'s range and clears the message',
    JSON.stringify(reset.colourRange));
  // A shared link with a range opens with it.
  await page.goto(`${base}/?dataset=geoid&range=,10`);
  const shared = await waitFor('the shared range', async () => { const st = await state(); return st.colourRange && st; }, 30000);
  checks.ok(shared.colourRange.max === 10 && shared.colourRange.min < -100, 'a link\'s range=,10 opens with the maximum at 10', JSON.stringify(shared.colourRange));
  // Relief: the slider reaches x10,000 for heights of a hundred metres (ETOPO's stops at 100), and a
  // link's relief=8000 is kept, not clamped to 100; the silhouette changes.
  await openComplete('dataset=geoid&relief=8000', 'the lifted geoid');
  const lifted = await page.evaluate(() => ({ max: document.getElementById('relief').max, value: document.getElementById('relief').value,
    px: window.lodglobe.countColouredPixels() }));
  checks.ok(lifted.max === '10000' && lifted.value === '8000' && Math.abs(lifted.px.coloured - px.coloured) > 0.005 * px.coloured,
    'the geoid\'s relief goes to x10,000 and a link\'s x8,000 lifts it', `${JSON.stringify({ max: lifted.max, value: lifted.value })}, ${lifted.px.coloured} px against ${px.coloured}`);
  await page.screenshot({ path: path.join(shots, 'geoid-relief.png') });
});

await checks.step('unknown data set', async () => {
  const before = pageErrors.length;
  await page.goto(`${base}/?dataset=no-such-set`);
  const msg = await waitFor('the message', async () => (await state()).messages.find((x) => x.key === 'dataset'), 10000);
  checks.ok(/not on this server/.test(msg.text) && /tiny/.test(msg.text), 'unknown data set is reported with the available ones', msg.text);
  // No picture is coming: the panel (with the data set picker) is shown at once, not after the fallback.
  const shown = await waitFor('the panel', () => page.evaluate(() => !document.getElementById('panel').classList.contains('starting')), 800, 50)
    .catch(() => false);
  checks.ok(shown, 'the panel with the picker is shown when the data set is missing');
  // The page asks for the URL's data set at once (beside the list), and the server's 404 for it is
  // the right answer: Chromium logs it as a console error, which is no fault of the page.
  const mine = pageErrors.splice(before);
  pageErrors.push(...mine.filter((e) => !/status of 404/.test(e)));
});

await checks.step('unreachable server', async () => {
  const p2 = await context.newPage();
  await p2.route('**/api/v1/**', (route) => route.abort('connectionrefused'));
  await p2.goto(`${base}/?dataset=tiny`);
  const msg = await waitFor('the message', async () => {
    const st = await p2.evaluate(() => window.lodglobe.state());
    return st.messages.find((x) => x.key === 'unreachable');
  }, 10000);
  checks.ok(/cannot be reached/.test(msg.text), 'unreachable server is reported', msg.text);
  await p2.close();
});

await checks.step('missing WebAssembly decoder', async () => {
  // The worker fetches and compiles refiner.wasm beside its glue script (worker/wasm_loader.js): a
  // failed download must end in a message, not in a page that waits for ever.
  const p3 = await context.newPage();
  await p3.route('**/refiner.wasm', (route) => route.fulfill({ status: 404, contentType: 'application/json', body: '{"error":"not found"}' }));
  await p3.goto(`${base}/?dataset=tiny`);
  const msg = await waitFor('the message', async () => {
    const st = await p3.evaluate(() => window.lodglobe.state());
    return st.messages.find((x) => x.key === 'fatal');
  }, 20000);
  checks.ok(/WebAssembly decoder did not load/.test(msg.text) && /refiner\.wasm/.test(msg.text), 'a missing refiner.wasm is reported', msg.text);
  await p3.close();
});

checks.ok(pageErrors.length === 0, 'no errors in the page', pageErrors.slice(0, 5).join(' | '));
await browser.close();
await server.stop();
if (checks.failed) console.log(`server log (last lines):\n${serverLog.join('').split('\n').slice(-15).join('\n')}`);
process.exit(checks.summary());
