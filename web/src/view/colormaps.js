// Colour maps as two ramps meeting at a break value: below the break the `low` ramp runs from the
// minimum (its first stop) to the break (its last stop), above it the `high` ramp runs from the
// break to the maximum. That one form gives the three maps the viewer needs:
//   topography  break at 0, so the coastline is exactly where the colour jumps from sea to land;
//   sequential  a perceptual map (viridis' stops) over the whole range (no low part);
//   diverging   blue-white-red around 0 (or the middle of the range when it does not contain 0).
// The same stops feed the fragment shader (a ramp texture) and the legend (a CSS gradient).
const hex = (h) => [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16) / 255);

export const COLORMAPS = {
  topography: {
    label: 'Topography / bathymetry',
    low: ['#0a1a40', '#123a78', '#1f5fa8', '#4a8fd0', '#7db8e6', '#a9d6f2'].map(hex),
    high: ['#2f6b35', '#6f9e4c', '#b8b266', '#a57b45', '#7f5a3a', '#d8cfc6', '#ffffff'].map(hex),
    breakAt: () => 0,
  },
  sequential: {
    label: 'Sequential (viridis)',
    low: [],
    high: ['#440154', '#482878', '#3e4989', '#31688e', '#26828e', '#1f9e89', '#35b779', '#6ece58', '#b5de2b', '#fde725'].map(hex),
    breakAt: (min) => min,
  },
  diverging: {
    label: 'Diverging (blue-red)',
    low: ['#2166ac', '#4393c3', '#92c5de', '#d1e5f0', '#f7f7f7'].map(hex),
    high: ['#f7f7f7', '#fddbc7', '#f4a582', '#d6604d', '#b2182b'].map(hex),
    breakAt: (min, max) => (min < 0 && max > 0 ? 0 : (min + max) / 2),
  },
};

// The colour of a ramp (stops evenly spaced over [0, 1]) at t: linear between neighbouring stops.
export function rampAt(stops, t) {
  if (stops.length === 1) return [...stops[0]];
  const x = Math.min(Math.max(t, 0), 1) * (stops.length - 1);
  const i = Math.min(Math.floor(x), stops.length - 2), f = x - i;
  return stops[i].map((c, k) => c + (stops[i + 1][k] - c) * f);
}

// The map as a 2W × 1 RGBA8 texture for the fragment shader: texels [0, W) hold the low ramp from
// its first stop to its last, texels [W, 2W) the high ramp. A texture lookup instead of evaluating
// the stops in the shader (uniform arrays indexed per fragment): on SwiftShader, the software
// rasterizer of a machine without a GPU, a probe drawing 8,000 triangles with each shader took
// 67-93 ms per draw instead of 111-143, and 211-314 ms instead of 264-380 for the first.
export const RAMP_TEXELS = 256;

// Each map's ramp is computed once (the page's start-up made two, 3-7 ms of its main thread each
// before the JIT had warmed up); callers get their own copy (a texture's data is changed in place).
const ramps = new Map();
export function colormapRamp(name) {
  const key = COLORMAPS[name] ? name : 'topography';
  if (!ramps.has(key)) ramps.set(key, computeRamp(COLORMAPS[key]));
  return ramps.get(key).slice();
}

function computeRamp(map) {
  const W = RAMP_TEXELS, out = new Uint8Array(8 * W);
  const fill = (stops, first) => {
    for (let i = 0; i < W; i++) {
      const c = rampAt(stops, i / (W - 1));
      for (let k = 0; k < 3; k++) out[4 * (first + i) + k] = Math.round(255 * c[k]);
      out[4 * (first + i) + 3] = 255;
    }
  };
  if (map.low.length) fill(map.low, 0);
  fill(map.high, W);
  return out;
}

// The uniform values for one map over [min, max] (the ramp texture's data comes from colormapRamp).
export function colormapUniforms(name, min, max) {
  const map = COLORMAPS[name] ?? COLORMAPS.topography;
  let breakValue = map.breakAt(min, max);
  // A topography map on data without sea (or land) keeps its break at 0 and shows one ramp only.
  breakValue = Math.min(Math.max(breakValue, min), max);
  return { hasLow: map.low.length > 1, rangeMin: min, rangeMax: max, breakValue };
}

// CSS gradient (left = min, right = max) for the legend, with the break at its place.
export function colormapGradient(name, min, max) {
  const map = COLORMAPS[name] ?? COLORMAPS.topography;
  const span = max - min || 1;
  const b = Math.min(Math.max(map.breakAt(min, max), min), max);
  const at = (x) => `${(100 * (x - min) / span).toFixed(2)}%`;
  const css = (c) => `rgb(${c.map((x) => Math.round(255 * x)).join(',')})`;
  const parts = [];
  map.low.forEach((c, i) => parts.push(`${css(c)} ${at(min + (b - min) * (i / Math.max(1, map.low.length - 1)))}`));
  map.high.forEach((c, i) => parts.push(`${css(c)} ${at(b + (max - b) * (i / Math.max(1, map.high.length - 1)))}`));
  return `linear-gradient(to right, ${parts.join(', ')})`;
}

// GLSL for the fragment shader: value → colour with the uniforms above. The ramp's t in [0, 1]
// maps onto texel centres (low: 0 .. W-1, high: W .. 2W-1), so linear filtering interpolates
// between neighbouring texels of one ramp only and the colour still jumps exactly at the break
// (the coastline, for topography) inside a triangle.
export const COLORMAP_GLSL = /* glsl */ `
uniform sampler2D ramp;
uniform bool hasLow;
uniform float rangeMin;
uniform float rangeMax;
uniform float breakValue;

vec3 valueColour(float v) {
  const float W = ${RAMP_TEXELS}.0;
  bool low = hasLow && v < breakValue;
  float t = low ? (v - rangeMin) / max(breakValue - rangeMin, 1e-30) : (v - breakValue) / max(rangeMax - breakValue, 1e-30);
  float texel = clamp(t, 0.0, 1.0) * (W - 1.0) + (low ? 0.0 : W);
  return texture(ramp, vec2((texel + 0.5) / (2.0 * W), 0.5)).rgb;
}
`;

// The colour map a data set opens with: the one its metadata names (`display.colormap`, from
// `lodglobe build --colormap`; a GTX geoid grid gets the diverging map, its heights are signed but
// their 0 is no coastline), else the topography map (its break at 0 is the coastline) for heights
// and depths in metres that cross 0, and the perceptual sequential map for anything else (a
// temperature on the topography map would show as land and sea by its sign).
export function defaultColormap(meta) {
  const named = meta.display?.colormap;
  if (typeof named === 'string' && Object.hasOwn(COLORMAPS, named)) return named;
  const min = meta.values?.min, max = meta.values?.max;
  const metres = /^(m|metres?|meters?)$/i.test(meta.units ?? '');
  return metres && min < 0 && max > 0 ? 'topography' : 'sequential';
}
