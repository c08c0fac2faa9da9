// Where the source grid had no data: the .lod metadata's "mask" (codec/include/lodglobe/
// validity_mask.hpp, codec/FORMAT.md), whose cells were filled from their neighbours for the
// hierarchy. The surface shader greys them out per pixel and the hover readout says "no data"
// there, both by the rule of ValidityMask::valid_at: the validity (1 or 0) interpolated bilinearly
// between cell centres is at least 1/2; beyond the outermost rows it is clamped when they reach
// within a row spacing of the pole and missing farther than half a cell out otherwise; likewise in
// longitude for a grid that does not wrap. Plain module (no three.js): node tests import it.

// The grey of the missing cells (before shading), and the legend's swatch of it.
export const NO_DATA_RGB = [0.62, 0.62, 0.62];
export const NO_DATA_CSS = `rgb(${NO_DATA_RGB.map((c) => Math.round(255 * c)).join(',')})`;

// The mask from the metadata, or null when it has none (or an inconsistent one: the server checks
// it when it loads the file, so that is not expected). `valid` holds 0/1 per cell, `texels` 0/255.
export function decodeNoDataMask(meta) {
  const j = meta?.mask;
  if (!j || typeof j !== 'object') return null;
  const { rows, cols, lat0, dlat, lon0, dlon } = j;
  if (![rows, cols].every((x) => Number.isInteger(x) && x >= 2) || ![lat0, dlat, lon0, dlon].every(Number.isFinite) ||
      !(dlat > 0 && dlon > 0) || !Array.isArray(j.runs)) return null;
  const cells = rows * cols;
  const valid = new Uint8Array(cells);
  let at = 0, value = 1;
  for (const run of j.runs) {
    if (!Number.isInteger(run) || run < 0 || at + run > cells) return null;
    if (value) valid.fill(1, at, at + run);
    at += run;
    value ^= 1;
  }
  if (at !== cells) return null;
  let plane = null;
  if (j.plane) {
    const { lon0: a, lon1: b, lat0: c, lat1: d } = j.plane;
    if (![a, b, c, d].every(Number.isFinite) || !(b > a && d > c)) return null;
    plane = { lon0: a, lon1: b, lat0: c, lat1: d };
  }
  const texels = new Uint8Array(cells);
  for (let i = 0; i < cells; ++i) texels[i] = valid[i] ? 255 : 0;
  const last = rows - 1;
  return {
    rows, cols, lat0, dlat, lon0, dlon, wrapLon: !!j.wrap_lon, valid, texels, plane,
    // The rows reach the pole (within 1.01 row spacings, as the grid's sampling allows).
    southCap: lat0 + 90 <= 1.01 * dlat,
    northCap: 90 - (lat0 + last * dlat) <= 1.01 * dlat,
    missingCells: cells - valid.reduce((a, v) => a + v, 0),
  };
}

// The interpolated validity at (lat, lon) in degrees, 0..1.
export function noDataCoverage(mask, lat, lon) {
  if (!Number.isFinite(lat) || !Number.isFinite(lon)) return 0;
  const { rows, cols, lat0, dlat, lon0, dlon, valid } = mask;
  const last = rows - 1;
  let fr = (lat - lat0) / dlat;
  if (fr < 0) {
    if (!mask.southCap && fr < -0.5) return 0;
    fr = 0;
  } else if (fr > last) {
    if (!mask.northCap && fr > last + 0.5) return 0;
    fr = last;
  }
  let rel = (lon - lon0) % 360;
  if (rel < 0) rel += 360;
  let c0, c1, t;
  if (mask.wrapLon) {
    const fc = rel / dlon, fl = Math.floor(fc);
    t = fc - fl;
    c0 = fl % cols;
    c1 = (c0 + 1) % cols;
  } else {
    const span = (cols - 1) * dlon;
    let fc;
    if (rel <= span) fc = rel / dlon;
    else if (rel <= span + 0.5 * dlon) fc = cols - 1;
    else if (rel >= 360 - 0.5 * dlon) fc = 0;
    else return 0;
    const fl = Math.min(Math.floor(fc), cols - 1);
    c0 = fl;
    c1 = Math.min(c0 + 1, cols - 1);
    t = fc - fl;
  }
  const r0 = Math.min(Math.floor(fr), rows - 1), r1 = Math.min(r0 + 1, rows - 1);
  const s = fr - r0;
  const at = (r, c) => valid[r * cols + c];
  return (1 - s) * ((1 - t) * at(r0, c0) + t * at(r0, c1)) + s * ((1 - t) * at(r1, c0) + t * at(r1, c1));
}

export function hasData(mask, lat, lon) {
  return !mask || noDataCoverage(mask, lat, lon) >= 0.5;
}

// A planar data set's point (x, y) in [0, 1]^2 as the latitude and longitude it was sampled at.
export function planeLatLon(mask, x, y) {
  const w = mask.plane;
  return [w.lat0 + y * (w.lat1 - w.lat0), w.lon0 + x * (w.lon1 - w.lon0)];
}

// The uniforms' values for a mask (the texture is the caller's: surface_material.js).
export function noDataUniforms(mask) {
  if (!mask) return { noDataOn: false };
  return {
    noDataOn: true,
    noDataGeo: [mask.lat0, mask.dlat, mask.lon0, mask.dlon],
    noDataSize: [mask.cols, mask.rows],
    noDataWrap: mask.wrapLon,
    noDataCaps: [mask.southCap ? 1 : 0, mask.northCap ? 1 : 0],
    noDataPlane: mask.plane ? [mask.plane.lon0, mask.plane.lon1, mask.plane.lat0, mask.plane.lat1] : [-180, 180, -90, 90],
  };
}

// The same rule per fragment; the texture (cols x rows, one byte a cell, linear filtering, repeated
// across longitude when the mask wraps) does the bilinear interpolation. noDataLatLon gives the
// place of a fragment: from its direction on the sphere, through the window on the plane.
export const NO_DATA_GLSL = /* glsl */ `
uniform sampler2D noDataMask;
uniform bool noDataOn;
uniform vec4 noDataGeo;    // lat0, dlat, lon0, dlon (degrees)
uniform vec2 noDataSize;   // cols, rows
uniform bool noDataWrap;
uniform vec2 noDataCaps;   // 1: the rows reach the south / north pole
uniform vec4 noDataPlane;  // a planar set's window: lon0, lon1, lat0, lat1
const vec3 NO_DATA_RGB = vec3(${NO_DATA_RGB.map((c) => c.toFixed(3)).join(', ')});
vec2 noDataLatLon(bool onSphere, vec3 unit, vec2 xy) {
  if (onSphere) return vec2(degrees(asin(clamp(unit.z, -1.0, 1.0))), degrees(atan(unit.y, unit.x)));
  return vec2(noDataPlane.z + xy.y * (noDataPlane.w - noDataPlane.z), noDataPlane.x + xy.x * (noDataPlane.y - noDataPlane.x));
}
float dataCoverage(vec2 latLon) {
  float lat = latLon.x, lon = latLon.y;
  float last = noDataSize.y - 1.0;
  float fr = (lat - noDataGeo.x) / noDataGeo.y;
  if (fr < 0.0) {
    if (noDataCaps.x < 0.5 && fr < -0.5) return 0.0;
    fr = 0.0;
  } else if (fr > last) {
    if (noDataCaps.y < 0.5 && fr > last + 0.5) return 0.0;
    fr = last;
  }
  float rel = mod(lon - noDataGeo.z, 360.0);
  float fc;
  if (noDataWrap) {
    fc = rel / noDataGeo.w;
  } else {
    float span = (noDataSize.x - 1.0) * noDataGeo.w;
    if (rel <= span) fc = rel / noDataGeo.w;
    else if (rel <= span + 0.5 * noDataGeo.w) fc = noDataSize.x - 1.0;
    else if (rel >= 360.0 - 0.5 * noDataGeo.w) fc = 0.0;
    else return 0.0;
  }
  return texture(noDataMask, vec2((fc + 0.5) / noDataSize.x, (fr + 0.5) / noDataSize.y)).r;
}
`;
