// The colour range typed into the panel: the values the colour map spans, the end colours beyond
// (to see detail within part of the data: the continental shelves of ETOPO5 at -200..0 m, the
// tropical band of a temperature). An empty box is the data's own bound there. Read before it is
// applied, so that a typo is reported and changes nothing.
import { formatCount } from './format.js';

// Numbers as people type them: "-200", "1e-3", "1,000" (the panel's separators), "−200" (a minus sign).
function readNumber(text) {
  const t = String(text ?? '').trim().replace(/\u2212/g, '-');
  if (t === '') return null;
  const plain = /^[+-]?\d{1,3}(,\d{3})+(\.\d*)?$/.test(t) ? t.replace(/,/g, '') : t;
  const x = plain === '' ? NaN : Number(plain);
  return Number.isFinite(x) ? x : NaN;
}

// lo, hi: the boxes' text; min, max: the data's range. Returns { min, max, custom } (custom: a box
// holds a bound) or { problem } with what to type instead.
export function parseColourRange(lo, hi, { min, max }) {
  const a = readNumber(lo), b = readNumber(hi);
  if (Number.isNaN(a) || Number.isNaN(b)) {
    const bad = Number.isNaN(a) ? lo : hi;
    return { problem: `colour range "${String(bad).trim()}" is not a number: give values such as ${fmt(min)} and ${fmt(max)}, or leave a box empty for the data's own bound` };
  }
  const from = a ?? min, to = b ?? max;
  if (!(from < to))
    return { problem: `colour range ${fmt(from)} .. ${fmt(to)} is empty: the lower bound must be below the upper one` };
  return { min: from, max: to, custom: a != null || b != null };
}

// The URL's form, "lo,hi" with either side possibly empty ("-200," keeps the data's maximum).
export function formatRangeParam(lo, hi) {
  const a = String(lo ?? '').trim(), b = String(hi ?? '').trim();
  return a === '' && b === '' ? null : `${a},${b}`;
}
export function parseRangeParam(text) {
  const m = /^([^,]*),([^,]*)$/.exec(text ?? '');
  return m ? { lo: m[1], hi: m[2] } : { lo: '', hi: '' };
}

function fmt(x) {
  return Number.isInteger(x) && Math.abs(x) < 1e15 ? formatCount(x) : String(+x.toPrecision(6));
}
