// Decodes the stream's base mesh (Draco, codec/FORMAT.md "Base mesh") with npm draco3d's decoder.
// The arrays keep Draco's decoded vertex order: that order *is* the stream's numbering of the base
// vertices, so they go to lg_set_base untouched.
// draco_decoder.mjs is draco3d's draco_decoder_nodejs.js with an ES export appended by the client
// build (web/CMakeLists.txt): the file runs in browsers and workers as well as node.
import { loadEmscripten } from './wasm_loader.js';

let dracoPromise = null;
export function loadDraco() { return draco(); }
function draco() {
  dracoPromise ??= loadEmscripten(() => import('../vendor/draco/draco_decoder.mjs'),
    new URL('../vendor/draco/draco_decoder.wasm', import.meta.url), {
      locateFile: (file) => new URL(`../vendor/draco/${file}`, import.meta.url).href,
    });
  return dracoPromise;
}

// bytes: Uint8Array of the Draco mesh. Returns { positions: Float64Array(3m), values: Int32Array(m),
// triangles: Uint32Array(3t) }.
export async function decodeBaseMesh(bytes) {
  const d = await draco();
  const decoder = new d.Decoder();
  const mesh = new d.Mesh();
  try {
    const status = decoder.DecodeArrayToMesh(bytes, bytes.length, mesh);
    if (!status.ok()) throw new Error(`Draco: ${status.error_msg()}`);
    const points = mesh.num_points();
    const readAttribute = (attribute, components, type, ArrayType) => {
      const count = points * components;
      const ptr = d._malloc(count * ArrayType.BYTES_PER_ELEMENT);
      try {
        decoder.GetAttributeDataArrayForAllPoints(mesh, attribute, type, count * ArrayType.BYTES_PER_ELEMENT, ptr);
        return new ArrayType(d.HEAPU8.buffer, ptr, count).slice();
      } finally {
        d._free(ptr);
      }
    };
    const position = decoder.GetAttribute(mesh, decoder.GetAttributeId(mesh, d.POSITION));
    const valueId = decoder.GetAttributeIdByMetadataEntry(mesh, 'name', 'value');
    if (valueId < 0) throw new Error('Draco base mesh has no attribute named "value"');
    const value = decoder.GetAttribute(mesh, valueId);
    // Float32 is what Draco dequantizes to; the decoder on the server widens the same floats.
    const positions = Float64Array.from(readAttribute(position, 3, d.DT_FLOAT32, Float32Array));
    const values = readAttribute(value, 1, d.DT_INT32, Int32Array);
    const faceCount = mesh.num_faces();
    const ptr = d._malloc(faceCount * 12);
    let triangles;
    try {
      decoder.GetTrianglesUInt32Array(mesh, faceCount * 12, ptr);
      triangles = new Uint32Array(d.HEAPU8.buffer, ptr, faceCount * 3).slice();
    } finally {
      d._free(ptr);
    }
    return { positions, values, triangles };
  } finally {
    d.destroy(mesh);
    d.destroy(decoder);
  }
}
