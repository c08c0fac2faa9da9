// Colour maps as two ramps meeting at a break value: below the break the `low` ramp runs from the
// minimum (its first stop) to the break (its last stop), above it the `high` ramp runs from the
// break to the maximum. That one form gives the three maps the viewer needs:
//   topography  break at 0, so the coastline is exactly where the colour jumps from sea to land;
//   sequential  a perceptual map (viridis' stops) over the whole range (no low part);
//   diverging   blue-white-red around 0 (or the middle of the range when it does not contain 0).
// The same stops feed the fragment shader (uniform arrays) and the legend (a CSS gradient).
const hex = (h) => [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16) / 255);

export const MAX_STOPS = 10;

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

// The uniform values for one map over [min, max].
export function colormapUniforms(name, min, max) {
  const map = COLORMAPS[name] ?? COLORMAPS.topography;
  const pad = (stops) => {
    const out = new Float32Array(3 * MAX_STOPS);
    stops.forEach((c, i) => out.set(c, 3 * i));
    return out;
  };
  let breakValue = map.breakAt(min, max);
  // A topography map on data without sea (or land) keeps its break at 0 and shows one ramp only.
  breakValue = Math.min(Math.max(breakValue, min), max);
  return {
    lowStops: pad(map.low), lowCount: map.low.length,
    highStops: pad(map.high), highCount: map.high.length,
    rangeMin: min, rangeMax: max, breakValue,
  };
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

// GLSL for the fragment shader: value → colour with the uniforms above.
export const COLORMAP_GLSL = /* glsl */ `
uniform vec3 lowStops[${MAX_STOPS}];
uniform vec3 highStops[${MAX_STOPS}];
uniform int lowCount;
uniform int highCount;
uniform float rangeMin;
uniform float rangeMax;
uniform float breakValue;

vec3 rampColour(vec3 stops[${MAX_STOPS}], int count, float t) {
  float x = clamp(t, 0.0, 1.0) * float(count - 1);
  int i = int(min(floor(x), float(count - 2)));
  // Dynamic indexing of uniform arrays is allowed in GLSL ES 3.00 (WebGL2).
  return mix(stops[i], stops[i + 1], x - float(i));
}

vec3 valueColour(float v) {
  if (v < breakValue && lowCount > 1)
    return rampColour(lowStops, lowCount, (v - rangeMin) / max(breakValue - rangeMin, 1e-30));
  return rampColour(highStops, highCount, (v - breakValue) / max(rangeMax - breakValue, 1e-30));
}
`;
