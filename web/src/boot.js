// Starts the stream worker while the page's modules are still loading (a classic script in the
// head runs as soon as it is parsed; main.js, a module, runs only after its imports). When the URL
// names a data set, the worker opens its stream from its own URL: a message posted to a worker
// that has not started yet waits for the page's main thread to forward it, and at start-up that
// thread is busy compiling three.js and the first shaders (in headless Chromium on 2 cores the
// worker saw the 'open' message 200-300 ms after it was posted). main.js adopts this worker.
(() => {
  if (typeof Worker === 'undefined') return;
  const page = new URLSearchParams(location.search);
  const url = new URL('worker/stream_worker.js', document.baseURI);
  for (const key of ['dataset', 'target']) if (page.has(key)) url.searchParams.set(key, page.get(key));
  window.lodglobeBoot = { worker: new Worker(url, { type: 'module' }) };
})();
