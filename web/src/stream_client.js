// The main thread's handle on the stream worker (worker/stream_worker.js): commands out, events in,
// and request/reply for the queries that answer (hover, state).
export class StreamClient {
  // worker: one started early by boot.js (which may already be streaming the URL's data set).
  constructor(handlers, worker = null) {
    this.worker = worker ?? new Worker(new URL('./worker/stream_worker.js', import.meta.url), { type: 'module' });
    this.handlers = handlers;
    this.pending = new Map();
    this.nextId = 1;
    this.worker.onmessage = ({ data }) => {
      if (data.id != null && this.pending.has(data.id)) {
        this.pending.get(data.id)(data);
        this.pending.delete(data.id);
        return;
      }
      this.handlers[data.type]?.(data);
    };
    this.worker.onerror = (e) => this.handlers.fatal?.({ message: `the stream worker failed: ${e.message}` });
  }

  send(msg) { this.worker.postMessage(msg); }

  // After close() nothing answers: requests get an empty reply at once instead of never.
  request(msg) {
    if (this.closed) return Promise.resolve({});
    const id = this.nextId++;
    return new Promise((resolve) => {
      this.pending.set(id, resolve);
      this.send({ ...msg, id });
    });
  }

  open(apiBase, wsBase, dataset, target) { this.send({ type: 'open', apiBase, wsBase, dataset, target }); }
  setTarget(target) { this.send({ type: 'target', target }); }
  pause() { this.send({ type: 'pause' }); }
  resume() { this.send({ type: 'resume' }); }
  loadFinalValues(n) { this.send({ type: 'compare', n }); }
  // The base mesh is on screen: the worker may now start what would have competed with its first
  // frame (the second decoding worker).
  baseShown() { this.send({ type: 'baseShown' }); }
  // The view draws new data at most every `ms` (draw_schedule.js): the worker posts the changes
  // for the GPU buffers at that pace (and the status for the panel more often).
  setUpdateInterval(ms) { this.send({ type: 'updateInterval', ms }); }
  hover(origin, dir, lift) { return this.request({ type: 'hover', origin, dir, lift }); }
  state(values) { return this.request({ type: 'state', values }).then((d) => d.state ?? null); }
  close() {
    this.send({ type: 'close' });
    this.worker.terminate();
    this.closed = true;
    for (const reply of this.pending.values()) reply({});
    this.pending.clear();
  }
}
