// The reading half of a two-worker decode (web/README.md, "Two workers"), started by the stream
// worker. It holds a second wasm decoder in export mode: it decodes the records of the chunks it
// is given, up to the target, changing only its own copy of the topology (entropy decoding, the
// lattice, the polygons of influence), and posts what each record's synthesis needs, in batches,
// to the stream worker, whose decoder applies them — the mesh and values of one decoder, bit for
// bit — and keeps everything the page sees. The two halves take about equal time, so on two cores
// the records arrive at the page about half again as fast.
import { WasmRefiner } from './refiner_module.js';
import { taskScheduler } from './next_task.js';

const SLICE_MS = 20;        // reading time per task, then messages (target, reset, pause) get through
const BATCH_RECORDS = 512;  // records per posted batch

const s = {
  refiner: null,
  params: null,
  base: null,
  chunks: new Map(),
  target: 0,
  epoch: 0,      // bumped by every reset: batches of an older epoch are dropped by the stream worker
  paused: false,
  failed: false,
};

const loading = WasmRefiner.load();
loading.catch(() => {});  // reported at init

const schedule = taskScheduler(() => pump());

function fail(message) {
  s.failed = true;
  self.postMessage({ type: 'error', epoch: s.epoch, message });
}

function start() {
  const r = s.refiner;
  r.init(s.params);
  r.setExport(true);
  r.setBase(s.base.positions, s.base.values, s.base.triangles);
}

function pump() {
  if (!s.refiner || !s.base || s.paused || s.failed) return;
  const r = s.refiner, { m, n, chunk_records: perChunk } = s.params;
  const t0 = performance.now();
  let more = false;
  try {
    for (;;) {
      if (performance.now() - t0 >= SLICE_MS) { more = true; break; }
      const v = r.vertices, want = Math.min(s.target, n) - v;
      if (want <= 0) break;
      if (!r.inChunk) {
        const index = Math.floor((v - m) / perChunk);
        const bytes = s.chunks.get(index);
        if (!bytes) break;  // the next chunk has not arrived: read on when it does
        r.beginChunk(index, bytes);
      }
      const first = v - m;
      const count = r.step(Math.min(want, BATCH_RECORDS));
      if (count === 0) throw new Error(`the reader made no progress at ${v} vertices`);
      const bytes = r.takeExported();
      self.postMessage({ type: 'records', epoch: s.epoch, first, count, bytes }, [bytes.buffer]);
    }
  } catch (e) {
    fail(e.message);
    return;
  }
  if (more) schedule();
}

self.onmessage = async ({ data: msg }) => {
  switch (msg.type) {
    case 'init':
      // Taken before the wait: a target sent meanwhile must not be overwritten by this one.
      s.params = msg.params;
      s.base = msg.base;
      s.target = msg.target;
      s.epoch = msg.epoch;
      try {
        s.refiner = await loading;
        start();
      } catch (e) {
        fail(`the reading decoder did not start: ${e.message}`);
        return;
      }
      schedule();
      break;
    case 'chunk':
      if (!s.chunks.has(msg.index)) s.chunks.set(msg.index, msg.bytes);
      schedule();
      break;
    case 'target':
      s.target = msg.vertices;
      schedule();
      break;
    case 'reset':  // the stream worker went back to the base (a target below what it holds)
      s.epoch = msg.epoch;
      s.target = msg.target;
      s.failed = false;
      try {
        if (s.refiner && s.base) start();
      } catch (e) {
        fail(e.message);
        return;
      }
      schedule();
      break;
    case 'pause': s.paused = true; break;
    case 'resume': s.paused = false; schedule(); break;
    default: break;
  }
};
