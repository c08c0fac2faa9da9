#include <catch2/catch.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "lodglobe/icosphere.hpp"
#include "lodglobe/planar.hpp"
#include "lodglobe/ply.hpp"

using namespace lodglobe;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    std::random_device rd;
    path = fs::temp_directory_path() / ("lodglobe-test-ply-" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string write(const std::string& name, const std::string& bytes) const {
    const std::string p = (path / name).string();
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
};

// Big-endian encoder for hand-made binary files.
template <class T>
void be(std::string& s, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof v);
  if (std::endian::native == std::endian::little) std::reverse(b, b + sizeof(T));
  s.append(reinterpret_cast<const char*>(b), sizeof b);
}

const std::string kTetraHeader =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    "property float value\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
// A regular tetrahedron on the unit sphere, faces CCW from outside.
const std::string kTetraVerts = "1 1 1 10\n1 -1 -1 20\n-1 1 -1 30\n-1 -1 1 40\n";
const std::string kTetraFaces = "3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n";

std::string quad_ply(const std::string& z) {
  return "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
         "property double value\nelement face 2\nproperty list uchar uint vertex_indices\nend_header\n"
         "0 0 " + z + " 1\n1 0 " + z + " 2\n1 1 " + z + " 3\n0 1 " + z + " 4\n3 0 1 2\n3 0 2 3\n";
}

}  // namespace

TEST_CASE("PLY binary round trip of a sphere keeps radius, values, faces and keep mask", "[ply]") {
  TempDir dir;
  ScalarMesh m = make_icosphere(3);
  for (size_t i = 0; i < m.vertex_count(); ++i) m.values[i] = 1000.0 * m.positions[i][2] + 0.25 * static_cast<double>(i % 7);
  m.keep.assign(m.vertex_count(), 0);
  m.keep[5] = m.keep[100] = 1;
  const std::string p = (dir.path / "s.ply").string();
  write_ply(p, m);  // binary float by default
  PlyReadOptions o;
  o.keep_property = "keep";
  const ScalarMesh r = read_ply(p, o);
  CHECK(r.domain == Domain::sphere);
  CHECK(r.radius == 6371000.0);  // exact, through the header comment
  REQUIRE(r.vertex_count() == m.vertex_count());
  CHECK(r.triangles == m.triangles);
  CHECK(r.keep == m.keep);
  for (size_t i = 0; i < m.vertex_count(); ++i) {
    REQUIRE(r.values[i] == Approx(m.values[i]).margin(1e-4));
    for (int k = 0; k < 3; ++k) REQUIRE(r.positions[i][k] == Approx(m.positions[i][k]).margin(1e-6));
  }
  // Without asking for the keep mask there is none; the property name is selectable.
  CHECK(read_ply(p).keep.empty());
  PlyWriteOptions w;
  w.property = "elevation";
  w.double_precision = true;
  write_ply(p, m, w);
  o.property = "elevation";
  const ScalarMesh d = read_ply(p, o);
  CHECK(d.values == m.values);  // double precision is exact
  CHECK_THROWS_WITH(read_ply(p), Catch::Contains("no vertex property 'value'") && Catch::Contains("available: x, y, z, elevation, keep"));
  CHECK(fs::file_size(p) > 0);
}

TEST_CASE("PLY ascii round trip of a plane is exact in double precision", "[ply]") {
  TempDir dir;
  ScalarMesh m = make_planar_random(300, 3);
  for (size_t i = 0; i < m.vertex_count(); ++i) m.values[i] = std::sin(10 * m.positions[i][0]) * 1e3 + m.positions[i][1] / 3;
  const std::string p = (dir.path / "p.ply").string();
  PlyWriteOptions w;
  w.binary = false;
  w.double_precision = true;
  write_ply(p, m, w);
  const ScalarMesh r = read_ply(p);
  CHECK(r.domain == Domain::plane);
  CHECK(r.radius == 1.0);
  CHECK(r.positions == m.positions);
  CHECK(r.values == m.values);
  CHECK(r.triangles == m.triangles);
  // Float ascii, through the convenience overload, is exact to float precision.
  write_ply(p, m, false, "v");
  PlyReadOptions o;
  o.property = "v";
  const ScalarMesh f = read_ply(p, o);
  for (size_t i = 0; i < m.vertex_count(); ++i) REQUIRE(static_cast<float>(f.values[i]) == static_cast<float>(m.values[i]));
}

TEST_CASE("PLY big-endian files with mixed types and extra elements are read", "[ply]") {
  TempDir dir;
  std::string s =
      "ply\r\nformat binary_big_endian 1.0\r\ncomment made by hand\r\nobj_info test\r\n"
      "element vertex 4\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nproperty char flag\r\n"
      "property short height\r\nproperty list uchar float normals\r\n"
      "element face 2\r\nproperty uchar kind\r\nproperty list ushort int vertex_index\r\n"
      "element edge 1\r\nproperty int a\r\nproperty int b\r\nend_header\n";
  const double xy[4][2] = {{0, 0}, {2, 0}, {2, 1}, {0, 1}};
  for (int i = 0; i < 4; ++i) {
    be(s, xy[i][0]);
    be(s, xy[i][1]);
    be(s, 5.0);  // all z equal: a plane, z dropped to 0
    be(s, static_cast<int8_t>(-i));
    be(s, static_cast<int16_t>(-1000 * i));
    be(s, uint8_t{1});
    be(s, 0.5f);
  }
  const int faces[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (const auto& f : faces) {
    be(s, uint8_t{9});
    be(s, uint16_t{3});
    for (int v : f) be(s, static_cast<int32_t>(v));
  }
  be(s, int32_t{0});
  be(s, int32_t{1});
  const std::string p = dir.write("be.ply", s);
  PlyReadOptions o;
  o.property = "height";
  o.keep_property = "flag";
  const ScalarMesh m = read_ply(p, o);
  CHECK(m.domain == Domain::plane);
  REQUIRE(m.vertex_count() == 4);
  CHECK(m.positions[2] == Vec3{2, 1, 0});
  CHECK(m.values == std::vector<double>{0, -1000, -2000, -3000});
  CHECK(m.keep == std::vector<uint8_t>{0, 1, 1, 1});
  CHECK(m.triangles == std::vector<Triangle>{{0, 1, 2}, {0, 2, 3}});

  // Truncating the same file anywhere in its body is reported, not crashed on.
  const size_t header = s.find("end_header\n") + 11;
  for (size_t cut = header + 1; cut < s.size(); cut += 7)
    CHECK_THROWS_WITH(read_ply(dir.write("cut.ply", s.substr(0, cut)), o), Catch::Contains("truncated"));
}

TEST_CASE("PLY domain detection, orientation and forced domains", "[ply]") {
  TempDir dir;
  const ScalarMesh t = read_ply(dir.write("t.ply", kTetraHeader + kTetraVerts + kTetraFaces));
  CHECK(t.domain == Domain::sphere);
  CHECK(t.radius == Approx(std::sqrt(3.0)));
  CHECK(t.positions[0][0] == Approx(1 / std::sqrt(3.0)));
  CHECK(t.values == std::vector<double>{10, 20, 30, 40});

  // Clockwise faces throughout are flipped; a mix is refused.
  const std::string cw = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  const ScalarMesh f = read_ply(dir.write("cw.ply", kTetraHeader + kTetraVerts + cw));
  CHECK(f.triangles == t.triangles);
  const std::string mixed = "3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 3 2\n";
  CHECK_THROWS_WITH(read_ply(dir.write("mixed.ply", kTetraHeader + kTetraVerts + mixed)),
                    Catch::Contains("not consistently oriented"));

  // Planes: z == 0, or any constant z.
  CHECK(read_ply(dir.write("q0.ply", quad_ply("0"))).domain == Domain::plane);
  const ScalarMesh q = read_ply(dir.write("q7.ply", quad_ply("7.5")));
  CHECK(q.domain == Domain::plane);
  CHECK(q.positions[2] == Vec3{1, 1, 0});

  // Neither: a bumpy quad. Forcing a domain projects it.
  std::string bumpy = quad_ply("0");
  bumpy.replace(bumpy.find("1 1 0 3"), 7, "1 1 9 3");
  const std::string bp = dir.write("bumpy.ply", bumpy);
  CHECK_THROWS_WITH(read_ply(bp), Catch::Contains("neither on a sphere") && Catch::Contains("--domain"));
  PlyReadOptions o;
  o.domain = Domain::plane;
  const ScalarMesh fp = read_ply(bp, o);
  CHECK(fp.positions[2] == Vec3{1, 1, 0});
  o.domain = Domain::sphere;
  std::string off = kTetraHeader + kTetraVerts + kTetraFaces;
  off.replace(off.find("1 1 1 10"), 8, "2 2 2 10");
  const ScalarMesh fs2 = read_ply(dir.write("off.ply", off), o);
  CHECK(fs2.domain == Domain::sphere);
  CHECK(std::hypot(fs2.positions[0][0], fs2.positions[0][1], fs2.positions[0][2]) == Approx(1.0));
  CHECK_THROWS_WITH(read_ply(dir.write("off2.ply", off)), Catch::Contains("neither"));
}

TEST_CASE("PLY malformed headers give InputError naming the line", "[ply]") {
  TempDir dir;
  const std::string body = kTetraVerts + kTetraFaces;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string h = kTetraHeader;
    h.replace(h.find(from), from.size(), to);
    return dir.write("h.ply", h + body);
  };
  CHECK_THROWS_WITH(read_ply(dir.write("empty.ply", "")), Catch::Contains("not a PLY file"));
  CHECK_THROWS_WITH(read_ply(dir.write("obj.ply", "v 1 2 3\n")), Catch::Contains("not a PLY file"));
  CHECK_THROWS_WITH(read_ply(with("format ascii 1.0\n", "")), Catch::Contains("no 'format'"));
  CHECK_THROWS_WITH(read_ply(with("ascii", "binary_middle_endian")), Catch::Contains("line 2") && Catch::Contains("unknown format"));
  CHECK_THROWS_WITH(read_ply(with("1.0", "2.0")), Catch::Contains("version"));
  CHECK_THROWS_WITH(read_ply(with("vertex 4", "vertex many")), Catch::Contains("line 3") && Catch::Contains("COUNT"));
  CHECK_THROWS_WITH(read_ply(with("vertex 4", "vertex -4")), Catch::Contains("COUNT"));
  CHECK_THROWS_WITH(read_ply(with("float x", "quaternion x")), Catch::Contains("unknown property type 'quaternion'"));
  CHECK_THROWS_WITH(read_ply(with("list uchar", "list float")), Catch::Contains("must be an integer type"));
  CHECK_THROWS_WITH(read_ply(with("element face", "elephant face")), Catch::Contains("unknown header keyword 'elephant'"));
  CHECK_THROWS_WITH(read_ply(with("end_header\n", "")), Catch::Contains("line 10") && Catch::Contains("is 'end_header' missing?"));
  CHECK_THROWS_WITH(read_ply(dir.write("noend.ply", kTetraHeader.substr(0, kTetraHeader.find("end_header")))),
                    Catch::Contains("'end_header' is missing"));
  CHECK_THROWS_WITH(read_ply(with("ply\nformat ascii 1.0\n", "ply\nproperty float w\nformat ascii 1.0\n")),
                    Catch::Contains("before any 'element'"));
  CHECK_THROWS_WITH(read_ply(with("property float z\n", "")), Catch::Contains("no vertex property 'z'"));
  CHECK_THROWS_WITH(read_ply(with("vertex_indices", "corners")), Catch::Contains("no list property 'vertex_indices'") && Catch::Contains("corners"));
  CHECK_THROWS_WITH(read_ply(with("element face 4", "element facet 4")), Catch::Contains("no 'face' element"));
  PlyReadOptions o;
  o.keep_property = "locked";
  CHECK_THROWS_WITH(read_ply(with("x", "x"), o), Catch::Contains("no vertex property 'locked'") && Catch::Contains("available: x, y, z, value"));
  CHECK_THROWS_WITH(read_ply(dir.path.string()), Catch::Contains("not a regular file"));
  CHECK_THROWS_WITH(read_ply((dir.path / "missing.ply").string()), Catch::Contains("no such file"));
}

TEST_CASE("PLY bad bodies: counts, indices, polygons, numbers", "[ply]") {
  TempDir dir;
  auto faces = [&](const std::string& f) { return dir.write("f.ply", kTetraHeader + kTetraVerts + f); };
  CHECK_THROWS_WITH(read_ply(faces("3 0 1 2\n3 0 3 1\n3 0 2 9\n3 1 3 2\n")),
                    Catch::Contains("face 2") && Catch::Contains("index 9 is out of range 0..3"));
  CHECK_THROWS_WITH(read_ply(faces("3 0 1 2\n3 0 3 1\n3 0 2 -1\n3 1 3 2\n")), Catch::Contains("out of range"));
  CHECK_THROWS_WITH(read_ply(faces("3 0 1 2\n4 0 3 1 2\n3 0 2 3\n3 1 3 2\n")),
                    Catch::Contains("face 1") && Catch::Contains("4 vertices") && Catch::Contains("triangulate"));
  CHECK_THROWS_WITH(read_ply(faces("3 0 1 2\n3 0 3 1\n3 0 2 2\n3 1 3 2\n")), Catch::Contains("repeats a vertex"));
  CHECK_THROWS_WITH(read_ply(faces("3 0 1 2\n3 0 3 1\n3 0 2 3.5\n3 1 3 2\n")), Catch::Contains("'3.5' is not an integer"));
  CHECK_THROWS_WITH(read_ply(faces("3 0 1 2\n3 0 3 1\n")), Catch::Contains("truncated"));
  CHECK_THROWS_WITH(read_ply(dir.write("nan.ply", kTetraHeader + "1 1 1 nan\n1 -1 -1 20\n-1 1 -1 30\n-1 -1 1 40\n" + kTetraFaces)),
                    Catch::Contains("vertex 0") && Catch::Contains("finite"));
  CHECK_THROWS_WITH(read_ply(dir.write("word.ply", kTetraHeader + "1 1 1 ten\n" + kTetraVerts.substr(9) + kTetraFaces)),
                    Catch::Contains("line 11") && Catch::Contains("'ten' is not a number"));

  // Counts that the file cannot hold are refused before any allocation.
  std::string huge = kTetraHeader;
  huge.replace(huge.find("vertex 4"), 8, "vertex 4000000000000");
  CHECK_THROWS_WITH(read_ply(dir.write("huge.ply", huge + kTetraVerts + kTetraFaces)), Catch::Contains("declares"));
  std::string bin = "ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\nproperty float y\n"
                    "property float z\nproperty float value\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  CHECK_THROWS_WITH(read_ply(dir.write("bin.ply", bin + std::string(64, '\0'))), Catch::Contains("only 64 bytes follow"));

  // Random bytes after a valid header never crash.
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    std::string junk(200, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    const std::string h = "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                          "property float z\nproperty float value\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
    CHECK_THROWS_AS(read_ply(dir.write("junk.ply", h + junk)), InputError);
  }
}

TEST_CASE("PLY writer refuses what it cannot write", "[ply]") {
  TempDir dir;
  ScalarMesh m = make_icosphere(0);
  CHECK_THROWS_WITH(write_ply((dir.path / "no/such/dir/x.ply").string(), m), Catch::Contains("cannot write"));
  CHECK_THROWS_AS(write_ply((dir.path / "x.ply").string(), m, true, "two words"), InputError);
  m.values[3] = 1e300;
  CHECK_THROWS_WITH(write_ply((dir.path / "x.ply").string(), m), Catch::Contains("double precision"));
  m.values.pop_back();
  CHECK_THROWS_AS(write_ply((dir.path / "x.ply").string(), m), std::invalid_argument);
}
