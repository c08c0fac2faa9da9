// What a shared link carries, in the URL's query: ?dataset=ID&target=v:N|e:E&cam=a,b,c&cmap=NAME
// &range=LO,HI (either may be empty)&relief=X&compare=off|final|split&wire=1. Written with replaceState (no history entry per drag).
const KEYS = ['dataset', 'target', 'cam', 'cmap', 'range', 'relief', 'compare', 'wire'];

export function readUrlState() {
  const q = new URLSearchParams(location.search);
  const out = {};
  for (const k of KEYS) if (q.has(k)) out[k] = q.get(k);
  return out;
}

// "v:12000" → {vertices: 12000}; "e:0.01" → {error: 0.01}; anything else → null (the whole stream).
export function parseTarget(text) {
  const m = /^([ve]):([0-9.eE+-]+)$/.exec(text ?? '');
  if (!m || !Number.isFinite(Number(m[2]))) return null;
  return m[1] === 'v' ? { vertices: Math.round(Number(m[2])) } : { error: Number(m[2]) };
}

export function formatTarget(target) {
  if (target?.vertices != null) return `v:${target.vertices}`;
  if (target?.error != null) return `e:${target.error}`;
  return null;
}

let pending = null;
export function writeUrlState(state) {
  clearTimeout(pending);
  pending = setTimeout(() => {
    const q = new URLSearchParams(location.search);
    for (const k of KEYS) {
      if (state[k] == null || state[k] === '') q.delete(k);
      else q.set(k, String(state[k]));
    }
    history.replaceState(null, '', `${location.pathname}?${q.toString().replace(/%2C/g, ',').replace(/%3A/g, ':')}`);
  }, 200);
}
