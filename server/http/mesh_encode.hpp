// The one seam between /mesh and the mesh writers (codec's mesh_formats.hpp): format names,
// Content-Types and encoding, with the same options as `lodglobe extract` so the bytes are equal.
#pragma once
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lodglobe/mesh.hpp"
#include "lodglobe/validity_mask.hpp"

namespace lodglobe::serve {

struct MeshFormatInfo {
  std::string name;          // as in ?format=
  std::string content_type;
  bool compressible = false;  // worth gzip (text, or raw little-endian arrays); drc/glb are not
  bool available = true;      // false: known but not built in (→ 501)
};

// nullopt for an unknown name (→ 400 listing mesh_format_names()).
std::optional<MeshFormatInfo> find_mesh_format(std::string_view name);
std::string mesh_format_names();  // "glb, drc, ply, json, gltf"
// `no_data`: the data set's mask, whose vertices every format flags (MeshFormatOptions::no_data), or null.
std::string encode_mesh_for_http(const ScalarMesh& mesh, const MeshFormatInfo& format, const ValidityMask* no_data = nullptr);

}  // namespace lodglobe::serve
