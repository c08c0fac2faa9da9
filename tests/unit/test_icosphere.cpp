#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "lodglobe/icosphere.hpp"

using namespace lodglobe;

namespace {

double det3(const Vec3& a, const Vec3& b, const Vec3& c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
}

}  // namespace

TEST_CASE("icosphere vertex and face counts follow 10*4^L+2 and 20*4^L", "[icosphere]") {
  for (int level = 0; level <= 5; ++level) {
    const ScalarMesh m = make_icosphere(level);
    const size_t f = 20 * (size_t{1} << (2 * level));
    CHECK(m.vertex_count() == icosphere_vertex_count(level));
    CHECK(m.vertex_count() == 10 * (size_t{1} << (2 * level)) + 2);
    CHECK(m.triangle_count() == f);
    CHECK(m.values.size() == m.vertex_count());
  }
  CHECK(icosphere_vertex_count(10) == 10485762);
  CHECK(icosphere_vertex_count(11) == 41943042);
}

TEST_CASE("icosphere level 8 has 655,362 vertices and 1,310,720 faces", "[icosphere]") {
  const ScalarMesh m = make_icosphere(8);
  CHECK(m.vertex_count() == 655362);
  CHECK(m.triangle_count() == 1310720);
  CHECK(m.domain == Domain::sphere);
  CHECK(m.radius == 6371000.0);
  CHECK(m.keep.empty());
}

TEST_CASE("icosphere is a closed, consistently CCW mesh of unit vectors", "[icosphere]") {
  const ScalarMesh m = make_icosphere(4);
  for (const Vec3& p : m.positions) REQUIRE(std::hypot(p[0], p[1], p[2]) == Approx(1.0).epsilon(1e-14));
  for (const Triangle& t : m.triangles) {
    REQUIRE(t[0] < m.vertex_count());
    REQUIRE(t[1] < m.vertex_count());
    REQUIRE(t[2] < m.vertex_count());
    REQUIRE(det3(m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]) > 0.0);
  }
  // Each directed edge exactly once and its reverse exactly once: closed, oriented 2-manifold.
  std::vector<uint64_t> half;
  for (const Triangle& t : m.triangles)
    for (int i = 0; i < 3; ++i) half.push_back(uint64_t{t[i]} << 32 | t[(i + 1) % 3]);
  std::sort(half.begin(), half.end());
  CHECK(std::adjacent_find(half.begin(), half.end()) == half.end());
  for (uint64_t h : half) {
    const uint64_t rev = (h & 0xffffffffu) << 32 | h >> 32;
    REQUIRE(std::binary_search(half.begin(), half.end(), rev));
  }
  // Euler characteristic 2; twelve valence-5 vertices, the rest valence 6.
  const size_t edges = half.size() / 2;
  CHECK(m.vertex_count() + m.triangle_count() - edges == 2);
  std::vector<int> valence(m.vertex_count(), 0);
  for (const Triangle& t : m.triangles)
    for (uint32_t v : t) ++valence[v];
  CHECK(std::count(valence.begin(), valence.end(), 5) == 12);
  CHECK(std::count(valence.begin(), valence.end(), 6) == static_cast<long>(m.vertex_count() - 12));
  for (int i = 0; i < 12; ++i) CHECK(valence[i] == 5);
}

TEST_CASE("icosphere vertex order is the icosahedron then midpoints in creation order", "[icosphere]") {
  const ScalarMesh m0 = make_icosphere(0);
  const ScalarMesh m2 = make_icosphere(2);
  const ScalarMesh m2b = make_icosphere(2);
  CHECK(m2.positions == m2b.positions);
  CHECK(m2.triangles == m2b.triangles);
  for (size_t i = 0; i < 12; ++i) CHECK(m2.positions[i] == m0.positions[i]);
  // Level 1 and level 2 share their first 42 vertices: levels only append.
  const ScalarMesh m1 = make_icosphere(1);
  for (size_t i = 0; i < m1.vertex_count(); ++i) REQUIRE(m2.positions[i] == m1.positions[i]);
  // Vertex 12 is the midpoint of the first face's first edge, pushed to the sphere.
  const Triangle t0 = m0.triangles[0];
  const Vec3& a = m0.positions[t0[0]];
  const Vec3& b = m0.positions[t0[1]];
  const double n = std::hypot(a[0] + b[0], a[1] + b[1], a[2] + b[2]);
  CHECK(m1.positions[12][0] == Approx((a[0] + b[0]) / n));
  CHECK(m1.positions[12][1] == Approx((a[1] + b[1]) / n));
  CHECK(m1.positions[12][2] == Approx((a[2] + b[2]) / n));
  CHECK(m1.triangles[0] == Triangle{t0[0], 12, 14});
  for (double v : m2.values) CHECK(v == 0.0);
}

TEST_CASE("icosphere rejects levels outside 0..11", "[icosphere]") {
  CHECK_THROWS_AS(make_icosphere(-1), InputError);
  CHECK_THROWS_AS(make_icosphere(12), InputError);
  CHECK_THROWS_WITH(make_icosphere(12), Catch::Contains("0..11"));
  CHECK_THROWS_AS(icosphere_vertex_count(40), InputError);
}

TEST_CASE("icosphere graph: the same vertices, and each one's neighbours as the triangles give them", "[icosphere]") {
  for (int level = 0; level <= 6; ++level) {
    const ScalarMesh mesh = make_icosphere(level);
    const IcosphereGraph g = make_icosphere_graph(level);
    REQUIRE(g.positions == mesh.positions);
    // Independently: the set of other corners of every triangle around each vertex.
    std::vector<std::vector<uint32_t>> expected(mesh.vertex_count());
    for (const Triangle& t : mesh.triangles)
      for (int i = 0; i < 3; ++i) {
        expected[t[i]].push_back(t[(i + 1) % 3]);
        expected[t[i]].push_back(t[(i + 2) % 3]);
      }
    REQUIRE(g.neighbours.size() == mesh.vertex_count());
    size_t pentagons = 0;
    for (size_t v = 0; v < expected.size(); ++v) {
      auto& e = expected[v];
      std::sort(e.begin(), e.end());
      e.erase(std::unique(e.begin(), e.end()), e.end());
      std::vector<uint32_t> got;
      for (uint32_t u : g.neighbours[v])
        if (u != UINT32_MAX) got.push_back(u);
      REQUIRE(std::is_sorted(g.neighbours[v].begin(), g.neighbours[v].end()));
      REQUIRE(got == e);
      pentagons += got.size() == 5;
    }
    CHECK(pentagons == 12);  // the icosahedron's own vertices, at every level
  }
  CHECK_THROWS_AS(make_icosphere_graph(12), InputError);
}
