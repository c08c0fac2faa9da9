#include "mesh_encode.hpp"

#include "lodglobe/mesh_formats.hpp"

namespace lodglobe::serve {

namespace {
// The names of ?format=: codec's mesh formats ("glb-raw" is the uncompressed glTF binary; "gltf"
// is accepted as another name for it). gzip pays for the text and raw-array formats only.
struct Entry {
  const char* name;
  MeshFormat format;
  bool compressible;
};
const Entry kFormats[] = {
    {"glb", MeshFormat::glb, false},
    {"drc", MeshFormat::drc, false},
    {"ply", MeshFormat::ply, true},
    {"json", MeshFormat::json, true},
    {"glb-raw", MeshFormat::gltf_uncompressed, true},
    {"gltf", MeshFormat::gltf_uncompressed, true},
};
}  // namespace

std::optional<MeshFormatInfo> find_mesh_format(std::string_view name) {
  for (const auto& f : kFormats)
    if (name == f.name) return MeshFormatInfo{f.name, content_type(f.format), f.compressible, true};
  return std::nullopt;
}

std::string mesh_format_names() {
  std::string s;
  for (const auto& f : kFormats) s += (s.empty() ? "" : ", ") + std::string(f.name);
  return s;
}

std::string encode_mesh_for_http(const ScalarMesh& mesh, const MeshFormatInfo& format) {
  // The same encoder and options as `lodglobe extract`, so the bytes are identical.
  const std::vector<uint8_t> b = encode_mesh(mesh, parse_mesh_format(format.name == "gltf" ? "glb-raw" : format.name));
  return std::string(b.begin(), b.end());
}

}  // namespace lodglobe::serve
