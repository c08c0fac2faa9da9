// The icosphere lattice: its points are the builder's snapped icosphere, ranks among the absent
// points agree with counting, and its integer orientation tests agree with CGAL's exact
// predicates on the same coordinates (an independent computation).
#include <algorithm>
#include <catch2/catch.hpp>
#include <random>

#include "lodglobe/icosphere.hpp"
#include "lodglobe/predicates.hpp"
#include "lodglobe/sphere_lattice.hpp"

using namespace lodglobe;

TEST_CASE("lattice: the points are the snapped icosphere, found back from their positions") {
  const PositionGrid grid = PositionGrid::for_sphere(16);
  const LatticePoints lattice(4, grid);
  ScalarMesh ico = make_icosphere(4);
  snap_positions(ico.positions, grid);
  REQUIRE(lattice.size() == ico.vertex_count());
  for (uint32_t i = 0; i < lattice.size(); ++i) {
    REQUIRE(lattice.position(i) == ico.positions[i]);
    REQUIRE(lattice.find(ico.positions[i]) == int64_t(i));
  }
  // Found by the walk too, from any start: the previous point, the far side, the last id.
  for (uint32_t i = 0; i < lattice.size(); ++i) {
    REQUIRE(lattice.find_near(ico.positions[i], i > 0 ? i - 1 : 0) == int64_t(i));
    REQUIRE(lattice.find_near(ico.positions[i], (i * 7919u) % lattice.size()) == int64_t(i));
  }
  CHECK(lattice.find_near(ico.positions[5], lattice.size() + 100) == 5);  // a hint out of range
  // A grid point that is not a lattice point, and a point off the grid.
  Vec3 off = grid.snap({0.6, 0.64, 0.48});
  CHECK(lattice.find(off) == -1);
  CHECK(lattice.find({0.1234567, 0.5, 0.5}) == -1);
  CHECK(lattice.find_near(off, 0) == -1);
  CHECK(lattice.find_near({0.1234567, 0.5, 0.5}, 0) == -1);
  CHECK(lattice.find_near({2.0, 0.0, 0.0}, 0) == -1);
  // A grid too coarse for the level: points would share grid points, which is reported at once.
  CHECK_THROWS_WITH(LatticePoints(6, PositionGrid::for_sphere(6)), Catch::Contains("snap to one grid point"));
  // Only the sphere's grid carries a lattice.
  CHECK_FALSE(LatticePoints::grid_supported(PositionGrid::for_positions(ico.positions, 16)));
  CHECK_FALSE(LatticePoints::grid_supported(PositionGrid::for_sphere(22)));
  CHECK_THROWS_AS(LatticePoints(12, grid), InputError);
  // The shared instance is generated once.
  CHECK(LatticePoints::get(3, grid) == LatticePoints::get(3, grid));
}

TEST_CASE("lattice: rank and select among the absent points agree with counting") {
  std::mt19937 rng(11);
  for (uint32_t size : {1u, 2u, 7u, 64u, 1000u, 4099u}) {
    LatticePresence p(size);
    std::vector<uint8_t> present(size, 0);
    for (int round = 0; round < 6 && p.absent_count() > 0; ++round) {
      for (uint32_t k = 0; k < size / 5 + 1 && p.absent_count() > 0; ++k) {
        const uint32_t id = p.absent_select(uint32_t(rng() % p.absent_count()));
        REQUIRE_FALSE(present[id]);
        p.set_present(id);
        present[id] = 1;
      }
      uint32_t rank = 0;
      for (uint32_t id = 0; id < size; ++id) {
        REQUIRE(p.present(id) == bool(present[id]));
        if (present[id]) continue;
        REQUIRE(p.absent_rank(id) == rank);
        REQUIRE(p.absent_select(rank) == id);
        ++rank;
      }
      REQUIRE(rank == p.absent_count());
    }
  }
}

TEST_CASE("lattice: many points made present at once answer as one by one") {
  std::mt19937 rng(12);
  for (uint32_t size : {1u, 5u, 64u, 1000u, 4099u}) {
    std::vector<uint32_t> ids;
    for (uint32_t id = 0; id < size; ++id)
      if (rng() % 3 == 0) ids.push_back(id);
    std::shuffle(ids.begin(), ids.end(), rng);
    LatticePresence one(size), all(size);
    for (uint32_t id : ids) one.set_present(id);
    REQUIRE(all.set_present_all(ids));
    REQUIRE(all.absent_count() == one.absent_count());
    for (uint32_t id = 0; id < size; ++id) {
      REQUIRE(all.present(id) == one.present(id));
      REQUIRE(all.absent_rank(id) == one.absent_rank(id));
    }
    for (uint32_t r = 0; r < one.absent_count(); ++r) REQUIRE(all.absent_select(r) == one.absent_select(r));
    // A repeat, a present point or one beyond the lattice: refused, nothing changed.
    LatticePresence bad(size);
    std::vector<uint32_t> twice = {0, 0};
    CHECK_FALSE(bad.set_present_all(twice));
    std::vector<uint32_t> beyond = {0, size};
    CHECK_FALSE(bad.set_present_all(beyond));
    CHECK(bad.absent_count() == size);
    CHECK_FALSE(bad.present(0));
  }
}

TEST_CASE("lattice: integer orientation tests agree with CGAL's exact predicates") {
  const LatticePoints lattice(5, PositionGrid::for_sphere(16));
  std::mt19937 rng(3);
  auto pick = [&] { return uint32_t(rng() % lattice.size()); };
  int zeros = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    uint32_t a = pick(), b = pick(), c = pick(), d = pick();
    if (trial % 4 == 0) c = a;  // degenerate on purpose: exactly zero
    const Vec3 pa = lattice.position(a), pb = lattice.position(b), pc = lattice.position(c), pd = lattice.position(d);
    const int s = exact::orient_sphere(lattice.point(a), lattice.point(b), lattice.point(c));
    REQUIRE(s == predicates::orient_sphere(pa, pb, pc));
    REQUIRE(exact::orient3d(lattice.point(a), lattice.point(b), lattice.point(c), lattice.point(d)) ==
            predicates::orient3d(pa, pb, pc, pd));
    zeros += s == 0;
  }
  CHECK(zeros >= 4000);
}
