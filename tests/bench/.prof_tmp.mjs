// scratch (not committed): CPU profile of the page's main thread from navigation to the base drawn.
import path from 'node:path';
import { startServer, launchBrowser, waitFor } from '../e2e/harness.mjs';
const data = process.argv[2], web = process.argv[3], id = process.argv[4];
const server = await startServer({ lodglobe: '/work/main/build/server/lodglobe', data, web });
const browser = await launchBrowser('/usr/bin/chromium');
for (let round = 0; round < 3; round++) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const cdp = await page.context().newCDPSession(page);
  await cdp.send('Profiler.enable');
  await cdp.send('Profiler.setSamplingInterval', { interval: 200 });
  await cdp.send('Profiler.start');
  await page.goto(`${server.url}/?dataset=${id}&target=v:4000`);
  const s = await waitFor('base', async () => { const x = await page.evaluate(() => window.lodglobe.state()); return x.timings.baseShownMs && x; }, 60000, 20);
  const { profile } = await cdp.send('Profiler.stop');
  const t = s.timings;
  console.log(`round ${round}: base shown ${t.baseShownMs.toFixed(0)} ms; script ${t.scriptStartMs.toFixed(0)}; worker ${JSON.stringify(Object.fromEntries(Object.entries(t.worker).map(([k, v]) => [k, Math.round(v)])))}`);
  // self time per function within the profile
  const byId = new Map(profile.nodes.map((n) => [n.id, n]));
  const self = new Map();
  let tcur = profile.startTime;
  const timeline = [];
  for (let i = 0; i < profile.samples.length; i++) {
    const dt = profile.timeDeltas[i] / 1000;
    tcur += profile.timeDeltas[i];
    const n = byId.get(profile.samples[i]);
    const cf = n.callFrame;
    const key = `${cf.functionName || '(anon)'} ${path.basename(cf.url || '')}:${cf.lineNumber}`;
    self.set(key, (self.get(key) ?? 0) + dt);
    timeline.push([tcur, key]);
  }
  const top = [...self.entries()].sort((a, b) => b[1] - a[1]).slice(0, 18);
  for (const [k, v] of top) console.log(`   ${v.toFixed(1).padStart(7)} ms  ${k}`);
  await page.close();
}
await browser.close();
server.stop?.();
process.exit(0);
