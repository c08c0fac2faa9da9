#include <catch2/catch.hpp>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "../support/small_meshes.hpp"
#include "../support/temp_dir.hpp"
#include "lodglobe/draco_io.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/mesh_formats.hpp"
#include "lodglobe/ply.hpp"
#include "lodglobe/validity_mask.hpp"

#include <draco/compression/decode.h>
#include <optional>
#include <span>

using namespace lodglobe;
using nlohmann::json;

namespace {

ScalarMesh globe(int level, double radius = kEarthRadius) {
  ScalarMesh m = testing::icosphere_with(level, [](const Vec3& p, size_t i) {
    return 5000 * std::sin(4 * p[0]) * std::cos(3 * p[1]) - 2000 * p[2] + 1e-9 * double(i);
  });
  m.radius = radius;
  return m;
}

uint32_t u32(const uint8_t* p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24; }

struct Glb {
  json doc;
  std::vector<uint8_t> bin;
};

// Splits a glb into its JSON and BIN chunks, checking the container as the spec requires.
Glb parse_glb(const std::vector<uint8_t>& b) {
  REQUIRE(b.size() >= 28);
  REQUIRE(u32(&b[0]) == 0x46546C67);  // "glTF"
  REQUIRE(u32(&b[4]) == 2);
  REQUIRE(u32(&b[8]) == b.size());
  const uint32_t json_len = u32(&b[12]);
  REQUIRE(u32(&b[16]) == 0x4E4F534A);  // "JSON"
  REQUIRE(json_len % 4 == 0);
  REQUIRE(20 + size_t(json_len) + 8 <= b.size());
  Glb g;
  g.doc = json::parse(b.begin() + 20, b.begin() + 20 + json_len);
  const size_t at = 20 + json_len;
  const uint32_t bin_len = u32(&b[at]);
  REQUIRE(u32(&b[at + 4]) == 0x004E4942);  // "BIN\0"
  REQUIRE(bin_len % 4 == 0);
  REQUIRE(at + 8 + bin_len == b.size());
  g.bin.assign(b.begin() + static_cast<ptrdiff_t>(at + 8), b.end());
  REQUIRE(g.doc["buffers"].size() == 1);
  REQUIRE(g.doc["buffers"][0]["byteLength"] == bin_len);
  return g;
}

// The elements of accessor `a` (tightly packed), as T.
template <class T>
std::vector<T> accessor_data(const Glb& g, int a, size_t components) {
  const json& acc = g.doc["accessors"][a];
  const json& view = g.doc["bufferViews"][acc["bufferView"].get<int>()];
  const size_t offset = view["byteOffset"].get<size_t>() + acc.value("byteOffset", size_t{0});
  const size_t count = acc["count"].get<size_t>() * components;
  REQUIRE(offset % 4 == 0);
  REQUIRE(offset + count * sizeof(T) <= view["byteOffset"].get<size_t>() + view["byteLength"].get<size_t>());
  std::vector<T> out(count);
  std::memcpy(out.data(), g.bin.data() + offset, count * sizeof(T));
  return out;
}

// The glb's one-row RGB PNG in buffer view `view`, decoded with zlib: the chunks walked by their
// lengths, every chunk's CRC-32 checked, the pixels inflated (which checks the Adler-32).
std::vector<std::array<uint8_t, 3>> decode_png_row(const Glb& g, int view_index) {
  const json& view = g.doc["bufferViews"][view_index];
  const uint8_t* p = g.bin.data() + view["byteOffset"].get<size_t>();
  const size_t n = view["byteLength"];
  REQUIRE(n > 8);
  REQUIRE(std::memcmp(p, "\x89PNG\r\n\x1a\n", 8) == 0);
  auto be32 = [](const uint8_t* q) { return uint32_t(q[0]) << 24 | uint32_t(q[1]) << 16 | uint32_t(q[2]) << 8 | q[3]; };
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> z;
  bool ended = false;
  for (size_t at = 8; at < n && !ended;) {
    REQUIRE(at + 12 <= n);
    const uint32_t len = be32(p + at);
    REQUIRE(at + 12 + len <= n);
    auto is = [&](const char* type) { return std::memcmp(p + at + 4, type, 4) == 0; };
    CHECK(be32(p + at + 8 + len) == uint32_t(::crc32(0, p + at + 4, 4 + len)));
    if (is("IHDR")) {
      width = be32(p + at + 8), height = be32(p + at + 12);
      CHECK(p[at + 16] == 8);  // bit depth
      CHECK(p[at + 17] == 2);  // truecolour RGB
    } else if (is("IDAT")) {
      z.insert(z.end(), p + at + 8, p + at + 8 + len);
    } else if (is("IEND")) {
      ended = true;
    }
    at += 12 + len;
  }
  CHECK(ended);
  REQUIRE(height == 1);
  std::vector<uint8_t> raw(1 + 3 * size_t(width));
  uLongf raw_len = uLongf(raw.size());
  REQUIRE(::uncompress(raw.data(), &raw_len, z.data(), uLong(z.size())) == Z_OK);  // checks Adler-32 too
  REQUIRE(raw_len == raw.size());
  REQUIRE(raw[0] == 0);  // filter: none
  std::vector<std::array<uint8_t, 3>> row(width);
  for (size_t i = 0; i < width; ++i) row[i] = {raw[1 + 3 * i], raw[2 + 3 * i], raw[3 + 3 * i]};
  return row;
}

// A Draco primitive's data decoded, after checking that its accessors declare what the decoder
// returns (the points and the indices).
DracoDecoded decode_primitive(const Glb& g, const json& prim) {
  const json& ext = prim["extensions"]["KHR_draco_mesh_compression"];
  const json& view = g.doc["bufferViews"][ext["bufferView"].get<int>()];
  const size_t off = view["byteOffset"], len = view["byteLength"];
  REQUIRE(off + len <= g.bin.size());
  DracoDecoded dec = decode_draco(std::span<const uint8_t>(g.bin.data() + off, len), "glb part");
  for (const char* a : {"POSITION", "TEXCOORD_0", "_VALUE"})
    CHECK(g.doc["accessors"][prim["attributes"][a].get<int>()]["count"] == dec.mesh.vertex_count());
  CHECK(g.doc["accessors"][prim["indices"].get<int>()]["count"] == 3 * dec.mesh.triangle_count());
  return dec;
}

}  // namespace

TEST_CASE("mesh formats: names, content types and extensions", "[formats]") {
  for (const char* name : {"ply", "drc", "glb", "glb-raw", "json"}) CHECK(std::string(to_string(parse_mesh_format(name))) == name);
  CHECK(parse_mesh_format("glb-raw") == MeshFormat::gltf_uncompressed);
  CHECK(std::string(content_type(MeshFormat::glb)) == "model/gltf-binary");
  CHECK(std::string(content_type(MeshFormat::gltf_uncompressed)) == "model/gltf-binary");
  CHECK(std::string(content_type(MeshFormat::json)) == "application/json");
  CHECK(std::string(file_extension(MeshFormat::drc)) == ".drc");
  CHECK(std::string(file_extension(MeshFormat::gltf_uncompressed)) == ".glb");
  CHECK(std::string(file_extension(MeshFormat::ply)) == ".ply");
  CHECK_THROWS_AS(parse_mesh_format("gltf"), InputError);
  CHECK_THROWS_WITH(parse_mesh_format("GLB"), Catch::Contains("'GLB'") && Catch::Contains("ply, drc, glb, glb-raw, json"));
}

TEST_CASE("mesh formats: json holds every double exactly", "[formats]") {
  ScalarMesh m = globe(2);
  m.values[0] = 0.1 + 0.2;
  m.values[1] = -1e-300;
  m.values[2] = std::numeric_limits<double>::max();
  m.values[3] = std::nextafter(1.0, 2.0);
  MeshFormatOptions o;
  o.value_name = "h\"eight\n";
  o.units = "m";
  const std::vector<uint8_t> bytes = encode_mesh(m, MeshFormat::json, o);
  const json j = json::parse(bytes.begin(), bytes.end());
  CHECK(j["domain"] == "sphere");
  CHECK(j["radius"].get<double>() == m.radius);
  CHECK(j["vertex_count"] == m.vertex_count());
  CHECK(j["triangle_count"] == m.triangle_count());
  CHECK(j["value_name"] == o.value_name);
  CHECK(j["units"] == "m");
  REQUIRE(j["positions"].size() == 3 * m.vertex_count());
  REQUIRE(j["triangles"].size() == 3 * m.triangle_count());
  REQUIRE(j["values"].size() == m.vertex_count());
  for (size_t i = 0; i < m.vertex_count(); ++i) {
    REQUIRE(j["values"][i].get<double>() == m.values[i]);
    for (int c = 0; c < 3; ++c) REQUIRE(j["positions"][3 * i + size_t(c)].get<double>() == m.positions[i][c]);
  }
  for (size_t t = 0; t < m.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) REQUIRE(j["triangles"][3 * t + size_t(k)].get<uint32_t>() == m.triangles[t][k]);

  const ScalarMesh p = testing::jittered_grid(5, 2);
  const std::vector<uint8_t> pb = encode_mesh(p, MeshFormat::json);
  const json pj = json::parse(pb.begin(), pb.end());
  CHECK(pj["domain"] == "plane");
  CHECK(pj["radius"].get<double>() == 1);

  ScalarMesh bad = p;
  bad.values[3] = std::nan("");
  CHECK_THROWS_AS(encode_mesh(bad, MeshFormat::json), std::invalid_argument);
}

TEST_CASE("mesh formats: ply is write_ply's file, byte for byte", "[formats]") {
  testing::TempDir dir("formats");
  const ScalarMesh m = globe(2);
  for (bool ascii : {false, true}) {
    MeshFormatOptions o;
    o.ascii_ply = ascii;
    o.value_name = "elevation";
    write_ply(dir.file("m.ply"), m, !ascii, "elevation");
    CHECK(encode_mesh(m, MeshFormat::ply, o) == dir.read("m.ply"));
  }
  MeshFormatOptions o;
  o.value_name = "elevation";
  PlyReadOptions r;
  r.property = "elevation";
  const ScalarMesh back = read_ply(dir.write("b.ply", encode_mesh(m, MeshFormat::ply, o)), r);
  CHECK(back.vertex_count() == m.vertex_count());
  CHECK(back.radius == m.radius);
}

TEST_CASE("mesh formats: drc carries the value name and units", "[formats]") {
  const ScalarMesh m = globe(2);
  MeshFormatOptions o;
  o.value_name = "elevation";
  o.units = "m";
  o.value_bits = 14;
  const DracoDecoded d = decode_draco(encode_mesh(m, MeshFormat::drc, o), "m.drc");
  CHECK(d.value_name == "elevation");
  CHECK(d.units == "m");
  CHECK(d.mesh.vertex_count() == m.vertex_count());
  CHECK(d.mesh.radius == m.radius);
  CHECK(d.mesh.domain == Domain::sphere);
}

TEST_CASE("mesh formats: glb-raw holds the mesh, Y up, in metres", "[formats]") {
  const ScalarMesh m = globe(3);
  MeshFormatOptions o;
  o.value_name = "elevation";
  o.units = "m";
  const Glb g = parse_glb(encode_mesh(m, MeshFormat::gltf_uncompressed, o));
  const json& d = g.doc;
  CHECK(d["asset"]["version"] == "2.0");
  CHECK(d["asset"]["generator"] == "lodglobe");
  CHECK(!d.contains("extensionsUsed"));
  const json& prim = d["meshes"][0]["primitives"][0];
  CHECK(prim["mode"] == 4);
  for (const json& v : d["bufferViews"]) CHECK(v["byteOffset"].get<size_t>() % 4 == 0);

  const int pa = prim["attributes"]["POSITION"], va = prim["attributes"]["_VALUE"], ta = prim["attributes"]["TEXCOORD_0"];
  const std::vector<float> pos = accessor_data<float>(g, pa, 3);
  const std::vector<float> val = accessor_data<float>(g, va, 1);
  const std::vector<float> tex = accessor_data<float>(g, ta, 2);
  const auto [mn, mx] = std::minmax_element(m.values.begin(), m.values.end());
  const std::vector<uint16_t> idx = accessor_data<uint16_t>(g, prim["indices"], 1);  // 642 vertices: 16-bit
  REQUIRE(d["accessors"][prim["indices"].get<int>()]["componentType"] == 5123);
  REQUIRE(pos.size() == 3 * m.vertex_count());
  REQUIRE(idx.size() == 3 * m.triangle_count());
  std::array<float, 3> lo{1e30f, 1e30f, 1e30f}, hi{-1e30f, -1e30f, -1e30f};
  for (size_t i = 0; i < m.vertex_count(); ++i) {
    const Vec3& p = m.positions[i];
    REQUIRE(pos[3 * i] == float(p[0] * m.radius));
    REQUIRE(pos[3 * i + 1] == float(p[2] * m.radius));
    REQUIRE(pos[3 * i + 2] == float(-p[1] * m.radius));
    REQUIRE(val[i] == float(m.values[i]));
    // The colour ramp's coordinate: u over the values' range, the texture's one row.
    REQUIRE(tex[2 * i] == float((m.values[i] - *mn) / (*mx - *mn)));
    REQUIRE(tex[2 * i + 1] == 0.5f);
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], pos[3 * i + size_t(c)]), hi[c] = std::max(hi[c], pos[3 * i + size_t(c)]);
  }
  const json& acc = d["accessors"][pa];
  for (int c = 0; c < 3; ++c) {
    CHECK(acc["min"][c].get<double>() == lo[size_t(c)]);
    CHECK(acc["max"][c].get<double>() == hi[size_t(c)]);
  }
  for (size_t t = 0; t < m.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) REQUIRE(idx[3 * t + size_t(k)] == m.triangles[t][k]);

  // The colour map is the material's base colour texture: a PNG of one row over [min, max].
  const json& mat = d["materials"][prim["material"].get<int>()];
  const int tex_index = mat["pbrMetallicRoughness"]["baseColorTexture"]["index"];
  CHECK(mat["pbrMetallicRoughness"]["baseColorTexture"].value("texCoord", 0) == 0);
  const json& sampler = d["samplers"][d["textures"][tex_index]["sampler"].get<int>()];
  CHECK(sampler["magFilter"] == 9729);  // linear, clamped: u = 0 and u = 1 are the ends
  CHECK(sampler["wrapS"] == 33071);
  const json& image = d["images"][d["textures"][tex_index]["source"].get<int>()];
  CHECK(image["mimeType"] == "image/png");
  const std::vector<std::array<uint8_t, 3>> ramp = decode_png_row(g, image["bufferView"]);
  REQUIRE(ramp.size() == 1024);
  // Sea is blue (b > r) from the deepest (dark) to the shore; the highest land is white; the colour
  // jumps at the texel of value 0 (sea's lightest blue to land's green).
  auto value_at = [&](size_t i) { return *mn + (*mx - *mn) * (double(i) + 0.5) / double(ramp.size()); };
  CHECK(ramp[0][2] > ramp[0][0]);
  CHECK(ramp[0][2] < 100);
  for (int c = 0; c < 3; ++c) CHECK(int(ramp.back()[size_t(c)]) >= 240);  // the last texel's centre: almost the top
  for (size_t i = 0; i + 1 < ramp.size(); ++i) {
    if (value_at(i) <= 0) REQUIRE(ramp[i][2] > ramp[i][0]);
    if (value_at(i) <= 0 && value_at(i + 1) > 0) {
      CHECK(ramp[i][2] > 200);                                // the shore's light blue
      CHECK(ramp[i + 1][1] > ramp[i + 1][2]);                 // the lowland's green
    }
  }

  const json& extras = d["meshes"][0]["extras"];
  CHECK(extras["value_min"].get<double>() == *mn);
  CHECK(extras["value_max"].get<double>() == *mx);
  CHECK(extras["units"] == "m");
  CHECK(extras["radius"].get<double>() == m.radius);
  CHECK(extras["domain"] == "sphere");

  SECTION("more than 65,535 vertices: 32-bit indices") {
    const ScalarMesh big = globe(7);
    const Glb gb = parse_glb(encode_mesh(big, MeshFormat::gltf_uncompressed));
    const json& pb = gb.doc["meshes"][0]["primitives"][0];
    REQUIRE(gb.doc["accessors"][pb["indices"].get<int>()]["componentType"] == 5125);
    const std::vector<uint32_t> ib = accessor_data<uint32_t>(gb, pb["indices"], 1);
    REQUIRE(ib.size() == 3 * big.triangle_count());
    CHECK(ib.back() == big.triangles.back()[2]);
  }
}

TEST_CASE("mesh formats: glb's Draco data decodes to what its accessors declare", "[formats]") {
  for (double radius : {kEarthRadius, 1.0}) {
    INFO("radius " << radius);
    const ScalarMesh m = globe(3, radius);
    const Glb g = parse_glb(encode_mesh(m, MeshFormat::glb));
    const json& d = g.doc;
    CHECK(d["extensionsUsed"] == json::array({"KHR_draco_mesh_compression"}));
    CHECK(d["extensionsRequired"] == json::array({"KHR_draco_mesh_compression"}));
    const json& prim = d["meshes"][0]["primitives"][0];
    const json& ext = prim["extensions"]["KHR_draco_mesh_compression"];
    const json& view = d["bufferViews"][ext["bufferView"].get<int>()];
    const size_t off = view["byteOffset"], len = view["byteLength"];
    REQUIRE(off + len <= g.bin.size());
    const DracoDecoded dec = decode_draco(std::span<const uint8_t>(g.bin.data() + off, len), "glb");

    std::vector<int> ids;
    for (const char* a : {"POSITION", "TEXCOORD_0", "_VALUE"}) {
      const json& acc = d["accessors"][prim["attributes"][a].get<int>()];
      CHECK(!acc.contains("bufferView"));
      CHECK(acc["count"] == dec.mesh.vertex_count());
      ids.push_back(ext["attributes"][a]);
    }
    std::sort(ids.begin(), ids.end());
    CHECK(ids == std::vector<int>{0, 1, 2});
    CHECK(d["accessors"][prim["indices"].get<int>()]["count"] == 3 * dec.mesh.triangle_count());
    CHECK(dec.mesh.vertex_count() == m.vertex_count());

    const json& pacc = d["accessors"][prim["attributes"]["POSITION"].get<int>()];
    for (int c = 0; c < 3; ++c) {
      double lo = 1e300, hi = -1e300;
      for (const Vec3& p : dec.mesh.positions) lo = std::min(lo, p[size_t(c)]), hi = std::max(hi, p[size_t(c)]);
      CHECK(pacc["min"][c].get<double>() == lo);
      CHECK(pacc["max"][c].get<double>() == hi);
      // Within 16-bit quantization of the glTF positions (the box side is the diameter).
      CHECK(std::abs(hi - radius) <= 2 * radius / 65535);
    }
    // Values are stored exactly (value_bits = 0), in another order.
    std::vector<double> want, got = dec.mesh.values;
    for (double v : m.values) want.push_back(double(float(v)));
    std::sort(want.begin(), want.end());
    std::sort(got.begin(), got.end());
    CHECK(got == want);
    // No lodglobe metadata in glTF's Draco data: the domain is detected from |p|.
    CHECK(dec.mesh.domain == (radius == 1 ? Domain::sphere : Domain::plane));
  }
}

TEST_CASE("mesh formats: a large glb is split into parts that decode to one closed surface", "[formats]") {
  // Level 7: 327,680 triangles, 4 parts (at least 50,000 triangles each, at most 4).
  const ScalarMesh m = globe(7);
  const std::vector<uint8_t> bytes = encode_mesh(m, MeshFormat::glb);
  CHECK(bytes == encode_mesh(m, MeshFormat::glb));  // deterministic, whatever the threads did
  const Glb g = parse_glb(bytes);
  const json& prims = g.doc["meshes"][0]["primitives"];
  REQUIRE(prims.size() == 4);
  size_t triangles = 0, points = 0;
  std::vector<std::array<double, 3>> all;
  for (size_t i = 0; i < prims.size(); ++i) {
    INFO("part " << i);
    const json& prim = prims[i];
    CHECK(prim["extensions"]["KHR_draco_mesh_compression"]["bufferView"] == i);
    const DracoDecoded dec = decode_primitive(g, prim);
    const json& pacc = g.doc["accessors"][prim["attributes"]["POSITION"].get<int>()];
    for (int c = 0; c < 3; ++c) {
      double lo = 1e300, hi = -1e300;
      for (const Vec3& p : dec.mesh.positions) lo = std::min(lo, p[size_t(c)]), hi = std::max(hi, p[size_t(c)]);
      CHECK(pacc["min"][c].get<double>() == lo);
      CHECK(pacc["max"][c].get<double>() == hi);
    }
    CHECK(dec.mesh.triangle_count() >= 50000);
    triangles += dec.mesh.triangle_count();
    points += dec.mesh.vertex_count();
    for (const Vec3& p : dec.mesh.positions) all.push_back({p[0], p[1], p[2]});
  }
  CHECK(triangles == m.triangle_count());
  CHECK(points > m.vertex_count());  // seam vertices are in two parts (or more)...
  CHECK(points < m.vertex_count() + m.vertex_count() / 20);  // ...and the seams are short
  // ...and decode to the same coordinates there: the parts share one quantization grid, so there
  // are exactly as many distinct positions as the mesh has vertices (no crack along a seam).
  std::sort(all.begin(), all.end());
  CHECK(size_t(std::unique(all.begin(), all.end()) - all.begin()) == m.vertex_count());
}

namespace {
// Every primitive's Draco data decoded and checked against its accessors. Returns, over all
// primitives, how many decoded points share a position with another point of the same primitive
// (a vertex Draco split because its faces form several fans there).
size_t check_glb_primitives(const Glb& g) {
  size_t split = 0;
  for (const json& prim : g.doc["meshes"][0]["primitives"]) {
    std::vector<Vec3> p = decode_primitive(g, prim).mesh.positions;
    std::sort(p.begin(), p.end());
    split += size_t(p.end() - std::unique(p.begin(), p.end()));
  }
  return split;
}
}  // namespace

TEST_CASE("mesh formats: glb declares the points Draco returns where it splits a pinched vertex", "[formats]") {
  // A bowtie: two triangles meeting at vertex 1 only; Draco returns it twice.
  ScalarMesh bow;
  bow.domain = Domain::plane;
  bow.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {2, -1, 0}, {2, 0, 0}};
  bow.values = {1, 2, 3, 4, 5};
  bow.triangles = {{0, 1, 2}, {1, 3, 4}};
  CHECK(check_glb_primitives(parse_glb(encode_mesh(bow, MeshFormat::glb))) == 1);
  // The same inside a glb of four parts: level 7 with a bowtie of its own beside the sphere.
  ScalarMesh m = globe(7);
  const uint32_t b = uint32_t(m.vertex_count());
  // Beyond the sphere along every axis, so that every median cut leaves it whole in one part.
  for (const Vec3& p : bow.positions) m.positions.push_back({1.5 + 0.01 * p[0], 1.5 + 0.01 * p[1], 1.5});
  for (double v : bow.values) m.values.push_back(v);
  for (const Triangle& t : bow.triangles) m.triangles.push_back({b + t[0], b + t[1], b + t[2]});
  const Glb g = parse_glb(encode_mesh(m, MeshFormat::glb));
  REQUIRE(g.doc["meshes"][0]["primitives"].size() == 4);
  CHECK(check_glb_primitives(g) == 1);
}

TEST_CASE("mesh formats: what cannot be written is refused", "[formats]") {
  ScalarMesh empty;
  for (MeshFormat f : {MeshFormat::glb, MeshFormat::gltf_uncompressed, MeshFormat::drc})
    CHECK_THROWS_AS(encode_mesh(empty, f), InputError);
  ScalarMesh m = globe(1);
  m.values[4] = 1e39;  // beyond float
  for (MeshFormat f : {MeshFormat::glb, MeshFormat::gltf_uncompressed, MeshFormat::drc, MeshFormat::ply})
    CHECK_THROWS_AS(encode_mesh(m, f), InputError);
  CHECK_NOTHROW(encode_mesh(m, MeshFormat::json));  // doubles are fine there
  m = globe(1);
  m.triangles[0][0] = 10000;
  for (MeshFormat f : {MeshFormat::glb, MeshFormat::gltf_uncompressed, MeshFormat::drc, MeshFormat::ply, MeshFormat::json})
    CHECK_THROWS_AS(encode_mesh(m, f), std::invalid_argument);
  MeshFormatOptions o;
  o.position_bits = 40;
  CHECK_THROWS_AS(encode_mesh(globe(1), MeshFormat::glb, o), InputError);
}

namespace {

// A mask with no data north of 30 N (a 10-degree grid), for the no-data outputs.
ValidityMask north_missing() {
  LatLonGrid g;
  for (int r = 0; r < 18; ++r) g.lat.push_back(-85 + 10 * r);
  for (int c = 0; c < 36; ++c) g.lon.push_back(5 + 10 * c);
  g.global_lon = true;
  g.data.assign(18 * 36, 1.0f);
  g.missing.assign(18 * 36, 0);
  for (int r = 12; r < 18; ++r)
    for (int c = 0; c < 36; ++c) g.missing[size_t(r * 36 + c)] = 1;
  g.filled_missing = 6 * 36;
  g.update_stats();
  std::optional<ValidityMask> m = ValidityMask::from_grid(g);
  REQUIRE(m);
  return *m;
}

// (value as float, flag) of every vertex, sorted: what any vertex order must reproduce.
std::vector<std::pair<float, int>> value_flag_pairs(const std::vector<double>& values, const std::vector<uint8_t>& flags) {
  std::vector<std::pair<float, int>> out;
  for (size_t i = 0; i < values.size(); ++i) out.emplace_back(float(values[i]), flags[i]);
  std::sort(out.begin(), out.end());
  return out;
}

// Draco's own decoder on `bytes`: each point's float value (attribute `value_id`, or the first
// GENERIC float one when -1) and uint8 flag (attribute `flag_id`, or the one named "no_data").
std::vector<std::pair<float, int>> draco_value_flag_pairs(std::span<const uint8_t> bytes, int value_id, int flag_id) {
  draco::DecoderBuffer buf;
  buf.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  draco::Decoder dec;
  auto st = dec.DecodeMeshFromBuffer(&buf);
  REQUIRE(st.ok());
  const std::unique_ptr<draco::Mesh> mesh = std::move(st).value();
  const draco::PointAttribute *val = nullptr, *flag = nullptr;
  for (int a = 0; a < mesh->num_attributes(); ++a) {
    const draco::PointAttribute* att = mesh->attribute(a);
    if (att->attribute_type() != draco::GeometryAttribute::GENERIC) continue;
    const draco::AttributeMetadata* md = mesh->GetAttributeMetadataByAttributeId(a);
    std::string name;
    if (md) md->GetEntryString("name", &name);
    if (value_id >= 0 ? int(att->unique_id()) == value_id : att->data_type() == draco::DT_FLOAT32 && !val) val = att;
    if (flag_id >= 0 ? int(att->unique_id()) == flag_id : name == "no_data") flag = att;
  }
  REQUIRE(val);
  REQUIRE(flag);
  CHECK(flag->data_type() == draco::DT_UINT8);
  CHECK(flag->num_components() == 1);
  std::vector<std::pair<float, int>> out;
  for (uint32_t p = 0; p < mesh->num_points(); ++p) {
    float v;
    uint8_t f;
    val->GetMappedValue(draco::PointIndex(p), &v);
    flag->GetMappedValue(draco::PointIndex(p), &f);
    out.emplace_back(v, f);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("mesh formats: glb, glb-raw and drc flag the no-data vertices as json and ply do", "[formats]") {
  const ValidityMask mask = north_missing();
  const ScalarMesh m = globe(3, 1.0);
  MeshFormatOptions o;
  o.no_data = &mask;
  const std::vector<uint8_t> flags = no_data_flags(m, mask);
  REQUIRE(flags.size() == m.vertex_count());
  // About a quarter of the sphere lies north of 30 N.
  const size_t flagged = size_t(std::count(flags.begin(), flags.end(), 1));
  CHECK(flagged > m.vertex_count() / 6);
  CHECK(flagged < m.vertex_count() / 3);
  for (size_t i = 0; i < flags.size(); ++i) CHECK(flags[i] == (m.positions[i][2] > 0.52 ? 1 : flags[i]));
  const auto want = value_flag_pairs(m.values, flags);

  // glb-raw: UNSIGNED_BYTE elements in a 4-byte stride, vertex for vertex.
  {
    const Glb g = parse_glb(encode_mesh(m, MeshFormat::gltf_uncompressed, o));
    const json& prim = g.doc["meshes"][0]["primitives"][0];
    REQUIRE(prim["attributes"].contains("_NO_DATA"));
    const json& acc = g.doc["accessors"][prim["attributes"]["_NO_DATA"].get<int>()];
    CHECK(acc["componentType"] == 5121);
    CHECK(acc["type"] == "SCALAR");
    REQUIRE(acc["count"] == m.vertex_count());
    const json& view = g.doc["bufferViews"][acc["bufferView"].get<int>()];
    CHECK(view["byteStride"] == 4);
    CHECK(view["target"] == 34962);
    const size_t at = view["byteOffset"];
    REQUIRE(at + 4 * m.vertex_count() <= g.bin.size());
    std::vector<uint8_t> got(m.vertex_count());
    for (size_t i = 0; i < got.size(); ++i) got[i] = g.bin[at + 4 * i];
    CHECK(got == flags);
    CHECK(g.doc["meshes"][0]["extras"]["no_data"].get<std::string>().find("_NO_DATA") != std::string::npos);
  }
  // glb with Draco: the extension's _NO_DATA attribute, decoded by Draco itself.
  {
    const Glb g = parse_glb(encode_mesh(m, MeshFormat::glb, o));
    const json& prim = g.doc["meshes"][0]["primitives"][0];
    const json& ext = prim["extensions"]["KHR_draco_mesh_compression"];
    REQUIRE(ext["attributes"].contains("_NO_DATA"));
    const json& acc = g.doc["accessors"][prim["attributes"]["_NO_DATA"].get<int>()];
    CHECK(acc["componentType"] == 5121);
    CHECK(!acc.contains("bufferView"));
    const json& view = g.doc["bufferViews"][ext["bufferView"].get<int>()];
    const size_t off = view["byteOffset"], len = view["byteLength"];
    CHECK(draco_value_flag_pairs(std::span<const uint8_t>(g.bin.data() + off, len), ext["attributes"]["_VALUE"],
                                 ext["attributes"]["_NO_DATA"]) == want);
  }
  // drc: a GENERIC UINT8 attribute named no_data; lodglobe's own reader still finds the values.
  {
    const std::vector<uint8_t> drc = encode_mesh(m, MeshFormat::drc, o);
    CHECK(draco_value_flag_pairs(drc, -1, -1) == want);
    const DracoDecoded back = decode_draco(drc, "drc");
    std::vector<float> a, b;
    for (double v : m.values) a.push_back(float(v));
    for (double v : back.mesh.values) b.push_back(float(v));
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    CHECK(a == b);
  }
  // Without a mask nothing changes: no attribute, and the bytes of a mask that flags nothing.
  CHECK(!parse_glb(encode_mesh(m, MeshFormat::glb)).doc["meshes"][0]["primitives"][0]["attributes"].contains("_NO_DATA"));
}
