// Draco (.drc) meshes: a ScalarMesh with its scalar as a one-component GENERIC attribute, encoded
// with edgebreaker, and decoded back with every count and index checked. Draco's headers stay in
// draco_io.cpp: including this header costs nothing.
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

struct DracoEncodeOptions {
  int position_bits = 16;            // 1..30; 0 = positions stored unquantized (float32)
  // Explicit quantization grid (Draco's SetAttributeExplicitQuantization) when position_range > 0:
  // grid origin and cube side; otherwise Draco's own bounding box of the mesh.
  std::array<float, 3> position_origin{0, 0, 0};
  float position_range = 0;
  int value_bits = 0;                // float value attribute: quantization bits 1..30 (0 = exact float32)
  int speed = 3;                     // Draco encoder speed 0..10 (encode and decode)
  std::string value_name = "value";  // stored as attribute metadata "name"
  std::string units;                 // stored as attribute metadata "units" when not empty
  // Optional, one per vertex: a second GENERIC attribute, UINT8 with 1 component and attribute
  // metadata name "no_data", 1 where the source grid had no data (mesh_formats.hpp). Not owned.
  const std::vector<uint8_t>* no_data = nullptr;
};

// Encodes positions (as stored: unit vectors on a sphere, (x, y, 0) on a plane), triangles and values
// (a GENERIC float32 attribute with 1 component, or, when int_values is given, a GENERIC INT32
// attribute holding exactly those integers and mesh.values is not used) with edgebreaker. The domain
// and radius go into the geometry metadata ("lodglobe_domain", "lodglobe_radius") so that
// decode_draco restores them; mesh.keep is not stored.
// `decoded_order` (optional) receives, for each vertex in the order a Draco decoder returns them, the
// index of the input vertex (edgebreaker re-orders vertices; it is found by decoding the result and
// matching quantized positions and values). Deterministic: same input, same bytes. Beyond 22 bits of
// quantization or integer span, integers are stored without entropy coding (bigger files): Draco's
// entropy coder needs 4 bytes of memory per possible symbol, 4 GiB at 30 bits.
// Throws InputError for options out of range, a position outside the explicit grid, a mesh without
// triangles, integer values spanning more than 2^31 - 2 (Draco's integer coder fails beyond), or (with decoded_order) two vertices that quantize to the same position and value, so
// that the order cannot be told; std::invalid_argument for an inconsistent mesh (sizes, indices,
// a triangle repeating a vertex, non-finite numbers).
std::vector<uint8_t> encode_draco(const ScalarMesh& mesh, const DracoEncodeOptions& options,
                                  const std::vector<int32_t>* int_values = nullptr,
                                  std::vector<uint32_t>* decoded_order = nullptr);

struct DracoDecoded {
  ScalarMesh mesh;                  // positions (float -> double, exactly as Draco returns them), triangles, values
  std::vector<int32_t> int_values;  // filled when the value attribute is INT32
  std::string value_name;           // attribute metadata "name"; empty when absent
  std::string units;                // attribute metadata "units"; empty when absent
};

// Decodes a Draco mesh. The value attribute is the first GENERIC attribute with one component (any
// numeric type). Domain: the "lodglobe_domain" metadata when present, else sphere when every |p| is
// within 0.01 of 1 (0.01 covers Draco's quantization of a unit sphere down to 8 bits), else plane;
// callers may override. Positions are never moved, except that a plane whose z are all equal gets
// z = 0. Radius: "lodglobe_radius" for a sphere, else 1.
// Throws InputError("<what>: ...") on anything malformed: not Draco, a point cloud, truncated or
// corrupt data, no position or value attribute, out-of-range or repeated indices, non-finite numbers.
DracoDecoded decode_draco(std::span<const uint8_t> bytes, const std::string& what);

// The exact coordinates a Draco decoder returns for positions quantized on the explicit grid
// (origin, range, bits), computed with Draco's own float arithmetic: quantize
// q = floor((float(x) - origin) * ((2^bits - 1) / range) + 0.5), dequantize q * (range / (2^bits - 1))
// + origin. When the grid is nearly as fine as float, a dequantized value may quantize to another
// q; then the nearest of q +- 2 whose value is a fixed point is taken. Snapping positions before the
// hierarchy is built makes them come back bit-identical from encode_draco (same grid) and decode_draco.
// Throws InputError for bits outside 1..30, a non-positive or non-finite range, a coordinate outside
// [origin, origin + range], or a grid finer than float can hold (no fixed point near).
std::vector<Vec3> snap_to_draco_grid(std::span<const Vec3> positions, int bits,
                                     const std::array<float, 3>& origin, float range);

}  // namespace lodglobe
