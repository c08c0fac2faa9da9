#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <sys/resource.h>

#include "lodglobe/draco_io.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/ply.hpp"
#include "../support/small_meshes.hpp"
#include "../support/temp_dir.hpp"

using namespace lodglobe;
using lodglobe::testing::TempDir;

namespace {

// An icosphere with a field of both signs (an "elevation" in metres).
ScalarMesh globe(int level) {
  return testing::icosphere_with(level, [](const Vec3& p, size_t i) {
    return 4000 * std::sin(3 * p[0]) * std::cos(2 * p[1]) - 1500 * p[2] + 0.123456789 * double(i);
  });
}

// Oriented triangle with its smallest index first (a rotation, so orientation is kept).
Triangle canonical(Triangle t) {
  while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
  return t;
}

std::vector<Triangle> sorted_canonical(const std::vector<Triangle>& ts) {
  std::vector<Triangle> out;
  for (const Triangle& t : ts) out.push_back(canonical(t));
  std::sort(out.begin(), out.end());
  return out;
}

// The decoded triangles, renumbered to input vertices through decoded_order.
std::vector<Triangle> through_order(const std::vector<Triangle>& ts, const std::vector<uint32_t>& order) {
  std::vector<Triangle> out;
  for (const Triangle& t : ts) out.push_back({order.at(t[0]), order.at(t[1]), order.at(t[2])});
  return sorted_canonical(out);
}

bool is_permutation_of_all(const std::vector<uint32_t>& order, size_t n) {
  std::vector<uint32_t> s = order;
  std::sort(s.begin(), s.end());
  if (s.size() != n) return false;
  for (size_t i = 0; i < n; ++i)
    if (s[i] != i) return false;
  return true;
}

// The positions and faces of the binary little-endian PLY that draco_decoder writes (float x, y, z;
// list uchar int vertex_indices), read exactly.
struct PlainPly {
  std::vector<std::array<float, 3>> v;
  std::vector<std::array<int32_t, 3>> f;
};
PlainPly read_draco_decoder_ply(const std::vector<uint8_t>& bytes) {
  const std::string text(bytes.begin(), bytes.end());
  const size_t end = text.find("end_header\n");
  REQUIRE(end != std::string::npos);
  std::istringstream header(text.substr(0, end));
  std::string line, props;
  size_t nv = 0, nf = 0;
  while (std::getline(header, line)) {
    std::istringstream ls(line);
    std::string w, what;
    ls >> w;
    if (w == "element") {
      ls >> what;
      (what == "vertex" ? nv : nf) = std::stoul(ls.str().substr(ls.str().rfind(' ') + 1));
    } else if (w == "property") {
      props += line + ";";
    } else {
      REQUIRE((w == "ply" || w == "format" || w == "comment"));
      if (w == "format") REQUIRE(line == "format binary_little_endian 1.0");
    }
  }
  REQUIRE(props == "property float x;property float y;property float z;property list uchar int vertex_indices;");
  PlainPly out;
  const uint8_t* p = bytes.data() + end + 11;
  REQUIRE(size_t(bytes.data() + bytes.size() - p) == nv * 12 + nf * 13);
  out.v.resize(nv);
  std::memcpy(out.v.data(), p, nv * 12);
  p += nv * 12;
  for (size_t i = 0; i < nf; ++i, p += 13) {
    REQUIRE(p[0] == 3);
    std::array<int32_t, 3> f;
    std::memcpy(f.data(), p + 1, 12);
    out.f.push_back(f);
  }
  return out;
}

}  // namespace

TEST_CASE("draco: sphere round trip maps triangles through decoded_order, float values exact", "[draco]") {
  const ScalarMesh m = globe(3);
  DracoEncodeOptions o;  // 16 bits, Draco's bounding box
  std::vector<uint32_t> order;
  const std::vector<uint8_t> bytes = encode_draco(m, o, nullptr, &order);
  const DracoDecoded d = decode_draco(bytes, "globe.drc");

  REQUIRE(d.mesh.vertex_count() == m.vertex_count());
  REQUIRE(d.mesh.triangle_count() == m.triangle_count());
  REQUIRE(order.size() == d.mesh.vertex_count());
  REQUIRE(is_permutation_of_all(order, m.vertex_count()));
  CHECK(through_order(d.mesh.triangles, order) == sorted_canonical(m.triangles));
  CHECK(d.int_values.empty());
  CHECK(d.value_name == "value");
  CHECK(d.mesh.domain == Domain::sphere);
  CHECK(d.mesh.radius == m.radius);

  // The unit sphere's box is [-1, 1]^3: one step is 2 / (2^16 - 1); Draco rounds to the nearest.
  const double half_step = 2.0 / 65535 / 2 + 1e-7;
  double worst = 0;
  for (size_t i = 0; i < d.mesh.vertex_count(); ++i) {
    REQUIRE(d.mesh.values[i] == double(float(m.values[order[i]])));
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(d.mesh.positions[i][c] - m.positions[order[i]][c]));
  }
  CHECK(worst <= half_step);
  CHECK(worst > 0);  // it is quantized
}

TEST_CASE("draco: integer values are stored exactly (plane)", "[draco]") {
  const ScalarMesh m = testing::jittered_grid(12, 7);
  std::mt19937_64 rng(42);
  // Draco's integer coder takes a span of up to 2^31 - 2.
  const int32_t lo = -(1 << 30), hi = (1 << 30) - 2;
  std::vector<int32_t> ints(m.vertex_count());
  for (int32_t& v : ints) v = static_cast<int32_t>(lo + int64_t(rng() % uint64_t(int64_t{hi} - lo + 1)));
  ints[0] = lo;
  ints[1] = hi;
  DracoEncodeOptions o;
  o.value_name = "class";
  std::vector<uint32_t> order;
  const DracoDecoded d = decode_draco(encode_draco(m, o, &ints, &order), "grid.drc");
  REQUIRE(d.int_values.size() == m.vertex_count());
  REQUIRE(is_permutation_of_all(order, m.vertex_count()));
  CHECK(through_order(d.mesh.triangles, order) == sorted_canonical(m.triangles));
  for (size_t i = 0; i < d.mesh.vertex_count(); ++i) {
    REQUIRE(d.int_values[i] == ints[order[i]]);
    REQUIRE(d.mesh.values[i] == double(ints[order[i]]));
    REQUIRE(d.mesh.positions[i][2] == 0);
    REQUIRE(std::abs(d.mesh.positions[i][0] - m.positions[order[i]][0]) <= 1.0 / 65535 / 2 + 1e-7);
  }
  CHECK(d.mesh.domain == Domain::plane);
  CHECK(d.mesh.radius == 1);
  CHECK(d.value_name == "class");

  ints[1] = hi + 1;
  CHECK_THROWS_WITH(encode_draco(m, o, &ints), Catch::Contains("span"));
}

TEST_CASE("draco: positions snapped to the grid come back bit-identical", "[draco]") {
  const ScalarMesh m = globe(3);
  const std::array<float, 3> origin{-1, -1, -1};
  for (int bits : {8, 11, 16, 20, 22, 23}) {
    INFO("bits " << bits);
    const std::vector<Vec3> snapped = snap_to_draco_grid(m.positions, bits, origin, 2.0f);
    REQUIRE(snapped.size() == m.vertex_count());
    CHECK(snap_to_draco_grid(snapped, bits, origin, 2.0f) == snapped);  // a fixed point
    const double half_step = 2.0 / double((1 << bits) - 1) / 2 + 2e-7;
    for (size_t i = 0; i < snapped.size(); ++i)
      for (int c = 0; c < 3; ++c) REQUIRE(std::abs(snapped[i][c] - m.positions[i][c]) <= half_step);

    ScalarMesh s = m;
    s.positions = snapped;
    DracoEncodeOptions o;
    o.position_bits = bits;
    o.position_origin = origin;
    o.position_range = 2;
    std::vector<uint32_t> order;
    const DracoDecoded d = decode_draco(encode_draco(s, o, nullptr, &order), "snapped.drc");
    REQUIRE(is_permutation_of_all(order, s.vertex_count()));
    for (size_t i = 0; i < d.mesh.vertex_count(); ++i) REQUIRE(d.mesh.positions[i] == snapped[order[i]]);
    CHECK(through_order(d.mesh.triangles, order) == sorted_canonical(s.triangles));
  }

  // 24 bits over a range of 2 is float's own spacing near 1: some coordinates have no fixed point.
  CHECK_THROWS_WITH(snap_to_draco_grid(m.positions, 24, origin, 2.0f), Catch::Contains("finer than float"));

  SECTION("a plane on a unit-square grid") {
    ScalarMesh p = testing::jittered_grid(9, 3);
    p.positions = snap_to_draco_grid(p.positions, 12, {0, 0, 0}, 1.0f);
    DracoEncodeOptions o;
    o.position_bits = 12;
    o.position_range = 1;
    std::vector<uint32_t> order;
    const DracoDecoded d = decode_draco(encode_draco(p, o, nullptr, &order), "plane.drc");
    for (size_t i = 0; i < d.mesh.vertex_count(); ++i) REQUIRE(d.mesh.positions[i] == p.positions[order[i]]);
  }
}

TEST_CASE("draco: same input, same bytes, and every speed decodes", "[draco]") {
  const ScalarMesh m = globe(3);
  DracoEncodeOptions o;
  CHECK(encode_draco(m, o) == encode_draco(m, o));
  for (int speed : {0, 5, 10}) {
    o.speed = speed;
    std::vector<uint32_t> order;
    const std::vector<uint8_t> a = encode_draco(m, o, nullptr, &order);
    CHECK(a == encode_draco(m, o));
    const DracoDecoded d = decode_draco(a, "speed");
    CHECK(through_order(d.mesh.triangles, order) == sorted_canonical(m.triangles));
  }
}

TEST_CASE("draco: unquantized positions are exact floats, quantized values within half a step", "[draco]") {
  const ScalarMesh m = globe(2);
  DracoEncodeOptions o;
  o.position_bits = 0;
  o.value_bits = 12;
  o.units = "m";
  std::vector<uint32_t> order;
  const DracoDecoded d = decode_draco(encode_draco(m, o, nullptr, &order), "exact.drc");
  const auto [lo, hi] = std::minmax_element(m.values.begin(), m.values.end());
  const double half_step = (*hi - *lo) / 4095 / 2 * (1 + 1e-5);
  for (size_t i = 0; i < d.mesh.vertex_count(); ++i) {
    const Vec3& p = m.positions[order[i]];
    REQUIRE(d.mesh.positions[i] == Vec3{double(float(p[0])), double(float(p[1])), double(float(p[2]))});
    REQUIRE(std::abs(d.mesh.values[i] - m.values[order[i]]) <= half_step);
  }
  CHECK(d.units == "m");
  CHECK(d.mesh.domain == Domain::sphere);
}

TEST_CASE("draco: 30-bit quantization and wide integer spans stay cheap (no entropy histogram)", "[draco]") {
  // Draco's entropy coder would allocate 4 bytes per possible symbol: 4 GiB for 30 bits.
  const ScalarMesh m = globe(3);
  DracoEncodeOptions o;
  o.position_bits = 30;
  o.value_bits = 30;
  std::vector<uint32_t> order;
  const DracoDecoded d = decode_draco(encode_draco(m, o, nullptr, &order), "fine.drc");
  for (size_t i = 0; i < d.mesh.vertex_count(); ++i)
    for (int c = 0; c < 3; ++c) REQUIRE(std::abs(d.mesh.positions[i][c] - m.positions[order[i]][c]) <= 2e-7);
  std::vector<int32_t> ints(m.vertex_count());
  for (size_t i = 0; i < ints.size(); ++i) ints[i] = int32_t(i % 7) * ((1 << 30) / 4) - (1 << 30);
  const DracoDecoded di = decode_draco(encode_draco(m, {}, &ints, &order), "wide.drc");
  for (size_t i = 0; i < di.mesh.vertex_count(); ++i) REQUIRE(di.int_values[i] == ints[order[i]]);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  CHECK(usage.ru_maxrss < 1024 * 1024);  // KiB: the whole test process stayed under 1 GiB
}

TEST_CASE("draco: two vertices on one grid point make the decoded order ambiguous", "[draco]") {
  ScalarMesh m;
  m.domain = Domain::plane;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {1e-9, 0, 0}, {0.5, -1, 0}};
  m.values = {1, 2, 3, 4, 1, 5};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 1}};
  CHECK_NOTHROW(encode_draco(m, {}));
  std::vector<uint32_t> order;
  CHECK_THROWS_WITH(encode_draco(m, {}, nullptr, &order), Catch::Contains("ambiguous") && Catch::Contains("0 and 4"));
  m.values[4] = 7;  // the value tells them apart
  const DracoDecoded d = decode_draco(encode_draco(m, {}, nullptr, &order), "bowtie");
  // Vertex 1 is where two parts meet at a point: edgebreaker splits it, both map to it.
  REQUIRE(order.size() == 7);
  CHECK(std::count(order.begin(), order.end(), 1u) == 2);
  CHECK(through_order(d.mesh.triangles, order) == sorted_canonical(m.triangles));
}

TEST_CASE("draco: bad options and inconsistent meshes are refused", "[draco]") {
  const ScalarMesh m = globe(1);
  auto with = [](auto f) {
    DracoEncodeOptions o;
    f(o);
    return o;
  };
  CHECK_THROWS_AS(encode_draco(m, with([](auto& o) { o.position_bits = 31; })), InputError);
  CHECK_THROWS_AS(encode_draco(m, with([](auto& o) { o.position_bits = -1; })), InputError);
  CHECK_THROWS_AS(encode_draco(m, with([](auto& o) { o.value_bits = 31; })), InputError);
  CHECK_THROWS_AS(encode_draco(m, with([](auto& o) { o.speed = 11; })), InputError);
  CHECK_THROWS_AS(encode_draco(m, with([](auto& o) { o.position_range = -1; })), InputError);
  CHECK_THROWS_AS(encode_draco(m, with([](auto& o) { o.position_range = 2, o.position_bits = 0; })), InputError);
  CHECK_THROWS_WITH(encode_draco(m, with([](auto& o) { o.position_range = 1; })), Catch::Contains("outside the Draco grid"));
  ScalarMesh empty;
  CHECK_THROWS_AS(encode_draco(empty, {}), InputError);
  ScalarMesh bad = m;
  bad.triangles[3][1] = 999;
  CHECK_THROWS_AS(encode_draco(bad, {}), std::invalid_argument);
  bad = m;
  bad.triangles[3][1] = bad.triangles[3][0];
  CHECK_THROWS_AS(encode_draco(bad, {}), std::invalid_argument);
  bad = m;
  bad.values.pop_back();
  CHECK_THROWS_AS(encode_draco(bad, {}), std::invalid_argument);
  bad = m;
  bad.values[2] = 1e300;
  CHECK_THROWS_AS(encode_draco(bad, {}), InputError);
  const std::vector<int32_t> short_ints(3, 0);
  CHECK_THROWS_AS(encode_draco(m, {}, &short_ints), std::invalid_argument);

  CHECK_THROWS_AS(snap_to_draco_grid(m.positions, 0, {-1, -1, -1}, 2), InputError);
  CHECK_THROWS_AS(snap_to_draco_grid(m.positions, 31, {-1, -1, -1}, 2), InputError);
  CHECK_THROWS_AS(snap_to_draco_grid(m.positions, 16, {-1, -1, -1}, 0), InputError);
  CHECK_THROWS_WITH(snap_to_draco_grid(m.positions, 16, {0, 0, 0}, 1), Catch::Contains("outside the Draco grid"));
}

TEST_CASE("draco: garbage, truncated and corrupted bytes throw InputError, never crash", "[draco]") {
  const std::vector<uint8_t> good = encode_draco(globe(2), {});
  auto decode = [](const std::vector<uint8_t>& b) { return decode_draco(b, "x.drc"); };
  CHECK_THROWS_WITH(decode({}), Catch::StartsWith("x.drc: not Draco data"));
  CHECK_THROWS_AS(decode({'h', 'e', 'l', 'l', 'o', '!'}), InputError);
  CHECK_THROWS_AS(decode({'D', 'R', 'A', 'C', 'O'}), InputError);
  std::mt19937_64 rng(7);
  std::vector<uint8_t> junk = {'D', 'R', 'A', 'C', 'O', 2, 2, 1, 1};
  for (int i = 0; i < 2000; ++i) junk.push_back(static_cast<uint8_t>(rng()));
  CHECK_THROWS_AS(decode(junk), InputError);

  // Every truncation.
  for (size_t len = 0; len < good.size(); ++len) {
    INFO("length " << len << " of " << good.size());
    CHECK_THROWS_AS(decode(std::vector<uint8_t>(good.begin(), good.begin() + static_cast<ptrdiff_t>(len))), InputError);
  }
  // Random corruptions: a valid mesh or InputError, nothing else.
  int decoded = 0, refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<uint8_t> b = good;
    const int flips = 1 + int(rng() % 4);
    for (int k = 0; k < flips; ++k) b[rng() % b.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
    try {
      const DracoDecoded d = decode(b);
      for (const Triangle& t : d.mesh.triangles)
        for (uint32_t v : t) REQUIRE(v < d.mesh.vertex_count());
      ++decoded;
    } catch (const InputError&) {
      ++refused;
    }
  }
  CHECK(decoded + refused == 3000);
  CHECK(refused > 0);
}

TEST_CASE("draco: Debian's draco_decoder reads our files, draco_encoder's are refused without a scalar", "[draco]") {
  TempDir dir("draco");
  const ScalarMesh m = globe(2);
  const std::vector<uint8_t> bytes = encode_draco(m, {});
  const DracoDecoded ours = decode_draco(bytes, "ours");
  dir.write("m.drc", bytes);
  const std::string cmd = "draco_decoder -i '" + dir.file("m.drc") + "' -o '" + dir.file("m.ply") + "' > '" + dir.file("log") + "' 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  const PlainPly ply = read_draco_decoder_ply(dir.read("m.ply"));
  REQUIRE(ply.v.size() == m.vertex_count());
  REQUIRE(ply.f.size() == m.triangle_count());
  // Same decoder library, same order: corner by corner, bit for bit.
  for (size_t f = 0; f < ply.f.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::array<float, 3>& a = ply.v.at(size_t(ply.f[f][k]));
      const Vec3& b = ours.mesh.positions[ours.mesh.triangles[f][k]];
      REQUIRE(Vec3{a[0], a[1], a[2]} == b);
    }

  // draco_encoder keeps only the standard PLY properties: no scalar, and -point_cloud no faces.
  write_ply(dir.file("in.ply"), m);
  REQUIRE(std::system(("draco_encoder -i '" + dir.file("in.ply") + "' -o '" + dir.file("e.drc") + "' > '" + dir.file("log") + "' 2>&1").c_str()) == 0);
  CHECK_THROWS_WITH(decode_draco(dir.read("e.drc"), "e.drc"), Catch::Contains("no scalar"));
  REQUIRE(std::system(("draco_encoder -point_cloud -i '" + dir.file("in.ply") + "' -o '" + dir.file("p.drc") + "' > '" + dir.file("log") + "' 2>&1").c_str()) == 0);
  CHECK_THROWS_WITH(decode_draco(dir.read("p.drc"), "p.drc"), Catch::Contains("point cloud"));
}
