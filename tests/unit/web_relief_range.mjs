// The relief slider's top (web/src/ui/relief_range.js) for the demo's data sets and the edges.
//   node tests/unit/web_relief_range.mjs
import assert from 'node:assert/strict';
import { reliefMaximum } from '../../web/src/ui/relief_range.js';

const R = 6371000;
// Metres on the Earth: true proportion at x1 (lift per unit 1/R).
assert.equal(reliefMaximum({ sphere: true, extreme: 10376, liftPerUnit: 1 / R }), 100);    // ETOPO5: x92 wanted
assert.equal(reliefMaximum({ sphere: true, extreme: 106.99, liftPerUnit: 1 / R }), 10000); // EGM96: x8,932 wanted
assert.equal(reliefMaximum({ sphere: true, extreme: 400, liftPerUnit: 1 / R }), 5000);     // x2,389 wanted
assert.equal(reliefMaximum({ sphere: true, extreme: 955.5, liftPerUnit: 1 / R }), 2000);   // x1,000.2 wanted: the next step up
assert.equal(reliefMaximum({ sphere: true, extreme: 955.7, liftPerUnit: 1 / R }), 1000);   // x999.96 wanted
// Other units lift 1 % of the radius at x1 (lift per unit 0.01 / extreme): x15 wanted, 100 kept.
assert.equal(reliefMaximum({ sphere: true, extreme: 32.1, liftPerUnit: 0.01 / 32.1 }), 100);
// A plane, a constant field, nonsense: the default.
assert.equal(reliefMaximum({ sphere: false, extreme: 100, liftPerUnit: 1e-6 }), 100);
assert.equal(reliefMaximum({ sphere: true, extreme: 0, liftPerUnit: 1 / R }), 100);
assert.equal(reliefMaximum({ sphere: true, extreme: 1, liftPerUnit: 0 }), 100);
assert.equal(reliefMaximum({ sphere: true, extreme: NaN, liftPerUnit: 1 / R }), 100);
assert.equal(reliefMaximum({ sphere: true, extreme: 1e-300, liftPerUnit: 1e-300 }), 100);
console.log('web_relief_range: slider tops checked');
