// Shared by the browser end-to-end test and bench_web: a real `lodglobe serve` on loopback (start,
// kill, restart on the same port), Debian's Chromium through npm playwright-core (never a
// downloaded browser), and a small check counter that prints the closing "N passed, N failed".
import { spawn, execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repoRoot = path.resolve(here, '../..');
const requireFromWeb = createRequire(path.join(repoRoot, 'web/package.json'));
export const { chromium } = requireFromWeb('playwright-core');

export function parseArgs(argv) {
  const out = {};
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i].startsWith('--')) {
      const key = argv[i].slice(2);
      out[key] = argv[i + 1] && !argv[i + 1].startsWith('--') ? argv[++i] : true;
    }
  }
  return out;
}

export function buildLod(lodglobe, args, out) {
  execFileSync(lodglobe, ['build', ...args, '--quiet', '--out', out], { stdio: ['ignore', 'ignore', 'inherit'] });
}

// Starts `lodglobe serve`; resolves with {url, port, stop()} once it prints its listening line.
export function startServer({ lodglobe, data, web, port = 0, log }) {
  return new Promise((resolve, reject) => {
    const proc = spawn(lodglobe, ['serve', '--data', data, '--listen', `127.0.0.1:${port}`, '--web', web, '--threads', '2'],
      { stdio: ['ignore', 'pipe', 'pipe'] });
    // A test or benchmark that throws must not leave its server behind.
    const reap = () => { if (proc.exitCode == null) proc.kill('SIGKILL'); };
    process.on('exit', reap);
    proc.once('exit', () => process.off('exit', reap));
    let seen = '';
    const timer = setTimeout(() => reject(new Error(`lodglobe serve did not start: ${seen}`)), 20000);
    proc.stdout.on('data', (b) => {
      seen += b;
      const m = /listening on (http:\/\/\S+)/.exec(seen);
      if (m) {
        clearTimeout(timer);
        const url = m[1].replace(/\/$/, '');
        // The port is open before the data sets are loaded: wait for /readyz.
        const ready = waitFor('/readyz', () => fetch(`${url}/readyz`).then((r) => r.ok, () => false), 120000, 100);
        ready.then(() => resolve({
          url,
          port: Number(new URL(url).port),
          proc,
          // SIGKILL: the connection drops as in a crash (no close frame).
          kill: () => new Promise((r) => { proc.once('exit', r); proc.kill('SIGKILL'); }),
          stop: () => new Promise((r) => { if (proc.exitCode != null) r(); else { proc.once('exit', r); proc.kill('SIGTERM'); } }),
        }), reject);
      }
    });
    proc.stderr.on('data', (b) => log?.(String(b)));
    proc.on('exit', (code) => { clearTimeout(timer); if (!seen.includes('listening')) reject(new Error(`lodglobe serve exited ${code}`)); });
  });
}

// Chromium 156's headless mode is the whole browser with its window hidden, and every new page
// (a new window here) loaded the omnibox's WebUI popup (chrome://omnibox-popup.top-chrome) in a
// renderer of its own: in a trace of one page load it took 1.0 s of CPU on this 2-core machine,
// during the very second the page starts, and the base mesh was drawn 1,194 ms after navigation
// instead of 720 (median of 8 loads each, alternating). A browser a person uses loads that popup
// with its window, once; so the tests and benchmarks turn it off.
const CHROMIUM_ARGS = ['--no-sandbox',
  '--disable-features=WebUIOmniboxPopup,WebUIOmniboxAimPopup,WebUIOmniboxFullPopup,PreloadTopChromeWebUI'];

export async function launchBrowser(executablePath) {
  return chromium.launch({ executablePath, headless: true, args: CHROMIUM_ARGS });
}

// Polls fn (async) until it returns a truthy value or the time runs out.
export async function waitFor(what, fn, timeoutMs = 30000, everyMs = 100) {
  const end = Date.now() + timeoutMs;
  let last;
  while (Date.now() < end) {
    last = await fn();
    if (last) return last;
    await new Promise((r) => setTimeout(r, everyMs));
  }
  throw new Error(`timed out waiting for ${what}`);
}

export class Checks {
  constructor() { this.passed = 0; this.failed = 0; }
  ok(cond, name, detail = '') {
    if (cond) this.passed++; else this.failed++;
    console.log(`${cond ? 'ok  ' : 'FAIL'} ${name}${detail ? `: ${detail}` : ''}`);
    return cond;
  }
  async step(name, fn) {
    const t0 = Date.now();
    try {
      await fn();
    } catch (e) {
      this.ok(false, name, e.stack ?? String(e));
      return;
    }
    console.log(`     (${name}: ${((Date.now() - t0) / 1000).toFixed(1)} s)`);
  }
  summary() {
    console.log(`${this.passed} passed, ${this.failed} failed`);
    return this.failed === 0 ? 0 : 1;
  }
}
