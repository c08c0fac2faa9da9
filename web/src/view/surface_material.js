// The surface shader: colour from the per-vertex value (the colour map is evaluated per fragment, so
// the coastline's break at 0 stays sharp inside a triangle instead of being blurred by vertex-colour
// interpolation), optional relief (each vertex lifted by lift × value: radially on the sphere, along
// z on the plane), and facet shading from screen-space derivatives (the stream carries no normals,
// and a lifted surface needs real ones to show its relief). Where the source grid had no data
// (no_data.js) the surface is grey instead of the colour of the values filled in there.
import * as THREE from 'three';
import { COLORMAP_GLSL, RAMP_TEXELS, colormapRamp, colormapUniforms } from './colormaps.js';
import { NO_DATA_GLSL, noDataUniforms } from './no_data.js';

const vertexShader = /* glsl */ `
in float value;
in float finalValue;
uniform float lift;
uniform float useFinal;
uniform bool sphere;
out float vValue;
out vec3 vView;
out vec3 vUnit;
out vec2 vXY;
void main() {
  float v = mix(value, finalValue, useFinal);
  vec3 p = position;
  if (sphere) p *= 1.0 + lift * v; else p.z += lift * v;
  vValue = v;
  vUnit = normalize(position);
  vXY = position.xy;
  vec4 view = modelViewMatrix * vec4(p, 1.0);
  vView = view.xyz;
  gl_Position = projectionMatrix * view;
}
`;

const fragmentShader = /* glsl */ `
precision highp float;
${COLORMAP_GLSL}
${NO_DATA_GLSL}
uniform bool sphere;
uniform bool wireframe;
in float vValue;
in vec3 vView;
in vec3 vUnit;
in vec2 vXY;
out vec4 outColour;
void main() {
  if (wireframe) { outColour = vec4(0.05, 0.05, 0.05, 0.55); return; }
  vec3 n = normalize(cross(dFdx(vView), dFdy(vView)));
  // Light from above-left of the viewer, so relief reads the same whichever way the globe turns.
  vec3 light = normalize(vec3(-0.4, 0.6, 0.7));
  float diffuse = abs(dot(n, light));
  vec3 base = noDataOn && dataCoverage(noDataLatLon(sphere, normalize(vUnit), vXY)) < 0.5 ? NO_DATA_RGB : valueColour(vValue);
  vec3 c = base * (0.45 + 0.55 * diffuse);
  outColour = vec4(c, 1.0);
}
`;

export function createSurfaceMaterial({ sphere, wireframe = false }) {
  const uniforms = {
    lift: { value: 0 },
    useFinal: { value: 0 },
    sphere: { value: sphere },
    wireframe: { value: wireframe },
  };
  const ramp = new THREE.DataTexture(colormapRamp('topography'), 2 * RAMP_TEXELS, 1, THREE.RGBAFormat, THREE.UnsignedByteType);
  ramp.magFilter = ramp.minFilter = THREE.LinearFilter;  // no mipmaps: one texel row, sampled at its own scale
  ramp.generateMipmaps = false;
  ramp.needsUpdate = true;
  uniforms.ramp = { value: ramp };
  const cm = colormapUniforms('topography', -1, 1);
  for (const [k, v] of Object.entries(cm)) uniforms[k] = { value: v };
  // No mask until a data set has one: a 1 x 1 texture keeps the sampler bound.
  uniforms.noDataMask = { value: maskTexture(new Uint8Array([255]), 1, 1, false) };
  uniforms.noDataOn = { value: false };
  uniforms.noDataGeo = { value: new THREE.Vector4(0, 1, 0, 1) };
  uniforms.noDataSize = { value: new THREE.Vector2(1, 1) };
  uniforms.noDataWrap = { value: false };
  uniforms.noDataCaps = { value: new THREE.Vector2(0, 0) };
  uniforms.noDataPlane = { value: new THREE.Vector4(-180, 180, -90, 90) };
  return new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    uniforms,
    vertexShader,
    fragmentShader,
    wireframe,
    transparent: wireframe,
    depthWrite: !wireframe,
    // The wireframe is drawn over the surface at the same depth: pull the surface back a little.
    polygonOffset: !wireframe,
    polygonOffsetFactor: 1,
    polygonOffsetUnits: 1,
    // Back faces culled: every triangle of a stream is positively oriented (counter-clockwise seen
    // from outside the sphere, or from +z on the plane: codec's mesh_check), and a back face is
    // never what the camera sees first — the globe is closed and star-shaped (relief moves points
    // radially), the plane a height field seen from above. A software rasterizer then sets up half
    // the triangles per draw.
    side: THREE.FrontSide,
  });
}

function maskTexture(texels, cols, rows, wrap) {
  const t = new THREE.DataTexture(texels, cols, rows, THREE.RedFormat, THREE.UnsignedByteType);
  t.magFilter = t.minFilter = THREE.LinearFilter;  // the bilinear validity of no_data.js
  t.generateMipmaps = false;
  t.unpackAlignment = 1;  // rows of `cols` bytes, any width
  t.wrapS = wrap ? THREE.RepeatWrapping : THREE.ClampToEdgeWrapping;
  t.wrapT = THREE.ClampToEdgeWrapping;
  t.needsUpdate = true;
  return t;
}

// The data set's no-data mask (no_data.js decodeNoDataMask), or null for none.
export function setNoData(material, mask) {
  const u = material.uniforms;
  const values = noDataUniforms(mask);
  u.noDataOn.value = values.noDataOn;
  if (!mask) return;
  u.noDataMask.value.dispose();
  u.noDataMask.value = maskTexture(mask.texels, mask.cols, mask.rows, mask.wrapLon);
  u.noDataGeo.value.set(...values.noDataGeo);
  u.noDataSize.value.set(...values.noDataSize);
  u.noDataWrap.value = values.noDataWrap;
  u.noDataCaps.value.set(...values.noDataCaps);
  u.noDataPlane.value.set(...values.noDataPlane);
}

export function setColormap(material, name, min, max) {
  const cm = colormapUniforms(name, min, max);
  for (const [k, v] of Object.entries(cm)) material.uniforms[k].value = v;
  const ramp = material.uniforms.ramp.value;
  ramp.image.data.set(colormapRamp(name));
  ramp.needsUpdate = true;
}
