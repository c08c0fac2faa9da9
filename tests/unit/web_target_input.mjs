// The panel's target box (web/src/ui/target_input.js): what each kind of input becomes; plain node.
import assert from 'node:assert/strict';
import { parseTargetInput } from '../../web/src/ui/target_input.js';

const set = { m: 4000, n: 655362 };
const t = (kind, text) => parseTargetInput(kind, text, set);
let cases = 0;
const is = (got, want, what) => { assert.deepEqual(got, want, what); cases++; };
// Empty: everything.
is(t('v', ''), { target: { vertices: 655362 } }, 'empty');
is(t('v', '   '), { target: { vertices: 655362 } }, 'blank');
is(t('e', ''), { target: { vertices: 655362 } }, 'empty error box');
// Counts, as typed or as the panel shows them.
is(t('v', '100000'), { target: { vertices: 100000 } }, 'plain');
is(t('v', '100,000'), { target: { vertices: 100000 } }, 'thousands separators');
is(t('v', '1,234,567').target, { vertices: 655362 }, 'separators, above n');
is(t('v', '100_000'), { target: { vertices: 100000 } }, 'underscores');
is(t('v', '1e5'), { target: { vertices: 100000 } }, 'exponent');
is(t('v', '12345.6'), { target: { vertices: 12346 } }, 'rounded');
is(t('v', ' 50000 '), { target: { vertices: 50000 } }, 'spaces around');
is(t('v', '4000'), { target: { vertices: 4000 } }, 'm itself');
is(t('v', '655362'), { target: { vertices: 655362 } }, 'n itself');
// Brought into [m, n], and said so.
let r = t('v', '100');
is(r.target, { vertices: 4000 }, 'below m'); assert.match(r.note, /below the base mesh: the coarsest is 4,000/);
r = t('v', '0');
is(r.target, { vertices: 4000 }, 'zero');
r = t('v', '-5');
is(r.target, { vertices: 4000 }, 'negative');
r = t('v', '9999999');
is(r.target, { vertices: 655362 }, 'above n'); assert.match(r.note, /all 655,362 vertices/);
// Not a count: nothing is sent, and the message says what to type.
for (const bad of ['lots', '12abc', '1,00', '10,0000', 'NaN', 'Infinity', '-', ',']) {
  r = t('v', bad);
  assert.equal(r.target, undefined, `"${bad}" sends nothing`);
  assert.match(r.problem, /is not a vertex count: give a number from 4,000 to 655,362, or leave the box empty/, bad);
  cases++;
}
// Errors.
is(t('e', '0.01'), { target: { error: 0.01 } }, 'error');
is(t('e', '1e-3'), { target: { error: 0.001 } }, 'error, exponent');
is(t('e', '2 %'), { target: { error: 0.02 } }, 'percent');
is(t('e', '0.5%'), { target: { error: 0.005 } }, 'percent, no space');
for (const bad of ['0', '-0.1', 'abc', '%', 'Infinity']) {
  r = t('e', bad);
  assert.equal(r.target, undefined, `error "${bad}" sends nothing`);
  assert.match(r.problem, /give a relative L2 error above 0/, bad);
  cases++;
}
console.log(`web_target_input: ${cases} inputs read as intended`);
