// validate_mesh: each kind of damage is named, valid meshes pass, and a vertex with a huge fan
// costs no more than its corners.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "lodglobe/icosphere.hpp"
#include "lodglobe/mesh_check.hpp"
#include "../support/small_meshes.hpp"

using namespace lodglobe;

namespace {

ScalarMesh sphere(int level) {
  return testing::icosphere_with(level, [](const Vec3& p) { return p[2]; });
}

ScalarMesh plane(int n) {
  return testing::grid_mesh(n, n, [](double x, double y) { return x + y; });
}

bool says(const std::string& problem, const std::string& what) {
  INFO("validate_mesh said: '" << problem << "', expected it to say '" << what << "'");
  return problem.find(what) != std::string::npos;
}

}  // namespace

TEST_CASE("validate_mesh passes icospheres, grids and their triangles in any order") {
  for (int level = 0; level <= 3; ++level) CHECK(validate_mesh(sphere(level)) == "");
  CHECK(validate_mesh(plane(2)) == "");
  CHECK(validate_mesh(plane(9)) == "");
  ScalarMesh m = sphere(2);
  std::reverse(m.triangles.begin(), m.triangles.end());
  for (Triangle& t : m.triangles) t = Triangle{t[1], t[2], t[0]};
  CHECK(validate_mesh(m) == "");
}

TEST_CASE("validate_mesh names bad values, indices, corners and orientation") {
  {
    ScalarMesh m = sphere(1);
    m.values[3] = std::numeric_limits<double>::quiet_NaN();
    CHECK(validate_mesh(m) == "vertex 3: value is not finite");
  }
  {
    ScalarMesh m = sphere(1);
    m.values.pop_back();
    CHECK(says(validate_mesh(m), "values: 41 for 42 vertices"));
  }
  {
    ScalarMesh m = sphere(1);
    m.triangles[5][1] = 42;
    CHECK(validate_mesh(m) == "triangle 5: vertex 42 out of range");
  }
  {
    ScalarMesh m = sphere(1);
    m.triangles[2][2] = m.triangles[2][0];
    CHECK(validate_mesh(m) == "triangle 2: repeated corner");
  }
  {
    ScalarMesh m = sphere(1);
    std::swap(m.triangles[7][1], m.triangles[7][2]);  // turned over
    CHECK(validate_mesh(m) == "triangle 7: folded or degenerate");
  }
  {
    ScalarMesh m = plane(4);
    m.positions[5] = m.positions[6];  // two grid triangles collapse
    CHECK(says(validate_mesh(m), "folded or degenerate"));
  }
}

TEST_CASE("validate_mesh names non-manifold edges and vertices, holes, gaps and unused vertices") {
  {
    ScalarMesh m = plane(4);
    m.triangles.push_back(m.triangles[0]);  // the same triangle twice
    const Triangle t = m.triangles[0];
    CHECK(says(validate_mesh(m), "edge " + std::to_string(t[0]) + "-" + std::to_string(t[1]) + ": used twice in one direction"));
  }
  {
    // Two triangles touching at one vertex only (a bow tie): vertex 0 has two fans.
    ScalarMesh m;
    m.domain = Domain::plane;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
    m.values.assign(5, 0.0);
    m.triangles = {{0, 1, 2}, {0, 3, 4}};
    CHECK(validate_mesh(m) == "vertex 0: its triangles do not form one fan");
  }
  {
    ScalarMesh m = sphere(2);
    m.triangles.erase(m.triangles.begin() + 10);
    CHECK(validate_mesh(m) == "sphere mesh has 3 boundary edges");
  }
  {
    // Two spheres in one mesh: closed, but Euler characteristic 4.
    ScalarMesh a = sphere(0), m = sphere(0);
    const uint32_t offset = uint32_t(m.vertex_count());
    m.positions.insert(m.positions.end(), a.positions.begin(), a.positions.end());
    m.values.insert(m.values.end(), a.values.begin(), a.values.end());
    for (Triangle t : a.triangles) m.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    CHECK(validate_mesh(m) == "sphere mesh has Euler characteristic 4 (expected 2)");
  }
  {
    // A 4 x 4 grid without its middle cell: an annulus.
    ScalarMesh m = plane(4);
    std::vector<Triangle> kept;
    for (const Triangle& t : m.triangles) {
      bool middle = true;
      for (uint32_t v : t) middle = middle && (v == 5 || v == 6 || v == 9 || v == 10);
      if (!middle) kept.push_back(t);
    }
    REQUIRE(kept.size() == m.triangles.size() - 2);
    m.triangles = kept;
    CHECK(validate_mesh(m) == "planar mesh has Euler characteristic 0 (expected 1: a disk)");
  }
  {
    ScalarMesh m = sphere(1);
    m.positions.push_back({0, 0, 1});
    m.values.push_back(0);
    CHECK(validate_mesh(m) == "vertex 42: not used by any triangle");
    CHECK(validate_mesh(m, true) == "");
  }
}

TEST_CASE("validate_mesh handles a vertex with a hundred thousand triangles") {
  // A disk fanned from its centre: one vertex of degree 100,000 (a quadratic search of its corners
  // would take minutes).
  constexpr uint32_t kRing = 100000;
  ScalarMesh m;
  m.domain = Domain::plane;
  m.positions.push_back({0, 0, 0});
  for (uint32_t i = 0; i < kRing; ++i) {
    const double a = 2 * M_PI * double(i) / kRing;
    m.positions.push_back({std::cos(a), std::sin(a), 0});
  }
  m.values.assign(m.positions.size(), 1.0);
  for (uint32_t i = 0; i < kRing; ++i) m.triangles.push_back({0, 1 + i, 1 + (i + 1) % kRing});
  CHECK(validate_mesh(m) == "");
  // The same with one triangle taken out: still a disk (the centre is on the boundary now).
  m.triangles.pop_back();
  CHECK(validate_mesh(m) == "");
  // And with a second gap: the centre's triangles are two fans.
  m.triangles.erase(m.triangles.begin() + kRing / 2);
  CHECK(validate_mesh(m) == "vertex 0: its triangles do not form one fan");
}
