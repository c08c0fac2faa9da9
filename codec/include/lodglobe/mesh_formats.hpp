// One ScalarMesh, five output formats, for files and for responses: PLY, Draco, glTF 2.0 binary with
// or without Draco compression, and JSON.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lodglobe/mesh.hpp"
#include "lodglobe/validity_mask.hpp"

namespace lodglobe {

enum class MeshFormat {
  ply,               // "ply": write_ply's binary (or ascii) PLY, physical units
  drc,               // "drc": encode_draco; unit-sphere or plane positions, radius in the metadata
  glb,               // "glb": glTF 2.0 binary, KHR_draco_mesh_compression (required)
  gltf_uncompressed, // "glb-raw": the same glTF without compression, for every viewer
  json               // "json": every number round-trip exact, for scripts and tests
};

// "ply", "drc", "glb", "glb-raw", "json"; anything else throws InputError listing these.
MeshFormat parse_mesh_format(const std::string& s);
const char* to_string(MeshFormat f);
const char* content_type(MeshFormat f);    // HTTP Content-Type
const char* file_extension(MeshFormat f);  // with the dot: ".glb" (for both glb variants)

struct MeshFormatOptions {
  int position_bits = 16;      // drc and glb: Draco quantization over the mesh's box (0 = exact float32)
  int value_bits = 0;          // drc and glb: Draco quantization of the value (0 = exact float32)
  // drc and glb: Draco's encoder speed, 0 (smallest) .. 10 (fastest). 6, not Draco's usual 3: /mesh
  // encodes on request, and for a 100k-vertex level-8 mesh speed 6 took 163 ms against 286 ms for
  // glb (97 against 169 ms for drc) for 1.2 % (2.4 %) more bytes. Speeds 8-10 save another fifth of
  // the time for 3 % (8 %) more. (The .lod's base mesh has its own options, the smallest.)
  int draco_speed = 6;
  bool ascii_ply = false;      // ply: ascii instead of binary little-endian
  std::string value_name = "value";  // ply property, Draco attribute name, glTF/JSON metadata
  std::string units;           // of the value, e.g. "m": Draco metadata, glTF extras, JSON
  // Where the source grid had no data by the mask's rule (ValidityMask::valid_at_point; the values
  // there were filled in for the hierarchy), when the mask fits the mesh's domain: json lists the
  // (ascending) vertices as "no_data"; ply has the uchar vertex property no_data (1 there); glb and
  // glb-raw the UNSIGNED_BYTE SCALAR attribute _NO_DATA (raw: in a 4-byte stride, glTF's alignment
  // of attributes); drc a second GENERIC UINT8 attribute with metadata name "no_data". Not owned.
  const ValidityMask* no_data = nullptr;
};

// The whole file in memory. Throws InputError for options out of range or a value that does not fit
// the format (a float), std::invalid_argument for an inconsistent mesh.
//
// glb / glb-raw: one mesh of TRIANGLES primitives: one, except that a Draco glb of 100,000
// triangles or more is split into 2 (or, from 200,000, 4) spatially compact parts of at least
// 50,000 triangles, one primitive each, encoded at the same time on as many threads (Draco's
// encoder is single-threaded). The parts share one quantization grid, so the surface decodes
// closed; the part count follows from the mesh alone, so the bytes do not depend on the machine.
// A seam costs ~5 % more bytes at 100k vertices; the encoding took 0.7 of the time. POSITION is float32 in glTF's frame (+Y up): a
// lodglobe point (x, y, z) is written (x, z, -y), a rotation, so the sphere's pole axis is up and a
// plane lies flat facing up; sphere positions are in metres (unit vector times radius) so the globe
// has its real size. The scalar is the application-specific float attribute _VALUE; so that generic
// viewers show the field, the non-metallic material's base colour texture is a topography/bathymetry
// colour ramp (value <= 0 blues, > 0 greens to browns to white, each side scaled to its extreme; a
// 1024 x 1 PNG) sampled with TEXCOORD_0 = ((value - min) / (max - min), 0.5). Mesh extras hold
// domain, radius, value name, units and value range.
std::vector<uint8_t> encode_mesh(const ScalarMesh& mesh, MeshFormat f, const MeshFormatOptions& o = {});

}  // namespace lodglobe
