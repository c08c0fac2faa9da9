// The one Draco encoder behind encode_draco (.drc) and the glb writer (KHR_draco_mesh_compression).
// Private to codec/: plain types only, so that gltf.cpp does not include Draco's headers.
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "lodglobe/draco_io.hpp"
#include "lodglobe/mesh.hpp"

namespace lodglobe::detail {

// One mesh as Draco will store it, already in the coordinates it is stored in.
struct DracoPayload {
  std::span<const std::array<float, 3>> positions;
  std::span<const Triangle> triangles;
  std::span<const float> values;                  // the value attribute, when int_values is empty
  std::span<const int32_t> int_values;            // the value attribute as INT32 when not empty
  std::span<const std::array<float, 2>> texcoords;  // optional TEX_COORD attribute (glb: the colour ramp's)
  std::span<const uint8_t> no_data;               // optional GENERIC UINT8 attribute: 1 where the source had no data
  int texcoord_bits = 12;  // its quantization: u to 1/4095 of the value range, 4 steps per texel of the glb's ramp
  bool lodglobe_metadata = true;                  // domain, radius, value name and units
  Domain domain = Domain::sphere;
  double radius = 1;
};

struct DracoEncoded {
  std::vector<uint8_t> bytes;
  // Draco's unique attribute ids (what KHR_draco_mesh_compression's "attributes" refer to); -1: none.
  int position_id = -1, value_id = -1, texcoord_id = -1, no_data_id = -1;
  uint32_t decoded_points = 0, decoded_faces = 0;
  std::array<float, 3> position_min{}, position_max{};  // of the decoded positions
  std::vector<uint32_t> decoded_order;                 // filled when asked for
};

// Validates, encodes with edgebreaker, and learns what a decoder will see: the counts, the position
// bounds (when `want_bounds`) and, when `want_order`, every decoded point's input vertex. Without
// decoding when it can be known (each vertex used, each directed edge once around each vertex, and
// positions unquantized or on the explicit grid); by decoding the result once otherwise. Throws as encode_draco documents.
DracoEncoded encode_draco_payload(const DracoPayload& payload, const DracoEncodeOptions& options, bool want_order,
                                  bool want_bounds);

}  // namespace lodglobe::detail
