#include "mesh_encode.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "lodglobe/ply.hpp"

namespace lodglobe::serve {

namespace {
const MeshFormatInfo kFormats[] = {
    {"glb", "model/gltf-binary", false, false},
    {"drc", "application/vnd.google.draco", false, false},
    {"ply", "application/x-ply", true, true},
    {"json", "application/json", true, true},
    {"gltf", "model/gltf+json", true, false},
};

// write_ply only writes files; going through one keeps the bytes identical to `lodglobe extract`.
// (Temporary: mesh_formats.hpp encodes to memory.)
std::string ply_bytes(const ScalarMesh& mesh) {
  char tmpl[] = "/tmp/lodglobe-mesh-XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0) throw std::runtime_error("cannot create a temporary file for the PLY encoder");
  ::close(fd);
  struct Remove {
    const char* p;
    ~Remove() { std::remove(p); }
  } remove{tmpl};
  write_ply(tmpl, mesh, true);
  std::ifstream in(tmpl, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string json_bytes(const ScalarMesh& mesh) {
  nlohmann::json j;
  j["domain"] = to_string(mesh.domain);
  j["radius"] = mesh.radius;
  j["vertex_count"] = mesh.vertex_count();
  j["triangle_count"] = mesh.triangle_count();
  auto& pos = j["positions"] = nlohmann::json::array();
  for (const Vec3& p : mesh.positions) pos.insert(pos.end(), {p[0], p[1], p[2]});
  j["values"] = mesh.values;
  auto& tri = j["triangles"] = nlohmann::json::array();
  for (const Triangle& t : mesh.triangles) tri.insert(tri.end(), {t[0], t[1], t[2]});
  return j.dump();
}
}  // namespace

std::optional<MeshFormatInfo> find_mesh_format(std::string_view name) {
  for (const auto& f : kFormats)
    if (f.name == name) return f;
  return std::nullopt;
}

std::string mesh_format_names() {
  std::string s;
  for (const auto& f : kFormats) s += (s.empty() ? "" : ", ") + f.name;
  return s;
}

std::string encode_mesh_for_http(const ScalarMesh& mesh, const MeshFormatInfo& format) {
  if (format.name == "ply") return ply_bytes(mesh);
  if (format.name == "json") return json_bytes(mesh);
  throw std::logic_error("format " + format.name + " is not available in this build");
}

}  // namespace lodglobe::serve
