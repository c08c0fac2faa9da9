// The page's count formatter (web/src/ui/format.js) against Intl.NumberFormat('en-US'), an
// independent implementation, on edge cases and seeded random integers; plain node, no browser.
import assert from 'node:assert/strict';
import { formatCount } from '../../web/src/ui/format.js';

const reference = new Intl.NumberFormat('en-US', { maximumFractionDigits: 0 });
const cases = [0, 1, 12, 123, 999, 1000, 1001, 9999, 10000, 65536, 100000, 999999, 1000000, 655362, 1310720, 10485762,
  2 ** 31, 2 ** 53 - 1, -1, -999, -1000, -1234567];
let seed = 12345;
const next = () => (seed = (seed * 1103515245 + 12345) % 2147483648);
for (let i = 0; i < 2000; ++i) cases.push(next() % 10 ** (1 + (i % 12)));
for (const n of cases) assert.equal(formatCount(n), reference.format(n), `formatCount(${n})`);
// Non-integers are rounded first (records per second).
assert.equal(formatCount(1234.4), '1,234');
assert.equal(formatCount(1234.6), '1,235');
console.log(`web_format: ${cases.length + 2} values as Intl.NumberFormat('en-US') formats them`);
