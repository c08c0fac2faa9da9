// The colour range boxes (web/src/ui/colour_range.js): what they accept, what they refuse with a
// message, and the URL's form.
//   node tests/unit/web_colour_range.mjs
import assert from 'node:assert/strict';
import { parseColourRange, formatRangeParam, parseRangeParam } from '../../web/src/ui/colour_range.js';

const etopo = { min: -10376, max: 7833 };
// Empty boxes: the data's range, not custom.
assert.deepEqual(parseColourRange('', '', etopo), { min: -10376, max: 7833, custom: false });
assert.deepEqual(parseColourRange('  ', undefined, etopo), { min: -10376, max: 7833, custom: false });
// Either bound alone, the other the data's.
assert.deepEqual(parseColourRange('-200', '', etopo), { min: -200, max: 7833, custom: true });
assert.deepEqual(parseColourRange('', '500', etopo), { min: -10376, max: 500, custom: true });
// As people type numbers: a minus sign, the panel's thousands separators, exponents, beyond the data.
assert.deepEqual(parseColourRange('\u2212200', '1,000', etopo), { min: -200, max: 1000, custom: true });
assert.deepEqual(parseColourRange('-1e3', '2.5E3', etopo), { min: -1000, max: 2500, custom: true });
assert.deepEqual(parseColourRange('-20000', '20000', etopo), { min: -20000, max: 20000, custom: true });
// Refused with what to type: not a number, an empty or reversed range.
for (const [lo, hi, pattern] of [
  ['abc', '', /"abc" is not a number.*-10,376 and 7,833/],
  ['', '12m', /"12m" is not a number/],
  ['1,00', '', /"1,00" is not a number/],
  ['Infinity', '', /not a number/],
  ['500', '-500', /500 .. -500 is empty/],
  ['8000', '', /8,000 .. 7,833 is empty/],
  ['3', '3', /is empty/],
]) {
  const r = parseColourRange(lo, hi, etopo);
  assert.ok(r.problem && pattern.test(r.problem), `${lo} / ${hi}: ${JSON.stringify(r)}`);
}
// Non-integer data bounds in the message keep their digits.
assert.match(parseColourRange('x', '', { min: -1.87654321, max: 31.5 }).problem, /-1\.87654 and 31\.5/);
// The URL's form and back.
assert.equal(formatRangeParam('', ''), null);
assert.equal(formatRangeParam(' -200 ', ''), '-200,');
assert.equal(formatRangeParam('', '500'), ',500');
assert.deepEqual(parseRangeParam('-200,500'), { lo: '-200', hi: '500' });
assert.deepEqual(parseRangeParam(',500'), { lo: '', hi: '500' });
assert.deepEqual(parseRangeParam('junk'), { lo: '', hi: '' });
assert.deepEqual(parseRangeParam('1,2,3'), { lo: '', hi: '' });
console.log('web_colour_range: accepted, refused and URL forms checked');
