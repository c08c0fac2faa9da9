// Format names and the dispatch of encode_mesh; the JSON writer.
#include "lodglobe/mesh_formats.hpp"

#include <cmath>
#include <stdexcept>
#include <span>
#include <string>

#include "gltf.hpp"
#include "json_writer.hpp"
#include "lodglobe/draco_io.hpp"
#include "lodglobe/ply.hpp"

namespace lodglobe {
namespace {

struct FormatInfo {
  MeshFormat format;
  const char* name;
  const char* content_type;
  const char* extension;
};
// PLY and Draco have no registered media type; these are the names in common use.
constexpr FormatInfo kFormats[] = {
    {MeshFormat::ply, "ply", "application/x-ply", ".ply"},
    {MeshFormat::drc, "drc", "application/x-draco", ".drc"},
    {MeshFormat::glb, "glb", "model/gltf-binary", ".glb"},
    {MeshFormat::gltf_uncompressed, "glb-raw", "model/gltf-binary", ".glb"},
    {MeshFormat::json, "json", "application/json", ".json"},
};

const FormatInfo& info(MeshFormat f) {
  for (const FormatInfo& i : kFormats)
    if (i.format == f) return i;
  throw std::invalid_argument("unknown MeshFormat");
}

// no_data: the flags of no_data_flags (empty: none).
std::vector<uint8_t> encode_json(const ScalarMesh& m, const MeshFormatOptions& o, std::span<const uint8_t> no_data) {
  const size_t n = m.positions.size();
  if (m.values.size() != n) throw std::invalid_argument("encode_mesh: values and positions differ in size");
  for (const Triangle& t : m.triangles)
    if (t[0] >= n || t[1] >= n || t[2] >= n) throw std::invalid_argument("encode_mesh: triangle index out of range");
  for (size_t i = 0; i < n; ++i) {
    // JSON has no NaN or infinity.
    if (!std::isfinite(m.values[i])) throw std::invalid_argument("encode_mesh: value " + std::to_string(i) + " is not finite");
    for (double x : m.positions[i])
      if (!std::isfinite(x)) throw std::invalid_argument("encode_mesh: position " + std::to_string(i) + " is not finite");
  }
  detail::JsonWriter w;
  w.begin_object().field("domain", to_string(m.domain)).field("radius", m.radius);
  w.field("vertex_count", uint64_t{n}).field("triangle_count", uint64_t{m.triangles.size()});
  w.field("value_name", o.value_name).field("units", o.units);
  w.key("positions").begin_array();
  for (const Vec3& p : m.positions) w.value(p[0]).value(p[1]).value(p[2]);
  w.end_array().key("triangles").begin_array();
  for (const Triangle& t : m.triangles) w.value(uint64_t{t[0]}).value(uint64_t{t[1]}).value(uint64_t{t[2]});
  w.end_array().key("values").begin_array();
  for (double v : m.values) w.value(v);
  w.end_array();
  if (!no_data.empty()) {
    w.key("no_data").begin_array();
    for (size_t i = 0; i < n; ++i)
      if (no_data[i]) w.value(uint64_t{i});
    w.end_array();
  }
  w.end_object();
  std::string& s = w.text();
  s += '\n';
  return std::vector<uint8_t>(s.begin(), s.end());
}

}  // namespace

MeshFormat parse_mesh_format(const std::string& s) {
  std::string names;
  for (const FormatInfo& i : kFormats) {
    if (s == i.name) return i.format;
    names += names.empty() ? "" : ", ";
    names += i.name;
  }
  throw InputError("unknown mesh format '" + s + "'; use one of " + names);
}

const char* to_string(MeshFormat f) { return info(f).name; }
const char* content_type(MeshFormat f) { return info(f).content_type; }
const char* file_extension(MeshFormat f) { return info(f).extension; }

std::vector<uint8_t> encode_mesh(const ScalarMesh& mesh, MeshFormat f, const MeshFormatOptions& o) {
  // Every format flags the same vertices: computed here once, handed to each writer.
  const std::vector<uint8_t> no_data = o.no_data ? no_data_flags(mesh, *o.no_data) : std::vector<uint8_t>{};
  switch (f) {
    case MeshFormat::ply: {
      PlyWriteOptions p;
      p.binary = !o.ascii_ply;
      p.property = o.value_name;
      p.no_data = no_data;
      return write_ply_bytes(mesh, p);
    }
    case MeshFormat::drc: {
      DracoEncodeOptions d;
      d.position_bits = o.position_bits;
      d.value_bits = o.value_bits;
      d.speed = o.draco_speed;
      d.value_name = o.value_name;
      d.units = o.units;
      if (!no_data.empty()) d.no_data = &no_data;
      return encode_draco(mesh, d);
    }
    case MeshFormat::glb: return detail::encode_glb(mesh, o, true, no_data);
    case MeshFormat::gltf_uncompressed: return detail::encode_glb(mesh, o, false, no_data);
    case MeshFormat::json: return encode_json(mesh, o, no_data);
  }
  throw std::invalid_argument("unknown MeshFormat");
}

}  // namespace lodglobe
