// The browser's no-data rule (web/src/view/no_data.js) on the cases tests/unit/test_validity_mask.cpp
// checks for the C++ rule (ValidityMask::valid_at), worked out by hand from the definition; plus the
// metadata decoding and the shader's copy of the rule (its source is checked to read the same
// uniforms the page sets).
//   node tests/unit/web_no_data.mjs
import assert from 'node:assert/strict';
import { decodeNoDataMask, noDataCoverage, hasData, noDataUniforms, planeLatLon, NO_DATA_GLSL } from '../../web/src/view/no_data.js';

// The 4 x 8 global grid of the C++ test (centres at latitudes -67.5 + 45 r, longitudes 22.5 + 45 c)
// with the cells `missing` ([row, col]) gone, as lodglobe build writes it.
function smallMaskJson(missing) {
  const valid = new Array(32).fill(1);
  for (const [r, c] of missing) valid[r * 8 + c] = 0;
  const runs = [];
  let current = 1, length = 0;
  for (const v of valid) {
    if (v !== current) { runs.push(length); current = v; length = 0; }
    length += 1;
  }
  runs.push(length);
  return { rows: 4, cols: 8, lat0: -67.5, dlat: 45, lon0: 22.5, dlon: 45, wrap_lon: true, missing_cells: missing.length, runs };
}
const smallMask = (missing) => decodeNoDataMask({ mask: smallMaskJson(missing) });
const near = (a, b) => Math.abs(a - b) <= 1e-12;
let checked = 0;
const check = (ok, what) => { assert.ok(ok, what); checked += 1; };

const m = smallMask([[1, 2]]);
check(m && m.missingCells === 1 && m.valid.length === 32 && m.texels[10] === 0 && m.texels[9] === 255, 'decoded');
check(!hasData(m, -22.5, 112.5), 'the missing centre');
check(hasData(m, -22.5, 67.5) && hasData(m, 22.5, 112.5), 'valid centres');
check(near(noDataCoverage(m, -22.5, 90), 0.5) && hasData(m, -22.5, 90), 'halfway: 1/2 counts as data');
check(near(noDataCoverage(m, -22.5, 101.25), 0.25) && !hasData(m, -22.5, 101.25), 'a quarter of the way');
check(near(noDataCoverage(m, 0, 90), 0.75), 'between four centres');
check(near(noDataCoverage(m, -89, 112.5), 1) && hasData(m, 90, 0), 'clamped toward the poles');
const east = smallMask([[2, 7]]);
for (const lon of [0, 360, -360]) check(near(noDataCoverage(east, 22.5, lon), 0.5), `wrap at ${lon}`);
check(near(noDataCoverage(east, 22.5, -11.25), 0.25), 'wrap, a quarter');
check(near(noDataCoverage(east, 22.5, 180), 1), 'far from it');
check(noDataCoverage(m, NaN, 0) === 0, 'NaN');
check(near(noDataCoverage(smallMask([[0, 0]]), -67.5, 22.5), 0), 'a mask starting with a missing cell');

// The regional grid of the C++ test: rows 10..12, columns 350..353, (10, 350) missing.
const regional = decodeNoDataMask({ mask: { rows: 3, cols: 4, lat0: 10, dlat: 1, lon0: 350, dlon: 1, wrap_lon: false, runs: [0, 1, 11] } });
check(hasData(regional, 11, 351) && hasData(regional, 11, -9) && hasData(regional, 12.4, 353.4), 'inside');
for (const [lat, lon] of [[12.6, 352], [9.4, 352], [11, 353.6], [11, 349.4], [11, 170], [10, 350]])
  check(!hasData(regional, lat, lon), `outside or missing at ${lat}, ${lon}`);
check(hasData(regional, 11, 349.6), 'within half a cell west');

// A planar set's window (the C++ test's): x 90..135 E, y 45 S..0.
const planar = decodeNoDataMask({ mask: { ...smallMaskJson([[1, 2]]), plane: { lon0: 90, lon1: 135, lat0: -45, lat1: 0 } } });
check(planar.plane && planar.plane.lon1 === 135, 'plane window decoded');
check(!hasData(planar, ...planeLatLon(planar, 0.5, 0.5)) && hasData(planar, ...planeLatLon(planar, 0, 1)), 'plane points');
check(near(noDataCoverage(planar, ...planeLatLon(planar, 0, 1)), 0.75), 'plane (0, 1) is (0, 90): 3/4');
check(decodeNoDataMask({ mask: { ...smallMaskJson([]), plane: { lon0: 10, lon1: 5, lat0: 0, lat1: 1 } } }) === null, 'an empty window');
check(noDataUniforms(planar).noDataPlane.join() === '90,135,-45,0', 'the window as a uniform');

// Metadata without a mask, or an inconsistent one, gives none.
check(decodeNoDataMask({}) === null && decodeNoDataMask(null) === null, 'no mask');
const bad = (mask) => decodeNoDataMask({ mask }) === null;
check(bad({ rows: 4, cols: 8, lat0: 0, dlat: 45, lon0: 0, dlon: 45, runs: [10, 1, 20] }), 'runs short');
check(bad({ rows: 4, cols: 8, lat0: 0, dlat: 45, lon0: 0, dlon: 45, runs: [10, 1, 22] }), 'runs long');
check(bad({ rows: 4, cols: 8, lat0: 0, dlat: -45, lon0: 0, dlon: 45, runs: [32] }), 'negative spacing');
check(bad({ rows: 1, cols: 8, lat0: 0, dlat: 45, lon0: 0, dlon: 45, runs: [8] }), 'one row');
check(hasData(null, 0, 0), 'no mask: data everywhere');

// The shader reads the uniforms the page sets, and applies the same thresholds.
const u = noDataUniforms(m);
for (const name of Object.keys(u)) check(NO_DATA_GLSL.includes(`uniform ${name === 'noDataOn' || name === 'noDataWrap' ? 'bool' : 'vec'}`) && NO_DATA_GLSL.includes(name), `shader uniform ${name}`);
check(u.noDataCaps[0] === 1 && u.noDataCaps[1] === 1 && u.noDataSize[0] === 8 && u.noDataGeo[3] === 45, 'uniform values');
check(noDataUniforms(null).noDataOn === false, 'off without a mask');
check(NO_DATA_GLSL.includes('fr < -0.5') && NO_DATA_GLSL.includes('0.5 * noDataGeo.w'), 'half-cell edges in the shader');
check(NO_DATA_GLSL.includes('noDataPlane.z + xy.y * (noDataPlane.w - noDataPlane.z)'), 'the window in the shader as in planeLatLon');
console.log(`web_no_data: ${checked} checks passed`);
