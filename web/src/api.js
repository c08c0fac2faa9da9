// The server's HTTP API (server/README.md) with failures sorted into what the user should be told:
// the server cannot be reached, the data set does not exist, or the server answered with an error.
export class ApiError extends Error {
  constructor(kind, message, status = 0) {
    super(message);
    this.kind = kind;  // 'unreachable' | 'not-found' | 'not-ready' | 'server'
    this.status = status;
  }
}

// from: the page's base URL (the page's directory); the worker passes its own equivalent.
export function apiBase(from = document.baseURI) {
  return new URL('api/v1', from).href.replace(/\/$/, '');
}

export function wsBase(from = document.baseURI) {
  const u = new URL(apiBase(from));
  u.protocol = u.protocol === 'https:' ? 'wss:' : 'ws:';
  return u.href.replace(/\/$/, '');
}

// boot.js asks for the first answers before the modules have loaded; each is taken once.
function takeEarly(path) {
  const fetches = globalThis.lodglobeBoot?.fetches;
  const early = fetches?.get(path);
  fetches?.delete(path);
  return early;
}

async function getJson(path) {
  let response;
  try {
    response = await (takeEarly(path) ?? fetch(`${apiBase()}${path}`));
  } catch (e) {
    throw new ApiError('unreachable', `The lodglobe server at ${new URL(apiBase()).host} cannot be reached (${e.message}).`);
  }
  let body = null;
  try { body = await response.json(); } catch { /* an error page that is not JSON */ }
  if (response.status === 404) throw new ApiError('not-found', body?.detail ?? body?.error ?? 'not found');
  if (response.status === 503) throw new ApiError('not-ready', `the server is not ready: ${body?.detail ?? body?.error ?? ''}`, 503);
  if (!response.ok) throw new ApiError('server', `${response.status}: ${body?.error ?? response.statusText}${body?.detail ? ` (${body.detail})` : ''}`);
  return body;
}

export const listDatasets = () => getJson('/datasets').then((j) => j.datasets);
export const getDataset = (id) => getJson(`/datasets/${encodeURIComponent(id)}`);
