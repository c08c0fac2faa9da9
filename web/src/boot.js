// Starts what the first picture waits for while the page's modules are still loading (a classic
// script in the head runs as soon as it is parsed; main.js, a module, runs only after all its
// imports have arrived and three.js has been compiled). main.js and api.js adopt what is here.
// - The stream worker. When the URL names a data set, the worker opens its stream from its own
//   URL: a message posted to a worker that has not started yet waits for the page's main thread to
//   forward it, and at start-up that thread is busy compiling three.js and the first shaders (in
//   headless Chromium on 2 cores the worker saw the 'open' message 200-300 ms after it was posted).
// - The API answers main.js asks for first: the data set list and the URL's data set.
// - The WebGL2 context. On a software rasterizer (SwiftShader) creating one takes 150-200 ms of
//   the main thread; here it overlaps the module downloads instead of following them. The view
//   hands it to three.js (its `canvas` and `context` options), with three's own attributes.
(() => {
  const boot = (window.lodglobeBoot = { fetches: new Map() });
  const page = new URLSearchParams(location.search);
  if (typeof Worker !== 'undefined') {
    const url = new URL('worker/stream_worker.js', document.baseURI);
    for (const key of ['dataset', 'target', 'workers']) if (page.has(key)) url.searchParams.set(key, page.get(key));
    boot.worker = new Worker(url, { type: 'module' });
  }
  // Keyed by the path after api/v1, as api.js asks for it; each is used once (a retry fetches anew).
  const early = (path) => {
    const p = fetch(new URL(`api/v1${path}`, document.baseURI));
    p.catch(() => {});  // reported where api.js awaits it
    boot.fetches.set(path, p);
  };
  early('/datasets');
  if (page.get('dataset')) early(`/datasets/${encodeURIComponent(page.get('dataset'))}`);
  try {
    boot.canvas = document.createElement('canvas');
    // Made at the size the view will give it (style.css: #view is the window less the 300 px
    // panel; the view's pixel ratio), so that its drawing buffer is allocated once: resizing it
    // when the view took it over cost the main thread ~28 ms on SwiftShader. A different size
    // only costs that resize.
    const ratio = Math.min(2, window.devicePixelRatio || 1);
    boot.canvas.width = Math.floor(Math.max(1, window.innerWidth - 300) * ratio);
    boot.canvas.height = Math.floor(Math.max(1, window.innerHeight) * ratio);
    boot.gl = boot.canvas.getContext('webgl2', {
      alpha: false, depth: true, stencil: false, antialias: page.get('aa') === '1', premultipliedAlpha: true,
      preserveDrawingBuffer: false, powerPreference: 'default', failIfMajorPerformanceCaveat: false,
    });
    // The extensions three.js enables when it takes the context (WebGLExtensions.init and the
    // few it asks for while setting up): each first getExtension is a round trip to the GPU
    // process, here while the modules download instead of after.
    if (boot.gl) for (const name of ['EXT_color_buffer_float', 'WEBGL_clip_cull_distance', 'OES_texture_float_linear',
      'EXT_color_buffer_half_float', 'WEBGL_multisampled_render_to_texture', 'WEBGL_render_shared_exponent',
      'EXT_texture_filter_anisotropic', 'EXT_clip_control', 'KHR_parallel_shader_compile']) boot.gl.getExtension(name);
  } catch { /* no WebGL2: the view makes its own attempt and reports the failure */ }
  if (!boot.gl) boot.canvas = boot.gl = null;
})();
