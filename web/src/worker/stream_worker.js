// The Web Worker that owns the stream: the WebSocket, the Draco base decode and the wasm refiner.
// It decodes in time slices (so that hover queries, pause and target messages get through between
// them) and after each slice posts only what changed for the GPU buffers. The main thread never
// decodes, so the page stays responsive however fast the records arrive.
import { WasmRefiner } from './refiner_module.js';
import { decodeBaseMesh, loadDraco } from './draco_base.js';
import { StreamConnection } from './stream_connection.js';
import { MAX_UPDATE_RUNS, sliceRuns } from './update_runs.js';
import { taskScheduler } from './next_task.js';
import { verticesForError } from '../error_curve.js';
import { parseTarget } from '../url_state.js';
import { apiBase, wsBase } from '../api.js';

const SLICE_MS = 30;       // decode time per slice, then yield to messages and post an update
const STEP_RECORDS = 256;  // records per lg_step call inside a slice (the clock is read between)
// lg_sync scans the whole mirror (O(n)), and every update makes the page draw a frame: while
// records flow, sync at most this often, or at the pace the page draws new data when that is slower
// (its 'updateInterval'); the last slice before a stop always syncs. The panel's figures (the
// status alone) go at least every STATUS_MS.
const SYNC_MS = 200;
const MAX_SYNC_MS = 3000;
const STATUS_MS = 200;

const s = {
  refiner: null,
  connection: null,
  apiBase: '',
  dataset: '',
  params: null,        // the metadata's "stream" object
  curve: [],
  baseReceived: false, // the base's bytes arrived (one base per stream; a reconnect does not ask again)
  helloHandled: null,  // the last hello's handling (it waits for the wasm refiner): the base waits for it
  refinerFailed: false, // the wasm refiner did not load (reported once; nothing is decoded)
  baseShown: false,    // the page has drawn the base (its 'baseShown'): the reader may start
  base: null,          // the decoded base mesh once it is set; kept with every chunk: a lower target rewinds
  chunks: new Map(),   // every chunk received: index → bytes (a rewind decodes them again)
  rewinds: 0,
  receivedRecords: 0,  // every record below this has been received (chunks arrive in order)
  finalReceived: false,
  targetVertices: 0,
  paused: false,
  decodeMs: 0,
  recordsApplied: 0,
  recent: [],          // [time, records] of the last slices, for the current rate
  finalValues: null,   // Float64Array(n): the full-resolution values, fetched for compare mode
  finalValuesSource: null,  // where they came from: 'decoder' (the stream was complete) or 'server'
  finalValuesPosted: false, // handed to the view (compare mode asked for them)
  lastSync: 0,
  syncMs: SYNC_MS,     // the least time between two updates while records flow
  updatesPosted: 0,
  lastStatus: 0,
  unsynced: false,     // records applied since the last update was posted
  // Two workers (web/README.md): the reader decodes the records, this worker applies them.
  reader: null,        // the reading worker, or null: this worker decodes the chunks itself
  readerEpoch: 0,      // bumped at every rewind; the reader's batches carry it
  batches: [],         // the reader's record batches not yet applied: { first, count, bytes, offset, done }
  oneWorker: false,    // no reader could be started: this worker decodes the chunks itself
};

const post = (msg, transfer = []) => self.postMessage(msg, transfer);

// When each start-up step finished, as epoch milliseconds (performance.timeOrigin differs between
// the worker and the page; the page turns these into milliseconds since navigation).
const marks = { workerStarted: performance.timeOrigin + performance.now() };
const mark = (what) => { marks[what] ??= performance.timeOrigin + performance.now(); };

function chunkCount() { return Math.ceil((s.params.n - s.params.m) / s.params.chunk_records) + 1; }

function clampTarget(target) {
  const { m, n } = s.params;
  if (target?.vertices != null) return Math.min(n, Math.max(m, Math.round(target.vertices)));
  if (target?.error != null) return verticesForError(s.curve, target.error, m, n);
  return n;
}

// The next slice runs as a task of its own, after whatever messages arrived meanwhile.
const schedulePump = taskScheduler(() => pump());

// A target below the vertices present: the decoder starts again from the base and decodes the
// chunks it kept up to the target (records only add vertices; a coarser mesh is an earlier state of
// the same sequence, so the values at N are again exactly the server's /mesh?vertices=N). Nothing is
// downloaded again; at level 8 the whole stream kept is 1.3 MB. The GPU mirror starts over with the
// decoder, so the next update rewrites every buffer range in use and draws only the new slot count.
function rewind() {
  keepCompleteValues();  // before the decoder that holds them starts over
  s.refiner.init(s.params);
  s.refiner.setBase(s.base.positions, s.base.values, s.base.triangles);
  s.rewinds += 1;
  if (s.reader) {
    s.readerEpoch += 1;
    s.batches = [];
    s.reader.postMessage({ type: 'reset', epoch: s.readerEpoch, target: s.targetVertices });
  }
}

// The next records from the reader's batches (at most maxRecords); returns how many were applied.
function applyBatches(maxRecords) {
  const r = s.refiner, batch = s.batches[0];
  if (!batch) return 0;
  if (batch.first + batch.done !== r.vertices - s.params.m)
    throw new Error(`the reader's records start at ${batch.first + batch.done}, the decoder is at ${r.vertices - s.params.m}`);
  const { applied, consumed } = r.applyRecords(batch.bytes.subarray(batch.offset), Math.min(maxRecords, batch.count - batch.done));
  batch.offset += consumed;
  batch.done += applied;
  if (batch.done >= batch.count) s.batches.shift();
  return applied;
}

// One slice of decoding: records up to the target, then the final corrections when the target is n.
function pump() {
  if (!s.base || s.paused) return;
  const r = s.refiner, { m, n, chunk_records: perChunk } = s.params;
  const start = performance.now();
  let applied = 0, changed = false, more = false;
  try {
    if (s.targetVertices < r.vertices) {
      rewind();
      changed = true;
    }
    while (performance.now() - start < SLICE_MS) {
      const v = r.vertices, want = s.targetVertices - v;
      if (TWO_WORKERS && !s.oneWorker && want > 0 && v < n) {
        if (!s.reader) break;  // it starts when the base is on screen (startReader)
        // A whole batch at a time (512 records, a few ms): each call copies what is left of the
        // batch into the module's heap, so smaller steps would copy most batches twice.
        const k = applyBatches(want);
        if (k === 0) break;  // the reader has not got this far yet: its next batch schedules a pump
        applied += k;
        changed = true;
        continue;
      }
      if (!r.inChunk) {
        if (want > 0 && v < n) {
          const index = Math.floor((v - m) / perChunk);
          const bytes = s.chunks.get(index);
          if (!bytes) break;
          r.beginChunk(index, bytes);
        } else if (v === n && s.targetVertices === n && !r.complete) {
          const bytes = s.chunks.get(chunkCount() - 1);
          if (!bytes) break;
          r.beginChunk(chunkCount() - 1, bytes);
          r.step(1);  // the final chunk: every correction at once
          changed = true;
          continue;
        } else break;
      }
      if (want <= 0) {
        if (v === n && r.inChunk) { r.step(1); continue; }  // closes the last record chunk
        break;
      }
      const k = r.step(Math.min(want, STEP_RECORDS));
      if (k === 0 && r.inChunk) throw new Error(`the decoder made no progress at ${v} vertices`);
      applied += k;
      changed = changed || k > 0;
    }
    more = performance.now() - start >= SLICE_MS;
  } catch (e) {
    post({ type: 'fatal', message: `decoding failed: ${e.message}` });
    return;
  }
  const busy = performance.now() - start;
  if (applied > 0) {
    s.decodeMs += busy;
    s.recordsApplied += applied;
    s.recent.push([performance.now(), applied]);
  }
  s.unsynced = s.unsynced || changed;
  if (s.unsynced && (!more || performance.now() - s.lastSync >= s.syncMs)) postUpdate();
  else if (applied > 0 && performance.now() - s.lastStatus >= STATUS_MS) postStatus();
  if (more) schedulePump();
}

function rates() {
  const now = performance.now();
  while (s.recent.length && now - s.recent[0][0] > 2000) s.recent.shift();
  const recentRecords = s.recent.reduce((a, [, k]) => a + k, 0);
  const span = s.recent.length ? Math.max(250, now - s.recent[0][0]) : 1;
  return {
    recordsPerSecond: s.recent.length ? (recentRecords * 1000) / span : 0,
    decodeRecordsPerSecond: s.decodeMs > 0 ? (s.recordsApplied * 1000) / s.decodeMs : 0,
  };
}

function status() {
  const r = s.refiner;
  return {
    vertices: r?.vertices ?? 0,
    complete: r?.complete ?? false,
    targetVertices: s.targetVertices,
    atTarget: !!s.base && r.vertices >= s.targetVertices && (s.targetVertices < s.params.n || r.complete),
    bytes: s.connection?.bytes ?? 0,
    reconnects: s.connection?.reconnects ?? 0,
    lastFrom: s.connection?.lastFrom ?? null,
    paused: s.paused,
    recordsApplied: s.recordsApplied,
    rewinds: s.rewinds,
    finalValuesSource: s.finalValuesSource,  // compare mode's values: 'decoder' or 'server' (null: none yet)
    workers: s.reader ? 2 : 1,  // decoding in two workers (the reader and this one) or in this one
    updatesPosted: s.updatesPosted,  // GPU updates posted to the page
    updateIntervalMs: s.syncMs,      // the least time between two of them while records flow
    ...rates(),
    marks,
  };
}

function postStatus() {
  s.lastStatus = performance.now();
  post({ type: 'status', status: status() });
}

// The base goes to the page straight from Draco's arrays, before the refiner has it (setting the
// base and the first sync took 15-25 ms of the worker at start-up, on the first frame's path). The
// refiner's GPU mirror starts empty, so its first update rewrites these same buffers: the same
// positions and values (the float32 of the same doubles), the faces in its slot order.
function postBaseUpdate(base) {
  const { m, value_step: step } = s.params;
  const slots = base.triangles.length / 3;
  // In the shape of a sync (WasmRefiner.sync): everything changed.
  postUpdateFrom({ vertices: m, slots, firstNewVertex: 0, positions: Float32Array.from(base.positions),
    values: Float32Array.from(base.values, (q) => q * step), faces: base.triangles,
    valueRuns: [[0, m]], faceRuns: [[0, slots]] }, { vertices: m });
}

function postUpdate() {
  s.lastSync = s.lastStatus = performance.now();
  s.unsynced = false;
  postUpdateFrom(s.refiner.sync());
}

// The connection opens while the wasm refiner is still compiling (both start with the worker), so
// the hello and the base can arrive first: the refiner is awaited where it is needed, the hello's
// initialisation, and the base is decoded by Draco meanwhile (it needs no refiner). In headless
// Chromium on 2 cores the connection used to open after the compile, ~80 ms after the worker began.
const handlers = {
  onHello(hello) {
    mark('hello');
    const first = !s.params;
    if (first) {  // the stream's parameters at once: the chunks that follow need them
      s.params = hello.metadata.stream;
      s.curve = hello.metadata.error_curve ?? [];
      s.targetVertices = hello.target_vertices;
    }
    s.helloHandled = (async () => {
      const refiner = await refinerLoading;
      if (first) refiner.init(s.params);
      s.refiner = refiner;
      post({ type: 'hello', hello: { ...hello, metadata: undefined }, status: status() });
    })();
    s.helloHandled.catch((e) => {
      if (!s.refinerFailed) post({ type: 'fatal', message: `the stream's parameters: ${e.message}` });
      s.connection?.close();
    });
  },
  async onBase(bytes) {
    if (s.baseReceived) return;
    s.baseReceived = true;
    mark('baseReceived');
    try {
      const base = await decodeBaseMesh(bytes);
      mark('baseDecoded');
      if (!s.helloHandled) throw new Error('the stream sent its base before its hello');
      postBaseUpdate(base);
      mark('baseUpdatePosted');
      await s.helloHandled;  // the refiner, initialised from the hello
      s.refiner.setBase(base.positions, base.values, base.triangles);
      s.base = base;
      // The reader starts once the page has drawn the base (its start-up, a wasm compile and the
      // lattice, took the base's first frame 25-30 ms longer, median of 7 loads), or after a
      // second if the page never says so (no WebGL: nothing is drawn).
      setTimeout(startReader, 1000);
      if (s.baseShown) startReader();
      postStatus();
      schedulePump();
    } catch (e) {
      if (!s.refinerFailed) post({ type: 'fatal', message: `base mesh: ${e.message}` });  // else reported
    }
  },
  onChunk(chunk) {
    if (chunk.index === chunkCount() - 1) s.finalReceived = true;
    s.receivedRecords = Math.max(s.receivedRecords, chunk.firstRecord + chunk.recordCount);
    if (!s.chunks.has(chunk.index)) {
      s.chunks.set(chunk.index, chunk.bytes);
      if (s.reader && chunk.index < chunkCount() - 1) sendChunk(chunk.index, chunk.bytes);
    }
    schedulePump();
  },
  onDone(msg) {
    post({ type: 'done', done: msg, status: status() });
  },
  onStatus(st) {
    post({ type: 'connection', ...st, status: s.refiner ? status() : null });
  },
  // Without the base (the drop came before it, or while Draco decoded it) start over: a resumed
  // stream carries no base.
  resumePoint() {
    return { base: !s.baseReceived, from: s.receivedRecords };
  },
};

// Two workers (web/README.md, "Two workers"): a reader decodes the records in a worker of its own
// and this one applies them, so that on two cores they arrive about half again as fast. Started
// with the base, which it needs; the chunks received so far go to it at once, later ones as they
// come. Where a nested worker cannot be had, this worker decodes the chunks itself.
// The page's ?workers=1 keeps to one (for comparisons: bench_web --workers 1).
const TWO_WORKERS = new URL(self.location.href).searchParams.get('workers') !== '1';

function startReader() {
  if (!TWO_WORKERS || s.reader || s.oneWorker || !s.base) return;
  let reader;
  try {
    if (typeof Worker === 'undefined') throw new Error('no nested workers');
    reader = new Worker(new URL('./reader_worker.js', import.meta.url), { type: 'module' });
  } catch (e) {
    s.oneWorker = true;  // this worker decodes the chunks itself, as with ?workers=1
    schedulePump();
    return;
  }
  s.reader = reader;
  s.readerEpoch = 0;
  reader.onmessage = ({ data: msg }) => {
    if (msg.epoch !== s.readerEpoch) return;  // from before a rewind
    if (msg.type === 'records') {
      s.batches.push({ first: msg.first, count: msg.count, bytes: msg.bytes, offset: 0, done: 0 });
      schedulePump();
    } else if (msg.type === 'error') {
      post({ type: 'fatal', message: `decoding failed: ${msg.message}` });
    }
  };
  reader.onerror = (e) => post({ type: 'fatal', message: `the reading worker failed: ${e.message ?? 'error'}` });
  const b = s.base;
  reader.postMessage({ type: 'init', params: s.params, epoch: s.readerEpoch, target: s.targetVertices,
    base: { positions: b.positions, values: b.values, triangles: b.triangles } });
  for (const [index, bytes] of s.chunks)
    if (index < chunkCount() - 1) sendChunk(index, bytes);
}

// A chunk's own bytes, transferred: a chunk is a view into the WebSocket message that carried it
// with up to 63 others, and posting the view would copy that whole message for each of them.
function sendChunk(index, bytes) {
  const own = bytes.slice();
  s.reader.postMessage({ type: 'chunk', index, bytes: own }, [own.buffer]);
}

// Both decoders start loading as soon as the worker runs, before it is told what to open.
const refinerLoading = WasmRefiner.load().then((r) => { mark('wasmLoaded'); return r; });
// Reported at once, server or not; the stream stops (a hello that waits for it fails too).
refinerLoading.catch((e) => {
  s.refinerFailed = true;
  post({ type: 'fatal', message: `the WebAssembly decoder did not load: ${e.message}` });
  s.connection?.close();
});
loadDraco().then(() => mark('dracoLoaded'), () => {});  // a failure shows when the base is decoded

// Once: boot.js's worker opens from its URL, and main.js then sends 'open' for the same data set.
async function open({ apiBase, wsBase, dataset, target }) {
  if (s.dataset || s.refinerFailed) return;  // a refiner that did not load has been reported
  mark('open');
  s.apiBase = apiBase;
  s.dataset = dataset;
  s.connection = new StreamConnection(`${wsBase}/datasets/${encodeURIComponent(dataset)}/stream`, handlers);
  s.connection.open(target);
}

// Compare mode's values (doubles, stream order), kept; the view gets its float copy once asked.
function keepFinalValues(values, source) {
  s.finalValues = values;
  s.finalValuesSource = source;
}

// A complete decoder holds the full-resolution values, the very doubles the server's format=values
// sends (the wasm refiner is the native one, bit for bit): kept from it when none are yet.
function keepCompleteValues() {
  if (!s.finalValues && s.refiner?.complete) keepFinalValues(s.refiner.values(), 'decoder');
}

function postFinalValues() {
  s.finalValuesPosted = true;
  const floats = Float32Array.from(s.finalValues);
  post({ type: 'finalValues', values: floats }, [floats.buffer]);
}

// n comes with the request: compare mode may be asked for (from the URL) before the hello.
async function fetchFinalValues(n) {
  if (s.finalValuesPosted || s.fetchingFinal) return;
  // From a complete decoder (or one that was, before a lower target rewound it) compare mode needs
  // no request; the server's first answer decodes the whole stream (4 s for the demo's level 8).
  keepCompleteValues();
  if (s.finalValues) {
    postFinalValues();
    return;
  }
  s.fetchingFinal = true;
  // format=values: the values alone, float64 little-endian in stream order (8 bytes per vertex).
  const url = `${s.apiBase}/datasets/${encodeURIComponent(s.dataset)}/mesh?vertices=${n}&format=values`;
  try {
    const response = await fetch(url);
    if (!response.ok) throw new Error(`${response.status} ${response.statusText}`);
    const bytes = await response.arrayBuffer();
    if (bytes.byteLength !== 8 * n) throw new Error(`${bytes.byteLength} bytes for ${n} values`);
    keepFinalValues(new Float64Array(bytes), 'server');
    postFinalValues();
  } catch (e) {
    post({ type: 'warning', message: `compare mode: the full-resolution values did not load (${e.message})` });
  } finally {
    s.fetchingFinal = false;
  }
}

function hover({ id, origin, dir, lift }) {
  const hit = s.base ? s.refiner.raycast(origin, dir, lift) : null;
  if (!hit) {
    post({ type: 'hover', id, hit: null });
    return;
  }
  const u = s.refiner.sync();  // cheap when nothing changed; makes the mirror current
  const p = [0, 0, 0];
  hit.ids.forEach((v, i) => { for (let c = 0; c < 3; ++c) p[c] += hit.bary[i] * u.positions[3 * v + c]; });
  const finalValue = s.finalValues ? hit.ids.reduce((a, v, i) => a + hit.bary[i] * s.finalValues[v], 0) : null;
  post({ type: 'hover', id, hit: { ...hit, point: p, finalValue } });
  // The sync above consumed the change runs: hand them on so the GPU does not miss them.
  if (u.valueRuns.length || u.faceRuns.length || u.vertices > u.firstNewVertex) postUpdateFrom(u);
}

// u: a sync's changes (WasmRefiner.sync); statusOverrides: fields of the status it goes with that
// the refiner cannot tell yet (the base, posted before the refiner has it).
function postUpdateFrom(u, statusOverrides = {}) {
  s.updatesPosted += 1;
  const values = sliceRuns(u.valueRuns, u.values, 1, MAX_UPDATE_RUNS);
  const faces = sliceRuns(u.faceRuns, u.faces, 3, MAX_UPDATE_RUNS);
  const positions = u.positions.slice(3 * u.firstNewVertex, 3 * u.vertices);
  post({ type: 'update', slots: u.slots, firstNewVertex: u.firstNewVertex, positions,
    valueRanges: values.ranges, faceRanges: faces.ranges, status: { ...status(), ...statusOverrides } },
  [positions.buffer, ...values.transfer, ...faces.transfer]);
}

// Started by boot.js with the page's ?dataset= (and &target=): open at once. The page's
// directory is this file's parent.
{
  const q = new URL(self.location.href).searchParams;
  const page = new URL('../', self.location.href).href;
  if (q.has('dataset')) open({ apiBase: apiBase(page), wsBase: wsBase(page), dataset: q.get('dataset'), target: parseTarget(q.get('target')) });
}

self.onmessage = ({ data: msg }) => {
  switch (msg.type) {
    case 'open': open(msg); break;
    case 'target':
      if (!s.params) break;
      s.targetVertices = clampTarget(msg.target);
      s.reader?.postMessage({ type: 'target', vertices: s.targetVertices });
      s.connection.setTarget(msg.target.vertices != null ? { vertices: s.targetVertices } : msg.target);
      postStatus();
      schedulePump();
      break;
    case 'pause':
      s.paused = true;
      s.reader?.postMessage({ type: 'pause' });
      if (s.unsynced) postUpdate();
      s.connection?.pause();
      postStatus();
      break;
    case 'resume':
      s.paused = false;
      s.reader?.postMessage({ type: 'resume' });
      s.connection?.resume();
      postStatus();
      schedulePump();
      break;
    case 'baseShown':
      s.baseShown = true;
      startReader();
      break;
    case 'updateInterval': s.syncMs = Math.min(MAX_SYNC_MS, Math.max(SYNC_MS, Number(msg.ms) || SYNC_MS)); break;
    case 'hover': hover(msg); break;
    case 'compare': fetchFinalValues(msg.n); break;
    case 'state': {
      const st = status();
      if (msg.values && s.base) st.values = Array.from(s.refiner.values());
      if (msg.values && s.finalValues) st.finalValues = Array.from(s.finalValues.subarray(0, st.vertices));
      post({ type: 'state', id: msg.id, state: st });
      break;
    }
    case 'close': s.connection?.close(); break;
    default: break;
  }
};
