#include "mesh_encode.hpp"

#include <cstring>

#include "lodglobe/mesh_formats.hpp"

namespace lodglobe::serve {

namespace {
// The names of ?format=: codec's mesh formats ("glb-raw" is the uncompressed glTF binary; "gltf"
// is accepted as another name for it). gzip pays for the text and raw-array formats only.
struct Entry {
  const char* name;
  MeshFormat format;  // unused for "values"
  bool compressible;
};
// "values": only the values, float64 little-endian in stream order (vertex i = stream vertex i),
// for a client that already holds the geometry (the browser's compare mode): 8 bytes per vertex
// instead of a JSON mesh ten times that size.
constexpr const char* kValues = "values";
const Entry kFormats[] = {
    {"glb", MeshFormat::glb, false},
    {"drc", MeshFormat::drc, false},
    {"ply", MeshFormat::ply, true},
    {"json", MeshFormat::json, true},
    {"glb-raw", MeshFormat::gltf_uncompressed, true},
    {"gltf", MeshFormat::gltf_uncompressed, true},
    {kValues, MeshFormat::json, true},
};
}  // namespace

std::optional<MeshFormatInfo> find_mesh_format(std::string_view name) {
  for (const auto& f : kFormats)
    if (name == f.name)
      return MeshFormatInfo{f.name, name == kValues ? "application/octet-stream" : content_type(f.format), f.compressible, true};
  return std::nullopt;
}

std::string mesh_format_names() {
  std::string s;
  for (const auto& f : kFormats) s += (s.empty() ? "" : ", ") + std::string(f.name);
  return s;
}

std::string encode_mesh_for_http(const ScalarMesh& mesh, const MeshFormatInfo& format, const ValidityMask* no_data) {
  if (format.name == kValues) {
    std::string out(mesh.values.size() * sizeof(double), '\0');
    for (size_t i = 0; i < mesh.values.size(); ++i) {
      uint64_t bits;
      std::memcpy(&bits, &mesh.values[i], 8);
      for (int b = 0; b < 8; ++b) out[8 * i + size_t(b)] = char(uint8_t(bits >> (8 * b)));
    }
    return out;
  }
  // The same encoder and options as `lodglobe extract`, so the bytes are identical.
  MeshFormatOptions o;
  o.no_data = no_data;
  const std::vector<uint8_t> b = encode_mesh(mesh, parse_mesh_format(format.name == "gltf" ? "glb-raw" : format.name), o);
  return std::string(b.begin(), b.end());
}

}  // namespace lodglobe::serve
