#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include "lodglobe/grid.hpp"
#include "lodglobe/planar.hpp"

using namespace lodglobe;

namespace {

double signed_area(const ScalarMesh& m, const Triangle& t) {
  const Vec3& a = m.positions[t[0]];
  const Vec3& b = m.positions[t[1]];
  const Vec3& c = m.positions[t[2]];
  return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

// Strictly inside the circumcircle of (a, b, c), which is counter-clockwise.
bool in_circle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const double ax = a[0] - d[0], ay = a[1] - d[1], bx = b[0] - d[0], by = b[1] - d[1], cx = c[0] - d[0], cy = c[1] - d[1];
  const double det = (ax * ax + ay * ay) * (bx * cy - cx * by) - (bx * bx + by * by) * (ax * cy - cx * ay) +
                     (cx * cx + cy * cy) * (ax * by - bx * ay);
  return det > 1e-12;
}

}  // namespace

TEST_CASE("planar random mesh covers the unit square with CCW Delaunay triangles", "[planar]") {
  const size_t n = 2000;
  const ScalarMesh m = make_planar_random(n, 42);
  REQUIRE(m.vertex_count() == n);
  CHECK(m.domain == Domain::plane);
  CHECK(m.radius == 1.0);
  CHECK(m.values == std::vector<double>(n, 0.0));
  CHECK(m.positions[0] == Vec3{0, 0, 0});
  CHECK(m.positions[1] == Vec3{1, 0, 0});
  CHECK(m.positions[2] == Vec3{1, 1, 0});
  CHECK(m.positions[3] == Vec3{0, 1, 0});
  for (const Vec3& p : m.positions) {
    REQUIRE(p[0] >= 0.0);
    REQUIRE(p[0] <= 1.0);
    REQUIRE(p[1] >= 0.0);
    REQUIRE(p[1] <= 1.0);
    REQUIRE(p[2] == 0.0);
  }
  // Every vertex used, all triangles CCW, total area 1: the triangulation tiles the square.
  std::vector<int> used(n, 0);
  double area = 0;
  for (const Triangle& t : m.triangles) {
    for (uint32_t v : t) {
      REQUIRE(v < n);
      used[v] = 1;
    }
    const double a = signed_area(m, t);
    REQUIRE(a > 0.0);
    area += a;
  }
  CHECK(area == Approx(1.0).epsilon(1e-12));
  CHECK(std::count(used.begin(), used.end(), 1) == static_cast<long>(n));
  // Euler for a disk: F = 2n - h - 2 with h hull vertices (only the 4 corners, barring points exactly on an edge).
  CHECK(m.triangle_count() == 2 * n - 4 - 2);
  // Delaunay: no vertex strictly inside a triangle's circumcircle (spot check a sample of triangles).
  for (size_t f = 0; f < m.triangle_count(); f += 97) {
    const Triangle& t = m.triangles[f];
    for (size_t v = 0; v < n; ++v) {
      if (v == t[0] || v == t[1] || v == t[2]) continue;
      REQUIRE_FALSE(in_circle(m.positions[t[0]], m.positions[t[1]], m.positions[t[2]], m.positions[v]));
    }
  }
}

TEST_CASE("planar random mesh is a pure function of (n, seed)", "[planar]") {
  const ScalarMesh a = make_planar_random(500, 7);
  const ScalarMesh b = make_planar_random(500, 7);
  const ScalarMesh c = make_planar_random(500, 8);
  CHECK(a.positions == b.positions);
  CHECK(a.triangles == b.triangles);
  CHECK(a.positions != c.positions);
  // The same seed gives the same first points whatever n is: points are drawn in order.
  const ScalarMesh d = make_planar_random(1000, 7);
  for (size_t i = 0; i < 500; ++i) REQUIRE(d.positions[i] == a.positions[i]);
  // Portable generator mapping: the first random coordinate is mt19937_64(7)() >> 11 scaled by 2^-53.
  std::mt19937_64 rng(7);
  const double x = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  const double y = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  CHECK(a.positions[4] == Vec3{x, y, 0.0});
  // Canonical triangle order: smallest id first in each, sorted list.
  CHECK(std::is_sorted(a.triangles.begin(), a.triangles.end()));
  for (const Triangle& t : a.triangles) CHECK((t[0] < t[1] && t[0] < t[2]));
}

TEST_CASE("planar random mesh with only the corners, and bad counts", "[planar]") {
  const ScalarMesh m = make_planar_random(4, 1);
  CHECK(m.vertex_count() == 4);
  CHECK(m.triangle_count() == 2);
  CHECK_THROWS_AS(make_planar_random(3, 1), InputError);
  CHECK_THROWS_WITH(make_planar_random(0, 1), Catch::Contains("4..50000000"));
  CHECK_THROWS_AS(make_planar_random(50'000'001, 1), InputError);
}

TEST_CASE("windows parse with validation and map the square to lon/lat", "[planar]") {
  const PlanarWindow w = parse_window("-30,60, -20 ,50");
  CHECK(w.lon0 == -30);
  CHECK(w.lon1 == 60);
  CHECK(w.lat0 == -20);
  CHECK(w.lat1 == 50);
  CHECK_THROWS_WITH(parse_window("1,2,3"), Catch::Contains("not 4"));
  CHECK_THROWS_WITH(parse_window("a,2,3,4"), Catch::Contains("'a' is not a finite number"));
  CHECK_THROWS_AS(parse_window("1,2,3,4,5"), InputError);
  CHECK_THROWS_AS(parse_window("10,0,0,10"), InputError);   // lon0 > lon1
  CHECK_THROWS_AS(parse_window("0,400,0,10"), InputError);  // more than a turn
  CHECK_THROWS_AS(parse_window("0,10,-91,10"), InputError);
  CHECK_THROWS_AS(parse_window("0,10,20,10"), InputError);
  CHECK_THROWS_AS(parse_window("0,10,nan,10"), InputError);
  CHECK_THROWS_AS(parse_window(""), InputError);

  // A grid whose value is lon + 1000 * lat (linear, so bilinear sampling is exact).
  LatLonGrid g;
  g.lat = {-90, -45, 0, 45, 90};
  for (int i = 0; i < 36; ++i) g.lon.push_back(10.0 * i);
  g.global_lon = true;
  for (double la : g.lat)
    for (double lo : g.lon) g.data.push_back(static_cast<float>(lo + 1000 * la));
  g.update_stats();
  const PlanarWindow win{20, 60, 0, 40};
  const std::vector<Vec3> xy = {{0, 0, 0}, {1, 1, 0}, {0.5, 0.25, 0}};
  const std::vector<double> v = sample_window(g, xy, win);
  REQUIRE(v.size() == 3);
  CHECK(v[0] == Approx(20.0));
  CHECK(v[1] == Approx(60.0 + 40000.0));
  CHECK(v[2] == Approx(40.0 + 10000.0));
}
