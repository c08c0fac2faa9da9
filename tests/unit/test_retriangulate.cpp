#include <catch2/catch.hpp>

#include <random>

#include "lodglobe/predicates.hpp"
#include "lodglobe/retriangulate.hpp"
#include "../support/small_meshes.hpp"

using namespace lodglobe;

TEST_CASE("exact predicates have the documented signs") {
  CHECK(predicates::orient2d({0, 0}, {1, 0}, {0, 1}) == 1);
  CHECK(predicates::orient2d({0, 0}, {0, 1}, {1, 0}) == -1);
  CHECK(predicates::orient2d({0, 0}, {1, 1}, {3, 3}) == 0);
  CHECK(predicates::incircle({0, 0}, {1, 0}, {0, 1}, {0.5, 0.5}) == 1);
  CHECK(predicates::incircle({0, 0}, {1, 0}, {0, 1}, {1, 1}) == 0);
  CHECK(predicates::incircle({0, 0}, {1, 0}, {0, 1}, {2, 2}) == -1);
  CHECK(predicates::orient3d({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}) == 1);
  CHECK(predicates::orient3d({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, -1}) == -1);
  CHECK(predicates::orient_sphere({1, 0, 0}, {0, 1, 0}, {0, 0, 1}) == 1);
  // A near-degenerate case that naive double arithmetic gets wrong.
  CHECK(predicates::orient2d({0.5, 0.5}, {12, 12}, {24, 24}) == 0);
  CHECK(predicates::orient2d({0, 0}, {1e-300, 1e-300}, {1, 1 + 1e-15}) == 1);
}

namespace {
std::vector<Vec3> random_star(std::mt19937_64& rng, int l, bool sphere) {
  std::vector<Vec3> ring;
  for (int i = 0; i < l; ++i) {
    const double a = (i + 0.9 * testing::uniform01(rng)) * 2 * M_PI / l;
    const double r = 0.2 + 1.5 * testing::uniform01(rng);
    if (sphere) {
      // Around the north pole, about 5 degrees across.
      Vec3 p{0.05 * r * std::cos(a), 0.05 * r * std::sin(a), 1};
      const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + 1);
      ring.push_back({p[0] / n, p[1] / n, 1 / n});
    } else {
      ring.push_back({r * std::cos(a), r * std::sin(a), 0});
    }
  }
  return ring;
}
}  // namespace

TEST_CASE("hole filling is valid and locally optimal on random star polygons") {
  std::mt19937_64 rng(42);
  for (bool sphere : {false, true}) {
    const Domain d = sphere ? Domain::sphere : Domain::plane;
    int filled = 0;
    for (int trial = 0; trial < 500; ++trial) {
      const int l = 3 + int(rng() % 12);
      const auto ring = random_star(rng, l, sphere);
      std::vector<RingTriangle> tris;
      if (!retriangulate(d, ring, [](int, int) { return false; }, tris)) continue;
      ++filled;
      REQUIRE(int(tris.size()) == l - 2);
      for (const auto& t : tris) REQUIRE(triangle_orientation(d, ring[t[0]], ring[t[1]], ring[t[2]]) > 0);
      // Every interior edge meets the Delaunay / convex-hull criterion.
      for (size_t a = 0; a < tris.size(); ++a)
        for (size_t b = 0; b < tris.size(); ++b)
          for (int e = 0; e < 3; ++e)
            for (int g = 0; g < 3; ++g)
              if (tris[a][e] == tris[b][(g + 1) % 3] && tris[a][(e + 1) % 3] == tris[b][g]) {
                const auto p = tris[a][e], q = tris[a][(e + 1) % 3], r = tris[a][(e + 2) % 3], s = tris[b][(g + 2) % 3];
                CHECK(edge_is_locally_optimal(d, ring[p], ring[q], ring[r], ring[s]));
              }
      // Areas add up to the polygon's (planar: shoelace).
      if (!sphere) {
        double poly = 0, sum = 0;
        for (int i = 0; i < l; ++i) poly += ring[i][0] * ring[(i + 1) % l][1] - ring[(i + 1) % l][0] * ring[i][1];
        for (const auto& t : tris) {
          const auto &A = ring[t[0]], &B = ring[t[1]], &C = ring[t[2]];
          sum += (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]);
        }
        CHECK(sum == Approx(poly).epsilon(1e-12));
      }
    }
    // Star polygons around M are simple, so ear clipping always succeeds on them.
    CHECK(filled == 500);
  }
}

TEST_CASE("hole filling refuses diagonals that already exist") {
  // A square ring where both diagonals are already edges elsewhere: no valid filling.
  const std::vector<Vec3> ring{{1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  std::vector<RingTriangle> tris;
  CHECK_FALSE(retriangulate(Domain::plane, ring, [](int i, int j) { return (i + j) % 2 == 0; }, tris));
  // Only the 0-2 diagonal exists: the filling must use 1-3.
  REQUIRE(retriangulate(Domain::plane, ring, [](int i, int j) { return (i == 0 && j == 2) || (i == 2 && j == 0); }, tris));
  for (const auto& t : tris) {
    const bool has0 = t[0] == 0 || t[1] == 0 || t[2] == 0, has2 = t[0] == 2 || t[1] == 2 || t[2] == 2;
    CHECK_FALSE((has0 && has2));
  }
  // A reflex corner whose ear would fold: the filling avoids it.
  const std::vector<Vec3> dart{{0, -1, 0}, {2, 0, 0}, {0, 1, 0}, {0.5, 0, 0}};
  REQUIRE(retriangulate(Domain::plane, dart, [](int, int) { return false; }, tris));
  for (const auto& t : tris) CHECK(triangle_orientation(Domain::plane, dart[t[0]], dart[t[1]], dart[t[2]]) > 0);
}

TEST_CASE("hole filling on lattice star polygons: no triangle holds another ring vertex") {
  // Ear clipping tests only the reflex and flat corners for lying in an ear (retriangulate.cpp).
  // Checked here against the definition, every ring vertex against every triangle, on star
  // polygons whose corners sit on a small integer lattice: many corners are exactly collinear with
  // their neighbours or with a diagonal, which is where such a shortcut would go wrong.
  std::mt19937_64 rng(7);
  int filled = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int l = 3 + int(rng() % 14);
    // Distinct lattice points in [-4, 4]^2 \ {0}, sorted by angle around the origin: a star polygon
    // (the origin sees every corner), as the ring of a removed vertex is.
    std::vector<std::pair<int, int>> pts;
    while (int(pts.size()) < l) {
      const int x = int(rng() % 9) - 4, y = int(rng() % 9) - 4;
      if (x == 0 && y == 0) continue;
      bool same_ray = false;  // two corners on one ray from the origin: not strictly star-shaped
      for (auto [px, py] : pts) same_ray |= px * y == py * x && px * x + py * y > 0;
      if (!same_ray) pts.push_back({x, y});
    }
    std::sort(pts.begin(), pts.end(), [](auto a, auto b) { return std::atan2(a.second, a.first) < std::atan2(b.second, b.first); });
    std::vector<Vec3> ring;
    for (auto [x, y] : pts) ring.push_back({double(x), double(y), 0});
    // The origin must see each edge strictly (no edge through the origin's line of sight).
    bool star = true;
    for (int i = 0; i < l; ++i) star &= triangle_orientation(Domain::plane, {0, 0, 0}, ring[i], ring[(i + 1) % l]) > 0;
    if (!star) continue;
    std::vector<RingTriangle> tris;
    REQUIRE(retriangulate(Domain::plane, ring, [](int, int) { return false; }, tris));
    ++filled;
    REQUIRE(int(tris.size()) == l - 2);
    for (const auto& t : tris) {
      REQUIRE(triangle_orientation(Domain::plane, ring[t[0]], ring[t[1]], ring[t[2]]) > 0);
      for (int p = 0; p < l; ++p) {
        if (p == t[0] || p == t[1] || p == t[2]) continue;
        const bool inside_or_on = triangle_orientation(Domain::plane, ring[t[0]], ring[t[1]], ring[p]) >= 0 &&
                                  triangle_orientation(Domain::plane, ring[t[1]], ring[t[2]], ring[p]) >= 0 &&
                                  triangle_orientation(Domain::plane, ring[t[2]], ring[t[0]], ring[p]) >= 0;
        CHECK_FALSE(inside_or_on);
      }
    }
  }
  CHECK(filled > 500);
}
