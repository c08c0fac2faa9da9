// The browser client's colour maps (web/src/view/colormaps.js): the ramp texture the fragment
// shader samples must show what the legend's CSS gradient shows. Checked against the gradient
// string itself (parsed here: its colour stops and their percentages), evaluated at every texel's
// value over a range that puts the break inside, at an end, and outside the data.
//   node tests/unit/web_colormaps.mjs
import assert from 'node:assert/strict';
import { COLORMAPS, RAMP_TEXELS, colormapRamp, colormapUniforms, colormapGradient, defaultColormap } from '../../web/src/view/colormaps.js';

// "linear-gradient(to right, rgb(r,g,b) p%, ...)" → [{ at: 0..1, rgb: [0..255] }]
function parseGradient(css) {
  const stops = [...css.matchAll(/rgb\((\d+),(\d+),(\d+)\) (-?[\d.]+)%/g)].map((m) => ({ at: Number(m[4]) / 100, rgb: [m[1], m[2], m[3]].map(Number) }));
  assert.ok(stops.length >= 2, `no stops in ${css}`);
  return stops;
}

// The colour at x (0..1) of one ramp's part of the gradient (its stops, in order): CSS interpolates
// linearly between consecutive stops and holds the end colours beyond them.
function gradientAt(stops, x) {
  if (x <= stops[0].at) return stops[0].rgb;
  for (let i = 0; i + 1 < stops.length; i++) {
    const a = stops[i], b = stops[i + 1];
    if (x > b.at) continue;
    const f = b.at > a.at ? (x - a.at) / (b.at - a.at) : 1;
    return a.rgb.map((c, k) => c + (b.rgb[k] - c) * f);
  }
  return stops.at(-1).rgb;
}

let checked = 0;
for (const name of Object.keys(COLORMAPS)) {
  for (const [min, max] of [[-8000, 6000], [-1, 1], [10, 30], [-30, -10]]) {
    const ramp = colormapRamp(name);
    const u = colormapUniforms(name, min, max);
    const W = RAMP_TEXELS;
    assert.equal(ramp.length, 8 * W);
    // The gradient lists the low ramp's stops, then the high ramp's (both meet at the break).
    const all = parseGradient(colormapGradient(name, min, max)), nLow = COLORMAPS[name].low.length;
    const part = { low: all.slice(0, nLow), high: all.slice(nLow) };
    const span = max - min;
    // Every texel of each ramp that the shader can reach, at the value it stands for.
    const halves = [];
    if (u.hasLow && u.breakValue > min) halves.push({ first: 0, lo: min, hi: u.breakValue, side: 'low' });
    if (u.breakValue < max) halves.push({ first: W, lo: u.breakValue, hi: max, side: 'high' });
    assert.ok(halves.length > 0, `${name} over [${min}, ${max}] uses no ramp`);
    for (const h of halves) {
      for (let i = 0; i < W; i++) {
        const v = h.lo + (h.hi - h.lo) * (i / (W - 1));
        const want = gradientAt(part[h.side], (v - min) / span);
        for (let k = 0; k < 3; k++) {
          const got = ramp[4 * (h.first + i) + k];
          // Both sides round to 8 bits (the gradient's rgb() and the texel): at most 1 apart.
          assert.ok(Math.abs(got - want[k]) <= 1.01,
            `${name} [${min}, ${max}] value ${v.toFixed(3)} (texel ${h.first + i}) channel ${k}: texture ${got}, legend ${want[k].toFixed(2)}`);
        }
        assert.equal(ramp[4 * (h.first + i) + 3], 255);
        checked++;
      }
    }
  }
}
// The break: topography's last sea texel and first land texel are the two ramps' end stops, so the
// colour jumps at 0 instead of blending sea into land.
{
  const ramp = colormapRamp('topography'), W = RAMP_TEXELS, t = COLORMAPS.topography;
  const rgb = (i) => [0, 1, 2].map((k) => ramp[4 * i + k]);
  assert.deepEqual(rgb(W - 1), t.low.at(-1).map((c) => Math.round(255 * c)));
  assert.deepEqual(rgb(W), t.high[0].map((c) => Math.round(255 * c)));
  assert.notDeepEqual(rgb(W - 1), rgb(W));
}
// The map a data set opens with: topography for heights and depths in metres, sequential otherwise.
assert.equal(defaultColormap({ units: 'METERS', values: { min: -10376, max: 7833 } }), 'topography');
assert.equal(defaultColormap({ units: 'm', values: { min: -5, max: 5 } }), 'topography');
assert.equal(defaultColormap({ units: 'Deg C', values: { min: -0.9, max: 32.1 } }), 'sequential');
assert.equal(defaultColormap({ units: 'm', values: { min: 10, max: 90 } }), 'sequential');  // heights above 0 only
assert.equal(defaultColormap({ units: '', values: { min: -1, max: 1 } }), 'sequential');
assert.equal(defaultColormap({}), 'sequential');
// The map the metadata names wins (a geoid: metres crossing 0, but no coastline); an unknown name
// or a non-string is ignored.
assert.equal(defaultColormap({ units: 'm', values: { min: -107, max: 85 }, display: { colormap: 'diverging' } }), 'diverging');
assert.equal(defaultColormap({ units: 'Deg C', values: { min: -1, max: 32 }, display: { colormap: 'topography' } }), 'topography');
assert.equal(defaultColormap({ units: 'm', values: { min: -107, max: 85 }, display: { colormap: 'rainbow' } }), 'topography');
assert.equal(defaultColormap({ units: 'm', values: { min: -107, max: 85 }, display: { colormap: 'constructor' } }), 'topography');
assert.equal(defaultColormap({ units: 'm', values: { min: -107, max: 85 }, display: { colormap: 7 } }), 'topography');
console.log(`web_colormaps: ${checked} texels agree with the legend's gradient; default maps checked`);
