// The builder and the reconstruction together: exactness, validity after every removal, locks,
// determinism, the paper's cost.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numeric>

#include "lodglobe/error_metric.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/mesh_check.hpp"
#include "lodglobe/refiner.hpp"
#include "../support/small_meshes.hpp"
#include "../support/test_size.hpp"

using namespace lodglobe;

namespace {

// A smooth field with a "coastline" on the unit sphere.
ScalarMesh test_sphere(int level) {
  return testing::icosphere_with(level, [](const Vec3& p) {
    return 3000 * std::sin(3 * p[0]) * std::cos(2 * p[1]) + 1500 * p[2] - 400 + 200 * std::sin(17 * p[0] * p[1]);
  });
}

double range_of(const std::vector<double>& v) {
  return *std::max_element(v.begin(), v.end()) - *std::min_element(v.begin(), v.end());
}

// max_i |a_i - b_i|: how far a refinement back up ended from the input's values.
double max_abs_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

// The refiner's face-across answers against a search of every face for the reversed edge: the
// number of edges where they differ.
size_t across_mismatches(const Refiner& r) {
  std::map<std::pair<uint32_t, uint32_t>, std::pair<int, int>> half_edges;
  for (uint32_t f = 0; f < r.face_slots(); ++f)
    if (r.face_alive(f))
      for (int e = 0; e < 3; ++e) half_edges[{r.face(f)[size_t(e)], r.face(f)[size_t(e + 1) % 3]}] = {int(f), e};
  size_t bad = 0;
  for (uint32_t f = 0; f < r.face_slots(); ++f)
    if (r.face_alive(f))
      for (int e = 0; e < 3; ++e) {
        const auto it = half_edges.find({r.face(f)[size_t(e + 1) % 3], r.face(f)[size_t(e)]});
        const auto expected = it == half_edges.end() ? std::pair<int, int>{-1, -1} : it->second;
        const Refiner::Across got = r.across(f, e);
        if (got.face != expected.first || got.edge != expected.second) ++bad;
      }
  return bad;
}

// Applies every record of h to its base mesh, validating the mesh (and the refiner's adjacency)
// after each insertion; returns the final values by original id.
std::vector<double> refine_all_checked(const Hierarchy& h, size_t check_every) {
  Refiner r = base_refiner(h);
  REQUIRE(validate_mesh(r.mesh()) == "");
  for (size_t i = 0; i < h.removal_count(); ++i) {
    const size_t rec = h.removal_count() - 1 - i;
    refine_forward(r, h, r.vertex_count() + 1);
    if (i % check_every == 0 || i + 1 == h.removal_count()) {
      const std::string err = validate_mesh(r.mesh());
      INFO("after re-inserting record " << rec);
      REQUIRE(err == "");
      REQUIRE(across_mismatches(r) == 0);
    }
  }
  std::vector<double> out(h.n());
  for (uint32_t v = 0; v < h.n(); ++v) out[v] = r.value(v);
  return out;
}

// All the way back up (refine_all_checked): max |difference| from the input's values.
double back_up_error(const Hierarchy& h, const std::vector<double>& input, size_t check_every) {
  return max_abs_difference(refine_all_checked(h, check_every), input);
}

}  // namespace

TEST_CASE("planar hierarchy: all the way down and back up is exact, every mesh valid") {
  const ScalarMesh mesh = testing::jittered_grid(24, 1);
  for (int K : {1, 2, 3}) {
    BuildOptions opt;
    opt.k = K;
    const Hierarchy h = build_hierarchy(mesh, opt);
    INFO("K = " << K);
    CHECK(h.removal_count() + h.m() == mesh.vertex_count());
    // The 92 boundary vertices are kept (the domain never shrinks); of the interior only the few
    // whose removal would be numerically unstable remain.
    CHECK(h.m() >= 92);
    CHECK(h.m() <= 92 + 20);
    CHECK(back_up_error(h, mesh.values, 1) <= 1e-9 * range_of(mesh.values));
  }
}

TEST_CASE("sphere hierarchy: exact reconstruction, Euler characteristic 2 throughout") {
  // 2562 vertices: ~17 s in Release, ~3 min under the sanitizers, where level 3 (642) is used.
  const int level = testing::small_test_sizes() ? 3 : 4;
  INFO("icosphere level " << level);
  const ScalarMesh mesh = test_sphere(level);
  for (CostKind cost : {CostKind::paper, CostKind::detail, CostKind::l2}) {
    BuildOptions opt;
    opt.cost = cost;
    opt.base_vertices = 150;
    const Hierarchy h = build_hierarchy(mesh, opt);
    INFO("cost = " << to_string(cost));
    CHECK(h.m() == 150);
    // Every insertion validated for the default cost; every 7th for the others (time).
    CHECK(back_up_error(h, mesh.values, cost == CostKind::paper ? 1 : 7) <= 1e-9 * range_of(mesh.values));
  }
}

TEST_CASE("reconstruction at N has N vertices and approximates better than sub-sampling values") {
  const ScalarMesh mesh = test_sphere(4);
  BuildOptions opt;
  opt.base_vertices = 200;
  const Hierarchy h = build_hierarchy(mesh, opt);
  for (size_t N : {size_t(200), size_t(500), size_t(1500), mesh.vertex_count()}) {
    std::vector<uint32_t> ids;
    const ScalarMesh r = reconstruct(h, N, &ids);
    CHECK(r.vertex_count() == N);
    CHECK(validate_mesh(r) == "");
    const ScalarMesh s = subsample(h, N);
    CHECK(s.triangles == r.triangles);
    for (size_t i = 0; i < ids.size(); ++i) CHECK(s.values[i] == mesh.values[ids[i]]);
  }
  CHECK_THROWS_AS(reconstruct(h, 199), InputError);
  CHECK_THROWS_AS(reconstruct(h, mesh.vertex_count() + 1), InputError);
}

TEST_CASE("a record whose coarse triangles do not tile its ring is refused and changes nothing") {
  const ScalarMesh mesh = test_sphere(3);
  BuildOptions opt;
  opt.base_vertices = 100;
  const Hierarchy h = build_hierarchy(mesh, opt);
  Refiner r = base_refiner(h);
  refine_forward(r, h, 300);
  // The next record's ring in another order, with its coarse triangles renumbered so that they
  // still name the same faces of the mesh: every triangle is found, but the ring is not their
  // boundary, and inserting the fan would tear the mesh.
  const size_t rec = h.removal_count() - 1 - (r.vertex_count() - h.m());
  const auto ring = h.ring_of(rec);
  const auto coarse = h.coarse_of(rec);
  REQUIRE(ring.size() >= 4);
  std::vector<size_t> order(ring.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::swap(order[1], order[2]);  // not a rotation: ring[0] is followed by ring[2]
  std::vector<uint32_t> bad_ring(ring.size());
  std::vector<uint8_t> position_of(ring.size());
  for (size_t i = 0; i < ring.size(); ++i) {
    bad_ring[i] = ring[order[i]];
    position_of[order[i]] = uint8_t(i);
  }
  std::vector<RingTriangle> bad_coarse;
  for (const RingTriangle& t : coarse) bad_coarse.push_back({position_of[t[0]], position_of[t[1]], position_of[t[2]]});
  const ScalarMesh before = r.mesh();
  const uint32_t v = h.removed[rec];
  try {
    r.insert(v, h.positions[v], bad_ring, bad_coarse, h.detail[rec]);
    FAIL("the record was accepted");
  } catch (const RefineError& e) {
    CHECK(std::string(e.what()).find("do not tile its ring") != std::string::npos);
  }
  const ScalarMesh after = r.mesh();
  CHECK(after.triangles == before.triangles);
  CHECK(after.values == before.values);
  CHECK(across_mismatches(r) == 0);
  // The record as it is still goes in.
  refine_forward(r, h, r.vertex_count() + 1);
  CHECK(validate_mesh(r.mesh()) == "");
  CHECK(across_mismatches(r) == 0);
}

TEST_CASE("locked vertices: strict never removes them, tiered removes them last") {
  const ScalarMesh mesh = test_sphere(3);
  BuildOptions opt;
  opt.keep_isovalues = {0.0};
  const auto locks = isovalue_locks(mesh, opt.keep_isovalues);
  size_t locked = 0;
  for (auto l : locks) locked += l;
  REQUIRE(locked > 20);
  REQUIRE(locked < mesh.vertex_count() / 2);
  const Hierarchy strict = build_hierarchy(mesh, opt);
  for (uint32_t v : strict.removed) CHECK(locks[v] == 0);
  CHECK(strict.m() >= locked);

  opt.lock_mode = LockMode::tiered;
  opt.base_vertices = 150;
  const Hierarchy tiered = build_hierarchy(mesh, opt);
  CHECK(tiered.m() == 150);
  CHECK(tiered.m() < locked);  // tiered goes below the locked count
  // Once the first locked vertex is removed, no unlocked vertex may follow except those that
  // could not be removed before (they wait for their neighbourhood to change): at least the
  // first removals are all unlocked, and most removals after the switch are locked.
  size_t first_locked = tiered.removal_count();
  for (size_t r = 0; r < tiered.removal_count(); ++r)
    if (locks[tiered.removed[r]]) { first_locked = r; break; }
  CHECK(first_locked >= strict.removal_count() * 9 / 10);
  size_t unlocked_after = 0;
  for (size_t r = first_locked; r < tiered.removal_count(); ++r) unlocked_after += locks[tiered.removed[r]] ? 0 : 1;
  CHECK(unlocked_after * 4 < tiered.removal_count() - first_locked);
}

TEST_CASE("unlock_below: the locks hold above the count, every vertex competes below it") {
  const ScalarMesh mesh = test_sphere(4);
  const size_t n = mesh.vertex_count();
  BuildOptions opt;
  opt.keep_isovalues = {0.0};
  opt.lock_mode = LockMode::tiered;
  opt.base_vertices = 150;
  const auto locks = isovalue_locks(mesh, opt.keep_isovalues);
  const size_t locked = size_t(std::count(locks.begin(), locks.end(), uint8_t(1)));
  REQUIRE(locked > 150);
  REQUIRE(locked < n / 3);
  const Hierarchy tiered = build_hierarchy(mesh, opt);
  opt.unlock_below = 2 * locked;
  const Hierarchy unlocked = build_hierarchy(mesh, opt);
  CHECK(unlocked.unlock_below == 2 * locked);
  CHECK(unlocked.m() == 150);
  {  // the same count given as a multiple of the feature-locked vertices
    BuildOptions by_factor = opt;
    by_factor.unlock_below = 0;
    by_factor.unlock_below_factor = 2;
    const Hierarchy f = build_hierarchy(mesh, by_factor);
    CHECK(f.unlock_below == 2 * locked);
    CHECK(f.removed == unlocked.removed);
  }
  // Every removal made while the mesh had more than unlock_below vertices is of an unlocked one:
  // all the meshes above the count hold every feature vertex; those removals are tiered's own.
  const size_t above = n - opt.unlock_below;
  for (size_t r = 0; r < above; ++r) REQUIRE(locks[unlocked.removed[r]] == 0);
  CHECK(std::equal(unlocked.removed.begin(), unlocked.removed.begin() + ptrdiff_t(above), tiered.removed.begin()));
  // Below it both kinds go: the base is not mostly the features (tiered's is, but for vertices
  // that could not be removed), and it approximates the field better with fewer vertices.
  auto unlocked_in_base = [&](const Hierarchy& h) {
    size_t c = 0;
    for (uint32_t v : h.base_vertices) c += locks[v] ? 0 : 1;
    return c;
  };
  INFO("unlocked base vertices: tiered " << unlocked_in_base(tiered) << ", unlock_below " << unlocked_in_base(unlocked));
  CHECK(unlocked_in_base(unlocked) > 2 * unlocked_in_base(tiered));
  CHECK(unlocked_in_base(unlocked) * 2 > unlocked.m());
  const L2ErrorMeter meter(mesh);
  REQUIRE(unlocked.m() <= tiered.m());  // (tiered stops a little above 150 here: the rest wait)
  const double e_tiered = meter.relative_error(reconstruct(tiered, tiered.m())),
               e_unlocked = meter.relative_error(reconstruct(unlocked, unlocked.m()));
  INFO("relative L2 at the base: tiered " << e_tiered << ", unlock_below " << e_unlocked);
  CHECK(e_unlocked < 0.8 * e_tiered);
  // Still exact on the way back up.
  CHECK(back_up_error(unlocked, mesh.values, 4) <= 1e-9 * range_of(mesh.values));
  // Strict locks end the same way: none goes above the count, some below it (strict alone: none).
  {
    BuildOptions strict = opt;
    strict.lock_mode = LockMode::strict;
    const Hierarchy hs = build_hierarchy(mesh, strict);
    size_t features_removed = 0;
    for (size_t r = 0; r < hs.removal_count(); ++r) {
      if (r < above) REQUIRE(locks[hs.removed[r]] == 0);
      features_removed += locks[hs.removed[r]];
    }
    CHECK(features_removed > locked / 2);
    CHECK(hs.m() < locked);
  }
  // Unlocked from the start: the hierarchy of no locks at all.
  opt.unlock_below = n;
  const Hierarchy from_start = build_hierarchy(mesh, opt);
  BuildOptions none = opt;
  none.keep_isovalues.clear();
  none.unlock_below = 0;
  const Hierarchy no_locks = build_hierarchy(mesh, none);
  CHECK(from_start.removed == no_locks.removed);
  CHECK(from_start.base_vertices == no_locks.base_vertices);
}

TEST_CASE("the paper's cost on a hand-computed example") {
  // M at the origin with value 10; neighbours at distances 1, 2, 2, 3 with values 0, 4, 8, 20.
  // dmax = 3, weights 1+3-d = 3, 2, 2, 1 (sum 8): average = (0*3 + 4*2 + 8*2 + 20*1)/8 = 5.5.
  const std::vector<Vec3> q{{1, 0, 0}, {0, 2, 0}, {-2, 0, 0}, {0, -3, 0}};
  const std::vector<double> vals{0, 4, 8, 20};
  CHECK(paper_cost(Domain::plane, {0, 0, 0}, 10, q, vals) == Approx(4.5).epsilon(1e-15));
  // On the sphere, distances are great-circle angles: neighbours at 0.1 and 0.3 rad.
  const std::vector<Vec3> s{{std::cos(0.1), std::sin(0.1), 0}, {std::cos(0.3), -std::sin(0.3), 0}};
  const std::vector<double> sv{1, 2};
  // weights 1 + 0.3 - 0.1 = 1.2 and 1.0: average (1.2 + 2)/2.2.
  CHECK(paper_cost(Domain::sphere, {1, 0, 0}, 0, s, sv) == Approx(3.2 / 2.2).epsilon(1e-14));
}

TEST_CASE("the same input gives a bit-identical hierarchy") {
  const ScalarMesh mesh = test_sphere(3);
  BuildOptions opt;
  opt.keep_isovalues = {0.0};
  const Hierarchy a = build_hierarchy(mesh, opt), b = build_hierarchy(mesh, opt);
  CHECK(a.removed == b.removed);
  CHECK(a.ring == b.ring);
  CHECK(a.coarse == b.coarse);
  CHECK(std::memcmp(a.detail.data(), b.detail.data(), a.detail.size() * sizeof(double)) == 0);
  CHECK(std::memcmp(a.base_values.data(), b.base_values.data(), a.base_values.size() * sizeof(double)) == 0);
}

TEST_CASE("spatial order among near-equal costs: exact, deterministic, and consecutive removals closer") {
  const int level = testing::small_test_sizes() ? 3 : 4;
  const ScalarMesh mesh = test_sphere(level);
  BuildOptions exact;
  exact.base_vertices = 150;
  BuildOptions binned = exact;
  binned.order_bins = 1;
  const Hierarchy he = build_hierarchy(mesh, exact), hb = build_hierarchy(mesh, binned);
  CHECK(hb.m() == 150);
  CHECK(hb.removed != he.removed);  // the option changes the order
  // Still the same method: every insertion valid, the way back up exact.
  CHECK(back_up_error(hb, mesh.values, 1) <= 1e-9 * range_of(mesh.values));
  // What it is for: consecutive removals lie closer together (mean angle between them).
  auto mean_step = [&](const Hierarchy& h) {
    double sum = 0;
    for (size_t r = 1; r < h.removal_count(); ++r) {
      const Vec3 &a = mesh.positions[h.removed[r - 1]], &b = mesh.positions[h.removed[r]];
      sum += std::acos(std::clamp(a[0] * b[0] + a[1] * b[1] + a[2] * b[2], -1.0, 1.0));
    }
    return sum / double(h.removal_count() - 1);
  };
  INFO("mean step: exact order " << mean_step(he) << " rad, binned " << mean_step(hb) << " rad");
  CHECK(mean_step(hb) < 0.7 * mean_step(he));
  // Deterministic.
  const Hierarchy again = build_hierarchy(mesh, binned);
  CHECK(again.removed == hb.removed);
  CHECK(std::memcmp(again.detail.data(), hb.detail.data(), hb.detail.size() * sizeof(double)) == 0);
  // Out of range: a clear error.
  BuildOptions bad = exact;
  bad.order_bins = -1;
  CHECK_THROWS_AS(build_hierarchy(mesh, bad), InputError);
  bad.order_bins = 65;
  CHECK_THROWS_AS(build_hierarchy(mesh, bad), InputError);
}

TEST_CASE("lazy cost refresh: exact, deterministic, as good as eager at a fraction of the analyses, and threads change nothing") {
  const int level = testing::small_test_sizes() ? 3 : 4;
  const ScalarMesh mesh = test_sphere(level);
  const L2ErrorMeter meter(mesh);
  BuildOptions eager;
  eager.cost = CostKind::l2;
  eager.base_vertices = 150;
  BuildOptions lazy = eager;
  lazy.refresh = CostRefresh::lazy;
  BuildStats se, sl;
  const Hierarchy he = build_hierarchy(mesh, eager, &se), hl = build_hierarchy(mesh, lazy, &sl);
  CHECK(hl.m() == 150);
  CHECK(hl.refresh == CostRefresh::lazy);
  CHECK(se.stale_pops == 0);
  CHECK(sl.stale_pops > 0);         // some costs were deferred and recomputed at the top
  CHECK(hl.removed != he.removed);  // so the order differs
  CHECK(back_up_error(hl, mesh.values, 7) <= 1e-9 * range_of(mesh.values));
  // What it must keep: the error at every intermediate resolution, within 10 % of the exact greedy
  // order's, and well below the paper's cost (which orders by a local residual, blind to area).
  BuildOptions paper = eager;
  paper.cost = CostKind::paper;
  const Hierarchy hp = build_hierarchy(mesh, paper);
  for (size_t N : {size_t(300), size_t(600), mesh.vertex_count() / 2}) {
    const double ee = meter.relative_error(reconstruct(he, N)), el = meter.relative_error(reconstruct(hl, N)),
                 ep = meter.relative_error(reconstruct(hp, N));
    INFO("N = " << N << ": eager " << ee << ", lazy " << el << ", paper " << ep);
    CHECK(el <= 1.1 * ee);
    CHECK(el < ep);
  }
  const Hierarchy again = build_hierarchy(mesh, lazy);
  CHECK(again.removed == hl.removed);
  CHECK(std::memcmp(again.detail.data(), hl.detail.data(), hl.detail.size() * sizeof(double)) == 0);
  // The refresh threads share out the analyses, never change the result: one, two and three
  // threads give the same hierarchy, eager and lazy.
  for (const BuildOptions* base : {&eager, &lazy})
    for (int threads : {1, 2, 3}) {
      BuildOptions o = *base;
      o.threads = threads;
      BuildStats st;
      const Hierarchy t = build_hierarchy(mesh, o, &st);
      const Hierarchy& ref = base == &eager ? he : hl;
      INFO(to_string(o.refresh) << ", " << threads << " threads");
      CHECK(st.refresh_threads == threads);
      CHECK(t.removed == ref.removed);
      CHECK(t.coarse == ref.coarse);
      CHECK(std::memcmp(t.detail.data(), ref.detail.data(), ref.detail.size() * sizeof(double)) == 0);
      CHECK(std::memcmp(t.base_values.data(), ref.base_values.data(), ref.base_values.size() * sizeof(double)) == 0);
    }
  BuildOptions bad = lazy;
  bad.threads = -1;
  CHECK_THROWS_AS(build_hierarchy(mesh, bad), InputError);
  CHECK(parse_cost_refresh("lazy") == CostRefresh::lazy);
  CHECK_THROWS_AS(parse_cost_refresh("sometimes"), InputError);
}

TEST_CASE("no-data region: its vertices go first, the data gets the vertices, reconstruction stays exact") {
  const int level = testing::small_test_sizes() ? 3 : 4;
  const ScalarMesh mesh = test_sphere(level);
  // Data north of z = -0.2 (flags as lodglobe build dilates them: a vertex next to data has data).
  BuildOptions plain;
  plain.cost = CostKind::l2;
  plain.refresh = CostRefresh::lazy;
  plain.base_vertices = 150;
  BuildOptions masked = plain;
  masked.has_data.resize(mesh.vertex_count());
  for (size_t i = 0; i < mesh.vertex_count(); ++i) masked.has_data[i] = mesh.positions[i][2] > -0.2 ? 1 : 0;
  const size_t with_data = size_t(std::count(masked.has_data.begin(), masked.has_data.end(), 1));
  const Hierarchy hp = build_hierarchy(mesh, plain), hm = build_hierarchy(mesh, masked);
  CHECK(back_up_error(hm, mesh.values, 7) <= 1e-9 * range_of(mesh.values));
  // The first removals (the stream's last records) are of no-data vertices: of the first tenth,
  // at least 95 %, where the plain build takes them in proportion to their share (~40 %).
  const size_t tenth = hm.removed.size() / 10;
  size_t masked_first = 0, plain_first = 0;
  for (size_t r = 0; r < tenth; ++r) {
    masked_first += masked.has_data[hm.removed[r]] == 0;
    plain_first += masked.has_data[hp.removed[r]] == 0;
  }
  INFO("no-data vertices among the first " << tenth << " removals: masked " << masked_first << ", plain " << plain_first);
  CHECK(masked_first >= 0.95 * double(tenth));
  CHECK(plain_first < 0.6 * double(tenth));
  // Over the data, the masked build's meshes are closer to the input at every count tried.
  ErrorOptions north;
  north.has_data = [](const Vec3& p) { return p[2] > -0.2 * std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]); };
  const L2ErrorMeter meter(mesh, north);
  for (size_t N : {size_t(300), size_t(600), with_data}) {
    const double ep = meter.relative_error(reconstruct(hp, N)), em = meter.relative_error(reconstruct(hm, N));
    INFO("N = " << N << ": over the data, plain " << ep << ", masked " << em);
    CHECK(em < ep);
  }
  BuildOptions wrong = masked;
  wrong.has_data.pop_back();
  CHECK_THROWS_WITH(build_hierarchy(mesh, wrong), Catch::Contains("has_data holds"));
}
