// The target typed into the panel — a vertex count or a relative L2 error — read before it is sent,
// so that a typo is reported instead of quietly meaning "all of them" (an unparsable box used to
// stream to n). Counts may carry the thousands separators the panel itself shows (655,362).
import { formatCount } from './format.js';

// kind: 'v' (vertices) or 'e' (relative L2 error); m, n: the data set's base and full counts.
// Returns { target } ({ vertices } or { error }) and possibly a `note` when a count was brought into
// [m, n], or { problem } (nothing to send) with what to type instead.
export function parseTargetInput(kind, text, { m, n }) {
  const typed = String(text ?? '').trim();
  if (typed === '') return { target: { vertices: n } };
  if (kind === 'e') {
    const percent = typed.endsWith('%');
    const x = Number(percent ? typed.slice(0, -1).trim() : typed);
    if (!Number.isFinite(x) || !(x > 0))
      return { problem: `target error "${typed}": give a relative L2 error above 0, e.g. 0.01 or 1 %` };
    return { target: { error: percent ? x / 100 : x } };
  }
  const plain = /^[+]?\d{1,3}(,\d{3})+$/.test(typed) ? typed.replace(/,/g, '') : typed.replace(/_/g, '');
  const x = Number(plain);
  if (plain === '' || !Number.isFinite(x))
    return { problem: `target "${typed}" is not a vertex count: give a number from ${formatCount(m)} to ${formatCount(n)}, or leave the box empty for all of them` };
  const v = Math.round(x);
  if (v < m) return { target: { vertices: m }, note: `${formatCount(v)} is below the base mesh: the coarsest is ${formatCount(m)} vertices` };
  if (v > n) return { target: { vertices: n }, note: `${formatCount(v)} is more than the data set has: all ${formatCount(n)} vertices` };
  return { target: { vertices: v } };
}
