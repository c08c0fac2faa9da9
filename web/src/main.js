// The page: picks the data set, starts the stream worker, wires the panel's controls to the view
// and the worker, keeps the shareable URL current, and exposes window.lodglobe for tests.
import { listDatasets, getDataset, apiBase, wsBase, ApiError } from './api.js';
import { readUrlState, writeUrlState, parseTarget, formatTarget } from './url_state.js';
import { StreamClient } from './stream_client.js';
import { ProgressPanel } from './ui/progress_panel.js';
import { drawLegend } from './ui/legend.js';
import { parseColourRange, formatRangeParam, parseRangeParam } from './ui/colour_range.js';
import { reliefMaximum } from './ui/relief_range.js';
import { Messages } from './ui/messages.js';
import { formatCount, formatValue } from './ui/format.js';
import { parseTargetInput } from './ui/target_input.js';
import { decodeNoDataMask, hasData, planeLatLon } from './view/no_data.js';
import { defaultColormap } from './view/colormaps.js';

// The view (three.js, bundled) loads and compiles while the data set list and metadata arrive;
// index.html preloads it.
const viewModule = import('./view/globe_view.js');
// The view (its WebGL context and shader) is set up as soon as it has loaded, data set or not.
// (The callback runs after this module's top level, so `app` below exists by then.)
const viewCreated = viewModule.then(({ GlobeView }) => {
  app.marks.viewModuleMs = performance.now();
  const view = new GlobeView(document.getElementById('view'), () => saveUrl());
  app.marks.viewCreatedMs = performance.now();
  view.compiling?.then(() => { app.marks.compiledMs = performance.now(); });
  return view;
});
viewCreated.catch(() => {});  // reported where it is awaited

const $ = (id) => document.getElementById(id);
const messages = new Messages($('messages'));
const url = readUrlState();
const app = {
  dataset: null, detail: null, status: null, target: parseTarget(url.target), view: null, client: null,
  hello: null, done: null, finalValues: null, hover: null, baseShownAt: null, firstUpdateAt: null,
  completeAt: null, completeShownAt: null, startedAt: performance.now(), fatal: null, marks: {},
};

// The side panel's contents are laid out only once the globe's first frame is drawn (style.css:
// #panel.starting): its first layout took 30-40 ms of the main thread on this VM, in the frames that
// the base mesh waited behind. Also revealed when start-up ends without a picture (an error, no data
// set) and, whatever happens, after two seconds.
function revealPanel() { $('panel').classList.remove('starting'); }
setTimeout(revealPanel, 2000);

function saveUrl() {
  writeUrlState({
    dataset: app.dataset,
    target: formatTarget(app.target),
    cam: app.view?.controls?.state.join(','),
    cmap: $('colormap').value === (app.defaultColormap ?? 'topography') ? null : $('colormap').value,
    range: formatRangeParam($('range-min').value, $('range-max').value),
    relief: $('relief').value === '0' ? null : $('relief').value,
    compare: $('compare').value === 'off' ? null : $('compare').value,
    wire: $('wireframe').checked ? 1 : null,
  });
}

async function loadDatasets() {
  for (;;) {
    try {
      const list = await listDatasets();
      messages.clear('unreachable');
      return list;
    } catch (e) {
      if (!(e instanceof ApiError) || (e.kind !== 'unreachable' && e.kind !== 'not-ready')) throw e;
      // Unreachable: the server is down or the network is; not ready: it is still loading data.
      if (e.kind === 'unreachable') messages.show('unreachable', 'error', `${e.message} Retrying every 3 s…`);
      else messages.show('unreachable', 'info', `${e.message[0].toUpperCase()}${e.message.slice(1)}; retrying…`);
      await new Promise((r) => setTimeout(r, e.kind === 'unreachable' ? 3000 : 500));
    }
  }
}

// Metres and the like: relief in true proportion to the radius; other units: the largest value
// lifts the surface by 1 % of the radius (or 5 % of the plane's extent) at exaggeration 1.
function liftPerUnit(meta, sphere, bounds) {
  const { min, max } = meta.values ?? { min: -1, max: 1 };
  const extreme = Math.max(Math.abs(min), Math.abs(max)) || 1;
  if (sphere) return /^(m|metres?|meters?)$/i.test(meta.units ?? '') && meta.radius ? 1 / meta.radius : 0.01 / extreme;
  return (0.05 * Math.max(bounds.maxX - bounds.minX, bounds.maxY - bounds.minY)) / (max - min || 1);
}

function planeBounds(stream) {
  const g = stream.position_grid;
  return { minX: g.origin[0], maxX: g.origin[0] + g.range, minY: g.origin[1], maxY: g.origin[1] + g.range };
}

// The colour map over the range in the panel's boxes (empty: the data's bounds). A range that does
// not read is reported and the colours stay as they were. Returns whether it was applied.
function applyColours() {
  const meta = app.detail.metadata;
  const data = { min: meta.values?.min ?? -1, max: meta.values?.max ?? 1 };
  $('range-min').placeholder = formatValue(data.min);
  $('range-max').placeholder = formatValue(data.max);
  let range = parseColourRange($('range-min').value, $('range-max').value, data);
  if (range.problem) {
    messages.show('range', 'error', range.problem);
    // The first colours (a shared link's range that does not read) are the data's; later, the last good ones.
    if (app.colourRange) return false;
    range = data;
  } else {
    messages.clear('range');
  }
  const { min, max } = range;
  const name = $('colormap').value;
  app.colourRange = { min, max };
  app.view.setColormap(name, min, max);
  drawLegend($('legend'), {
    name, min, max, units: meta.units, label: meta.long_name || meta.variable || 'value', noData: !!app.noData,
    clippedLow: min > data.min, clippedHigh: max < data.max,
  });
  return true;
}

function applyRelief() {
  const x = Number($('relief').value);
  $('relief-value').textContent = String(x);
  app.view.setRelief(x, app.liftPerUnit);
}

function applyCompare() {
  const mode = $('compare').value;
  if (mode !== 'off' && !app.finalValues) {
    messages.show('compare', 'info', 'Compare mode: loading the full-resolution values…');
    app.client.loadFinalValues(app.detail.n);
  }
  app.view.setCompare(app.finalValues ? mode : 'off');
  $('split-labels').hidden = !(app.finalValues && mode === 'split');
}

function describe(d) {
  const meta = d.metadata;
  return `${meta.name ?? d.id}: ${formatCount(d.n)} vertices (base ${formatCount(d.m)}), ` +
    `${(d.bytes / 1e6).toFixed(2)} MB, ${meta.stream.domain}${meta.units ? `, ${meta.units}` : ''}`;
}

function connectionState(msg) {
  const where = $('st-state');
  if (msg.state === 'open') {
    messages.clear('connection');
    where.textContent = 'streaming';
  } else if (msg.state === 'connecting') {
    where.textContent = msg.detail ? `connecting (${msg.detail})` : 'connecting';
  } else if (msg.state === 'lost') {
    where.textContent = 'connection lost';
    messages.show('connection', 'warning', `Connection to the server lost: ${msg.detail}. The stream resumes from the last record received.`);
  } else if (msg.state === 'failed') {
    where.textContent = 'failed';
    messages.show('connection', 'error', `Stream failed: ${msg.detail}`);
  }
}

// The worker packs the GPU updates at the pace the view draws them (a full level-8 globe costs a
// software rasterizer 0.3-0.8 s a draw, so late in the stream that is every 1-3 s): re-sent when it
// changes by a fifth. Every update packed and posted costs the worker time it would otherwise
// decode in (at 200 ms the updates of a level-8 stream came to 130 MB of slices).
function tellUpdateInterval() {
  const ms = app.view?.dataDrawInterval;
  if (!ms || !app.client) return;
  if (app.updateIntervalSent && Math.abs(ms - app.updateIntervalSent) < 0.2 * app.updateIntervalSent) return;
  app.updateIntervalSent = ms;
  app.client.setUpdateInterval(ms);
}

function onStatus(st) {
  if (!st) return;
  app.status = st;
  app.panel.update(st);
  tellUpdateInterval();
  if (st.complete && !app.completeAt) {
    app.completeAt = performance.now();
    // Complete on screen: after the frame that draws the final update.
    app.view?.whenDrawn(() => { app.completeShownAt = performance.now(); });
  }
  // The rate seen over the last two seconds says when the target will be reached; the view holds
  // back a data draw that would still be running then.
  app.view?.setFinishEstimate(!st.paused && !st.atTarget && st.recordsPerSecond > 0
    ? performance.now() + (1000 * (st.targetVertices - st.vertices)) / st.recordsPerSecond : null, !!st.atTarget);
  const where = $('st-state');
  if (st.atTarget && !st.paused) where.textContent = st.complete ? 'complete' : 'at target';
  else if (st.paused) where.textContent = 'paused';
  // On its way to a new target (a higher one, or a lower one decoded again from the base); the
  // connection's own states (connecting, lost, failed) stay until it reports again.
  else if (['complete', 'at target', 'paused'].includes(where.textContent)) where.textContent = 'refining';
}

async function hoverAt(clientX, clientY) {
  const { origin, dir, useFinal } = app.view.rayAt(clientX, clientY);
  const reply = await app.client.hover(origin, dir, app.view.lift ?? 0);
  const hit = reply.hit;
  app.hover = hit ? { ...hit, useFinal } : null;
  const out = $('readout');
  if (!hit) { out.textContent = '–'; return app.hover; }
  const units = app.detail.metadata.units ?? '';
  const [x, y, z] = hit.point;
  let where;
  if (app.sphere) {
    const r = Math.hypot(x, y, z);
    const lat = (Math.asin(z / r) * 180) / Math.PI, lon = (Math.atan2(y, x) * 180) / Math.PI;
    app.hover.lat = lat;
    app.hover.lon = lon;
    where = `${Math.abs(lat).toFixed(3)}° ${lat >= 0 ? 'N' : 'S'}, ${Math.abs(lon).toFixed(3)}° ${lon >= 0 ? 'E' : 'W'}`;
  } else {
    where = `x ${x.toFixed(3)}, y ${y.toFixed(3)}`;
  }
  if (app.noData && !hasData(app.noData, ...(app.sphere ? [app.hover.lat, app.hover.lon] : planeLatLon(app.noData, x, y)))) {
    // The value there was filled in for the hierarchy from the nearest data: not shown as data.
    app.hover.noData = true;
    out.textContent = `${where}: no data (missing in the source grid)`;
    out.dataset.value = '';
    return app.hover;
  }
  const l2 = `${hit.value.toFixed(2)} ${units}`;
  const fin = hit.finalValue != null ? `; original ${hit.finalValue.toFixed(2)} ${units}` : '';
  out.textContent = `${where}: ${useFinal && hit.finalValue != null ? `original ${hit.finalValue.toFixed(2)} ${units} (L2 ${l2})` : `${l2}${fin}`}`;
  out.dataset.value = String(useFinal && hit.finalValue != null ? hit.finalValue : hit.value);
  return app.hover;
}

function wireControls() {
  $('target-go').onclick = () => {
    const read = parseTargetInput($('target-kind').value, $('target-value').value, app.detail);
    if (read.problem) {
      messages.show('target', 'error', read.problem);  // the target stays as it was
      return;
    }
    if (read.note) messages.show('target', 'info', read.note);
    else messages.clear('target');
    app.target = read.target;
    app.client.setTarget(app.target);
    saveUrl();
  };
  $('stop').onclick = () => {
    app.target = { vertices: app.status?.vertices ?? app.detail.m };
    app.client.setTarget(app.target);
    saveUrl();
  };
  $('pause').onclick = () => app.client.pause();
  $('resume').onclick = () => app.client.resume();
  $('colormap').onchange = () => { applyColours(); saveUrl(); };
  for (const id of ['range-min', 'range-max']) $(id).onchange = () => { if (applyColours()) saveUrl(); };
  $('range-reset').onclick = () => { $('range-min').value = $('range-max').value = ''; applyColours(); saveUrl(); };
  $('relief').oninput = () => { applyRelief(); saveUrl(); };
  $('wireframe').onchange = () => { app.view.setWireframe($('wireframe').checked); saveUrl(); };
  $('compare').onchange = () => { applyCompare(); saveUrl(); };
  $('reset-camera').onclick = () => app.view.controls.reset();
  $('dataset').onchange = () => {
    const q = new URLSearchParams({ dataset: $('dataset').value });
    location.assign(`${location.pathname}?${q}`);
  };
  let inFlight = false, queued = null;
  app.view.canvas.addEventListener('pointermove', (e) => {
    queued = [e.clientX, e.clientY];
    if (inFlight) return;
    const run = async () => {
      inFlight = true;
      while (queued) {
        const [x, y] = queued;
        queued = null;
        await hoverAt(x, y);
      }
      inFlight = false;
    };
    run();
  });
}

async function start() {
  if (url.cmap) $('colormap').value = url.cmap;
  if (url.range) ({ lo: $('range-min').value, hi: $('range-max').value } = parseRangeParam(url.range));
  if (url.relief) $('relief').value = url.relief;
  if (url.compare) $('compare').value = url.compare;
  $('wireframe').checked = url.wire === '1';
  if (app.target?.vertices != null) { $('target-kind').value = 'v'; $('target-value').value = app.target.vertices; }
  if (app.target?.error != null) { $('target-kind').value = 'e'; $('target-value').value = app.target.error; }

  // The worker starts now: its WebAssembly decoder and Draco load while the page asks for the data
  // sets and sets up the view. Its events wait, in order, until the view and the panel exist.
  const queued = [];
  const deliver = (handlers) => Object.fromEntries(Object.entries(handlers).map(([type, fn]) =>
    [type, (d) => (app.viewReady || type === 'fatal' || type === 'warning' ? fn(d) : queued.push(() => fn(d)))]));
  app.client = new StreamClient(deliver({
    hello: (d) => { app.hello = d.hello; onStatus(d.status); },
    update: (u) => {
      app.view.applyUpdate(u);
      if (!app.firstUpdateAt) {
        app.firstUpdateAt = performance.now();
        // The base is on screen once the frame after this update has been drawn.
        app.view.whenDrawn(() => { app.baseShownAt = performance.now(); revealPanel(); app.client.baseShown(); });
        app.view.drawIfReady();
      }
      onStatus(u.status);
    },
    status: (d) => onStatus(d.status),
    done: (d) => { app.done = d.done; onStatus(d.status); },
    connection: (d) => { connectionState(d); onStatus(d.status); },
    finalValues: (d) => {
      app.finalValues = d.values;
      app.view.setFinalValues(d.values);
      messages.clear('compare');
      applyCompare();
    },
    warning: (d) => messages.show('compare', 'warning', d.message),
    fatal: (d) => { app.fatal = d.message; messages.show('fatal', 'error', d.message); },
  }), window.lodglobeBoot?.worker);
  // The URL's data set's metadata (what the view is set up from) is asked for beside the list.
  const early = url.dataset ? getDataset(url.dataset) : null;
  early?.catch(() => {});  // awaited below, unless the list says the data set is missing
  let list;
  try {
    list = await loadDatasets();
    app.marks.datasetsMs = performance.now();
  } catch (e) {
    messages.show('datasets', 'error', `The data set list did not load: ${e.message}`);
    return;
  }
  const select = $('dataset');
  for (const d of list) select.append(new Option(`${d.name ?? d.id} (${formatCount(d.n)} vertices)`, d.id));
  if (!list.length) {
    messages.show('datasets', 'error', 'This server has no data sets (lodglobe serve --data DIR: no valid .lod in DIR).');
    return;
  }
  const wanted = url.dataset ?? list[0].id;
  if (!list.some((d) => d.id === wanted)) {
    messages.show('dataset', 'error', `Data set "${wanted}" is not on this server. Available: ${list.map((d) => d.id).join(', ')} (pick one above).`);
    select.value = '';
    select.selectedIndex = -1;
    app.missingDataset = wanted;
    app.client.close();  // its stream, opened from the URL, can only fail
    return;
  }
  select.value = wanted;
  app.dataset = wanted;
  // The stream opens before the metadata is in (the hello carries it; no target means all of it).
  // When the URL named the data set, boot.js's worker has opened it already and ignores this.
  app.client.open(apiBase(), wsBase(), wanted, app.target);
  try {
    app.detail = await (early ?? getDataset(wanted));
    app.marks.detailMs = performance.now();
  } catch (e) {
    messages.show('dataset', 'error', e.kind === 'not-found' ? `Data set "${wanted}" was not found (${e.message}).` : e.message);
    return;
  }
  const meta = app.detail.metadata, stream = meta.stream;
  $('dataset-info').textContent = describe(app.detail);
  app.sphere = stream.domain === 'sphere';
  // A mask fits a sphere, or a plane with the window it was sampled through.
  const mask = decodeNoDataMask(meta);
  app.noData = mask && app.sphere === !mask.plane ? mask : null;
  app.defaultColormap = defaultColormap(meta);
  if (!url.cmap) $('colormap').value = app.defaultColormap;
  const bounds = app.sphere ? null : planeBounds(stream);
  app.liftPerUnit = liftPerUnit(meta, app.sphere, bounds);
  const extreme = Math.max(Math.abs(meta.values?.min ?? 0), Math.abs(meta.values?.max ?? 0));
  $('relief').max = String(reliefMaximum({ sphere: app.sphere, extreme, liftPerUnit: app.liftPerUnit }));
  if (url.relief) $('relief').value = url.relief;  // again: under the default maximum it was clamped to 100
  app.view = await viewCreated;
  app.view.allocate({ n: app.detail.n, m: app.detail.m, sphere: app.sphere, bounds, valueRange: [meta.values?.min, meta.values?.max] });
  app.marks.viewAllocatedMs = performance.now();
  if (url.cam) app.view.controls.state = url.cam.split(',').map(Number);
  app.view.setWireframe($('wireframe').checked);
  app.view.setNoData(app.noData);
  applyColours();
  applyRelief();
  app.panel = new ProgressPanel({
    vertices: $('st-vertices'), bytes: $('st-bytes'), rate: $('st-rate'), error: $('st-error'), target: $('st-target'),
  }, $('curve'));
  app.panel.setDataset({ n: app.detail.n, m: app.detail.m, curve: app.detail.error_curve });

  wireControls();
  app.viewReady = true;
  queued.splice(0).forEach((f) => f());
  if ($('compare').value !== 'off') applyCompare();
}

// The test and benchmark hook: the worker's view of the stream, and what the page shows.
window.lodglobe = {
  app,
  async state({ values = false } = {}) {
    const worker = app.client ? await app.client.state(values) : null;
    return {
      dataset: app.dataset,
      missingDataset: app.missingDataset ?? null,
      n: app.detail?.n ?? null,
      m: app.detail?.m ?? null,
      shownVertices: $('st-vertices').textContent,
      stateText: $('st-state').textContent,
      messages: [...document.querySelectorAll('#messages .message')].map((e) => ({ key: e.dataset.key, text: e.textContent })),
      worker,
      done: app.done,
      compare: app.view?.compare ?? null,
      finalValuesLoaded: !!app.finalValues,
      hover: app.hover,
      readout: $('readout').textContent,
      colourRange: app.colourRange ?? null,
      fatal: app.fatal,
      // Milliseconds since navigation started (performance.now()'s origin).
      timings: {
        baseShownMs: app.baseShownAt, completeMs: app.completeAt, completeShownMs: app.completeShownAt, scriptStartMs: app.startedAt, firstUpdateMs: app.firstUpdateAt,
        ...app.marks,
        worker: Object.fromEntries(Object.entries(worker?.marks ?? {}).map(([k, t]) => [k, t - performance.timeOrigin])),
      },
      framesRendered: app.view?.framesRendered ?? 0,
      firstRenders: app.view?.firstRenders ?? [],
      growths: app.view?.growths ?? [],
    };
  },
  countColouredPixels: () => app.view?.countColouredPixels() ?? { coloured: 0, total: 0 },
  findNoDataPixels: () => app.view?.findNoDataPixels() ?? null,
  frameStats: () => app.view?.frameStats(),
  hoverAt,
};

start().finally(() => { if (!app.viewReady) revealPanel(); });  // no picture coming: show the picker
