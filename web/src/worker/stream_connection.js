// The WebSocket of /api/v1/datasets/{id}/stream (server/README.md, "Streaming protocol"), with
// automatic reconnection: when the connection drops, it reconnects with backoff and asks for the
// stream from the first record it has not received (?from=K), so nothing is sent twice.
const HEADER_MIN = 16;
const RETRY_DELAYS_MS = [250, 500, 1000, 2000, 3000];

export class StreamConnection {
  // handlers: onHello(hello), onBase(bytes), onChunk({index, firstRecord, recordCount, bytes}),
  // onDone(msg), onStatus({state, detail}); resumePoint() → {from, base} for a reconnection.
  constructor(wsUrl, handlers) {
    this.wsUrl = wsUrl;
    this.handlers = handlers;
    this.socket = null;
    this.attempt = 0;
    this.closedByUs = false;
    this.target = null;  // {vertices: N} or {error: E}: sent on reconnection too
    this.paused = false;
    this.bytes = 0;
    this.reconnects = 0;
    this.lastFrom = null;
  }

  open(target) {
    this.target = target;
    this.connect(null);
  }

  connect(from) {
    const url = new URL(this.wsUrl);
    if (this.target?.vertices != null) url.searchParams.set('vertices', String(this.target.vertices));
    if (this.target?.error != null) url.searchParams.set('error', String(this.target.error));
    if (from != null) url.searchParams.set('from', String(from));
    this.lastFrom = from;
    const socket = new WebSocket(url);
    socket.binaryType = 'arraybuffer';
    this.socket = socket;
    this.handlers.onStatus({ state: 'connecting', detail: from != null ? `resuming from record ${from}` : '' });
    socket.onopen = () => {
      this.attempt = 0;
      this.handlers.onStatus({ state: 'open', detail: '' });
      if (this.paused) this.send({ type: 'pause' });
    };
    socket.onmessage = (event) => this.receive(event.data);
    socket.onclose = (event) => {
      if (socket !== this.socket) return;
      this.socket = null;
      if (this.closedByUs) return;
      // 1008/1009: the server refused what we sent; retrying would repeat it.
      if (event.code === 1008 || event.code === 1009) {
        this.handlers.onStatus({ state: 'failed', detail: `the server closed the stream (${event.code} ${event.reason})` });
        return;
      }
      this.scheduleReconnect(event.code);
    };
  }

  scheduleReconnect(code) {
    const delay = RETRY_DELAYS_MS[Math.min(this.attempt, RETRY_DELAYS_MS.length - 1)];
    this.attempt += 1;
    const why = code === 1001 ? 'the server is shutting down' : 'the connection dropped';
    this.handlers.onStatus({ state: 'lost', detail: `${why}; reconnecting in ${(delay / 1000).toFixed(1)} s (attempt ${this.attempt})` });
    setTimeout(() => {
      if (this.closedByUs) return;
      this.reconnects += 1;
      const resume = this.handlers.resumePoint();
      this.connect(resume.base ? null : resume.from);
    }, delay);
  }

  receive(data) {
    if (typeof data === 'string') {
      const msg = JSON.parse(data);
      if (msg.type === 'hello') this.handlers.onHello(msg);
      else if (msg.type === 'done') this.handlers.onDone(msg);
      else if (msg.type === 'error') this.handlers.onStatus({ state: 'failed', detail: `${msg.error}: ${msg.detail}` });
      return;
    }
    this.bytes += data.byteLength;
    const view = new DataView(data);
    if (data.byteLength < HEADER_MIN) return;
    const type = view.getUint8(0);
    const headerSize = view.getUint16(2, true);
    if (headerSize > data.byteLength) return;
    if (type === 1) this.handlers.onBase(new Uint8Array(data, headerSize));
    else if (type === 2) {
      // A batch (protocol 2): k whole chunks back to back, each with its size and record count in
      // the header; each is handed on as its own chunk.
      const first = view.getUint32(4, true);
      const k = headerSize >= 20 ? view.getUint32(16, true) : 0;
      if (k === 0 || headerSize < 20 + 8 * k) return;
      let offset = headerSize, record = view.getUint32(8, true);
      for (let i = 0; i < k; i += 1) {
        const size = view.getUint32(20 + 8 * i, true), recordCount = view.getUint32(24 + 8 * i, true);
        if (offset + size > data.byteLength) return;
        this.handlers.onChunk({ index: first + i, firstRecord: record, recordCount, bytes: new Uint8Array(data, offset, size) });
        offset += size;
        record += recordCount;
      }
    }
  }

  send(message) {
    if (this.socket?.readyState === WebSocket.OPEN) this.socket.send(JSON.stringify(message));
  }

  setTarget(target) {
    this.target = target;
    this.send({ target });
  }

  pause() {
    this.paused = true;
    this.send({ type: 'pause' });
  }

  resume() {
    this.paused = false;
    this.send({ type: 'resume' });
  }

  close() {
    this.closedByUs = true;
    this.socket?.close(1000);
    this.socket = null;
  }
}
