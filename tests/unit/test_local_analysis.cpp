// The local analysis against independent computations: an exact scanline integrator for the
// scalar products, a global L2 projection solved from scratch for optimality.
#include <catch2/catch.hpp>

#include <cstring>
#include <random>

#include "lodglobe/local_analysis.hpp"
#include "lodglobe/refiner.hpp"
#include "lodglobe/retriangulate.hpp"
#include "lodglobe/stencil.hpp"
#include "../support/scanline_integral.hpp"
#include "../support/small_meshes.hpp"

using namespace lodglobe;
using lodglobe::testing::PlanarPL;

namespace {

std::vector<uint32_t> ring_of(const ScalarMesh& m, uint32_t v) {
  std::vector<std::pair<uint32_t, uint32_t>> succ;
  for (const auto& t : m.triangles)
    for (int r = 0; r < 3; ++r)
      if (t[r] == v) succ.emplace_back(t[(r + 1) % 3], t[(r + 2) % 3]);
  std::sort(succ.begin(), succ.end());
  std::vector<uint32_t> ring{succ.front().first};
  while (ring.size() < succ.size())
    ring.push_back(std::lower_bound(succ.begin(), succ.end(), std::make_pair(ring.back(), 0u))->second);
  return ring;
}


// A Refiner holding the whole mesh: the StencilGatherer's view of T_f.
Refiner holding(const ScalarMesh& m) {
  Refiner r(m.domain, 1, m.vertex_count());
  std::vector<uint32_t> all(m.vertex_count());
  for (uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  r.add_base(all, m.positions, m.values, m.triangles);
  return r;
}

// Removes v from m with the codec's re-triangulation; returns the coarse mesh (v left in place as
// an unused vertex so ids stay) and the ring / coarse triangles.
ScalarMesh remove_vertex(const ScalarMesh& m, uint32_t v, std::vector<uint32_t>& ring,
                         std::vector<RingTriangle>& coarse) {
  ring = ring_of(m, v);
  std::vector<Vec3> rp;
  for (uint32_t u : ring) rp.push_back(m.positions[u]);
  auto edge_exists = [&](int i, int j) {
    for (const auto& t : m.triangles)
      for (int r = 0; r < 3; ++r)
        if ((t[r] == ring[i] && t[(r + 1) % 3] == ring[j]) || (t[r] == ring[j] && t[(r + 1) % 3] == ring[i])) return true;
    return false;
  };
  REQUIRE(retriangulate(Domain::plane, rp, edge_exists, coarse));
  ScalarMesh c = m;
  c.triangles.clear();
  for (const auto& t : m.triangles)
    if (t[0] != v && t[1] != v && t[2] != v) c.triangles.push_back(t);
  for (const auto& t : coarse) c.triangles.push_back({ring[t[0]], ring[t[1]], ring[t[2]]});
  return c;
}

// The local problem of removing v from `fine` (held by `mesh`) with localization K, assembled.
struct LocalProblem {
  LocalStencil st;
  std::vector<uint32_t> ids;
  LocalOperator op;
};
LocalProblem local_problem(const ScalarMesh& fine, const Refiner& mesh, uint32_t v, int K) {
  std::vector<uint32_t> ring;
  std::vector<RingTriangle> coarse;
  remove_vertex(fine, v, ring, coarse);
  LocalProblem p;
  StencilGatherer g;
  REQUIRE(g.gather(mesh, Domain::plane, v, ring, coarse, K, p.st, p.ids));
  REQUIRE(p.op.assemble(p.st) == AssembleStatus::ok);
  return p;
}

}  // namespace

TEST_CASE("mixed hat products over a polygon of influence equal an independent exact quadrature") {
  // Random star-shaped rings about M = (0, 0) (convex and not: radii 0.4 .. 1.6), filled by the
  // codec's hole filling; every coarse hat against every fine hat over the whole polygon.
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const int l = 4 + int(rng() % 7);
    std::vector<double> ang(l);
    for (int i = 0; i < l; ++i) ang[i] = (i + 0.8 * lodglobe::testing::uniform01(rng)) * 2 * M_PI / l;
    std::vector<Vec3> ring;
    std::vector<Vec2> xy{Vec2{0, 0}};
    for (int i = 0; i < l; ++i) {
      const double r = 0.4 + 1.2 * lodglobe::testing::uniform01(rng);
      ring.push_back({r * std::cos(ang[i]), r * std::sin(ang[i]), 0});
      xy.push_back(Vec2{ring.back()[0], ring.back()[1]});
    }
    std::vector<RingTriangle> filled;
    REQUIRE(retriangulate(Domain::plane, ring, [](int, int) { return false; }, filled));
    REQUIRE(int(filled.size()) == l - 2);
    std::vector<std::array<int, 3>> coarse;  // corners 1..l, as LocalStencil holds them
    for (const auto& t : filled) coarse.push_back({t[0] + 1, t[1] + 1, t[2] + 1});
    std::vector<double> m(size_t(l) * (l + 1), 0.0);  // row a - 1, column b
    REQUIRE(hat_products::polygon_mixed_products(xy.data(), l, coarse, m.data(), l + 1, 1));

    PlanarPL hf{{}, {}, std::vector<double>(l + 1, 0.0)};  // the fan: M and the ring
    PlanarPL hc{{}, coarse, std::vector<double>(l + 1, 0.0)};
    for (const Vec2& p : xy) hf.xy.push_back({p[0], p[1]}), hc.xy.push_back({p[0], p[1]});
    for (int i = 1; i <= l; ++i) hf.tris.push_back({0, i, i % l + 1});
    double area = 0;
    for (int i = 1; i <= l; ++i) area += hat_products::signed_area(xy[0], xy[i], xy[i % l + 1]);
    for (int a = 1; a <= l; ++a) {
      double row_sum = 0;
      for (int b = 0; b <= l; ++b) {
        std::fill(hf.values.begin(), hf.values.end(), 0.0);
        std::fill(hc.values.begin(), hc.values.end(), 0.0);
        hf.values[b] = 1;
        hc.values[a] = 1;
        const double ref = lodglobe::testing::integrate_product(hc, hf);
        REQUIRE(m[size_t(a - 1) * (l + 1) + b] == Approx(ref).margin(1e-12));
        row_sum += m[size_t(a - 1) * (l + 1) + b];
      }
      // The fine hats sum to 1 on the polygon: a row sums to the coarse hat's integral, |T|/3 over
      // its triangles.
      double coarse_mass = 0;
      for (const auto& t : coarse)
        if (t[0] == a || t[1] == a || t[2] == a) coarse_mass += hat_products::signed_area(xy[t[0]], xy[t[1]], xy[t[2]]) / 3;
      REQUIRE(row_sum == Approx(coarse_mass).epsilon(1e-12));
    }
    REQUIRE(area > 0);
  }
}

TEST_CASE("with K covering the mesh, one removal is the global L2 projection") {
  const ScalarMesh fine = lodglobe::testing::jittered_grid(5, 11, true);
  const uint32_t v = 12;  // the centre vertex
  std::vector<uint32_t> ring;
  std::vector<RingTriangle> coarse;
  const ScalarMesh coarse_mesh = remove_vertex(fine, v, ring, coarse);

  const Refiner mesh = holding(fine);
  StencilGatherer g;
  LocalStencil st;
  std::vector<uint32_t> ids;
  REQUIRE(g.gather(mesh, Domain::plane, v, ring, coarse, 8, st, ids));
  REQUIRE(st.k + 1 == int(fine.vertex_count()));  // every vertex is local
  LocalOperator op;
  REQUIRE(op.assemble(st) == AssembleStatus::ok);

  // Independent global matrices from the scanline integrator.
  const PlanarPL pf = lodglobe::testing::from_mesh(fine), pc = lodglobe::testing::from_mesh(coarse_mesh);
  const int k = st.k;
  Eigen::MatrixXd Gf(k + 1, k + 1), Gc(k, k), U(k, k + 1);
  for (int i = 0; i <= k; ++i)
    for (int j = 0; j <= k; ++j) {
      Gf(i, j) = lodglobe::testing::integrate_product(lodglobe::testing::hat(pf, ids[i]), lodglobe::testing::hat(pf, ids[j]));
      if (i >= 1) U(i - 1, j) = lodglobe::testing::integrate_product(lodglobe::testing::hat(pc, ids[i]), lodglobe::testing::hat(pf, ids[j]));
      if (i >= 1 && j >= 1) Gc(i - 1, j - 1) = lodglobe::testing::integrate_product(lodglobe::testing::hat(pc, ids[i]), lodglobe::testing::hat(pc, ids[j]));
    }
  CHECK((op.gram_fine() - Gf).cwiseAbs().maxCoeff() < 1e-13);
  CHECK((op.gram_coarse() - Gc).cwiseAbs().maxCoeff() < 1e-13);
  CHECK((op.mixed() - U).cwiseAbs().maxCoeff() < 1e-13);

  // The global L2 projection of F^f onto V^c, from the normal equations.
  Eigen::VectorXd af(k + 1);
  for (int i = 0; i <= k; ++i) af(i) = fine.values[ids[i]];
  const Eigen::VectorXd proj = Gc.ldlt().solve(U * af);
  Eigen::VectorXd ac(k);
  double b = 0;
  op.analyse(af.data(), ac.data(), b);
  CHECK((ac - proj).cwiseAbs().maxCoeff() < 1e-8);

  // The wavelet: orthogonal to every coarse hat, unit norm, and b = <psi, F^f>.
  const Eigen::VectorXd w = op.wavelet();
  PlanarPL psi = pf;
  std::fill(psi.values.begin(), psi.values.end(), 0.0);
  for (int j = 0; j <= k; ++j) psi.values[ids[j]] = w(j);
  for (int i = 1; i <= k; ++i)
    CHECK(std::abs(lodglobe::testing::integrate_product(lodglobe::testing::hat(pc, ids[i]), psi)) < 1e-12);
  CHECK(lodglobe::testing::integrate_product(psi, psi) == Approx(1.0).epsilon(1e-10));
  CHECK(b == Approx(lodglobe::testing::integrate_product(psi, pf)).epsilon(1e-9));
  // The removal error is the distance between the fine function and its projection.
  PlanarPL fc = pc;
  for (int i = 1; i <= k; ++i) fc.values[ids[i]] = ac(i - 1);
  const double e2 = lodglobe::testing::integrate_product(pf, pf) - 2 * lodglobe::testing::integrate_product(fc, pf) +
                    lodglobe::testing::integrate_product(fc, fc);
  CHECK(op.removal_error2(af.data()) == Approx(e2).epsilon(1e-8));

  // Synthesis inverts analysis exactly.
  Eigen::VectorXd back(k + 1);
  op.synthesise(ac.data(), b, back.data());
  CHECK((back - af).cwiseAbs().maxCoeff() < 1e-10 * 200);
}

TEST_CASE("localized analysis reproduces constants and inverts exactly for every K") {
  const ScalarMesh fine = lodglobe::testing::jittered_grid(9, 5);
  const Refiner mesh = holding(fine);
  for (int K = 1; K <= 3; ++K) {
    for (uint32_t v : {30u, 40u, 50u}) {
      auto [st, ids, op] = local_problem(fine, mesh, v, K);
      std::vector<double> af(st.k + 1, -4321.0), ac(st.k);
      double b = 1;
      op.analyse(af.data(), ac.data(), b);
      for (double c : ac) CHECK(c == Approx(-4321.0).epsilon(1e-13));
      CHECK(std::abs(b) < 1e-9);
      for (int i = 0; i <= st.k; ++i) af[i] = fine.values[ids[i]];
      op.analyse(af.data(), ac.data(), b);
      std::vector<double> back(st.k + 1);
      op.synthesise(ac.data(), b, back.data());
      for (int i = 0; i <= st.k; ++i) CHECK(back[i] == Approx(af[i]).margin(1e-10));
    }
  }
}

TEST_CASE("the gnomonic analysis frame keeps orientation and maps M to the origin") {
  std::mt19937_64 rng(3);
  for (int t = 0; t < 100; ++t) {
    Vec3 m{2 * lodglobe::testing::uniform01(rng) - 1, 2 * lodglobe::testing::uniform01(rng) - 1,
           2 * lodglobe::testing::uniform01(rng) - 1};
    const double n = std::sqrt(AnalysisFrame::dot(m, m));
    for (auto& c : m) c /= n;
    const AnalysisFrame f(Domain::sphere, m);
    const Vec2 o = f.project(m);
    CHECK(std::abs(o[0]) < 1e-15);
    CHECK(std::abs(o[1]) < 1e-15);
    // A small CCW (seen from outside) triangle near m stays CCW in the plane.
    const Vec3 a{m[0] + 0.01 * f.e1[0], m[1] + 0.01 * f.e1[1], m[2] + 0.01 * f.e1[2]};
    const Vec3 b{m[0] + 0.01 * f.e2[0], m[1] + 0.01 * f.e2[1], m[2] + 0.01 * f.e2[2]};
    CHECK(hat_products::signed_area(o, f.project(a), f.project(b)) > 0);
    CHECK(AnalysisFrame::dot(AnalysisFrame::cross(f.e1, f.e2), m) == Approx(1.0));
  }
}

TEST_CASE("the synthesis gain estimate matches the explicit synthesis map") {
  const ScalarMesh fine = lodglobe::testing::jittered_grid(9, 21);
  const Refiner mesh = holding(fine);
  for (uint32_t v : {20u, 30u, 40u, 41u, 50u, 60u}) {
    auto [st, ids, op] = local_problem(fine, mesh, v, 2);
    // Explicit map: synthesise every unit coarse vector with b = 0 (constants pass through, so use
    // differences from a zero base: e_c minus nothing is fine since synthesis is linear).
    Eigen::MatrixXd z(st.k + 1, st.k);
    std::vector<double> ac(st.k), af(st.k + 1);
    for (int c = 0; c < st.k; ++c) {
      std::fill(ac.begin(), ac.end(), 0.0);
      ac[c] = 1.0;
      op.synthesise(ac.data(), 0.0, af.data());
      for (int r = 0; r <= st.k; ++r) z(r, c) = af[r];
    }
    const double exact = z.cwiseAbs().rowwise().sum().maxCoeff();
    CHECK(op.synthesis_gain() <= exact * (1 + 1e-12));
    CHECK(op.synthesis_gain() >= 0.5 * exact);
  }
}

// The small dense solvers of one removal (codec/src/small_dense.hpp) against Eigen's own
// decompositions, on matrices shaped like the local problem's: a shared symmetric positive definite
// outer block and coupling, and leading l x l blocks that differ (one symmetric positive definite
// like Gc, one not symmetric like Ucf[:, 1..k]).
#include "../../codec/src/small_dense.hpp"

TEST_CASE("small dense solvers: Cholesky, LU and the shared-border elimination match Eigen") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 3 + int(rng() % 50);
    const int l = trial % 7 == 0 ? n : 3 + int(rng() % std::min(n - 2, 12));  // l = n: no border
    Eigen::MatrixXd g(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) g(i, j) = u(rng);
    Eigen::MatrixXd spd = g * g.transpose() + n * Eigen::MatrixXd::Identity(n, n);
    if (trial % 2) {  // sparse like a mass matrix: rows whose envelope starts right of column 0
      spd.setZero();
      for (int i = 0; i < n; ++i)
        for (int e = 0; e < 2; ++e) {
          const int j = int(rng() % uint64_t(n));
          const double v = 0.5 * u(rng);
          if (j != i) spd(i, j) += v, spd(j, i) += v;
        }
      for (int i = 0; i < n; ++i) spd(i, i) = spd.row(i).cwiseAbs().sum() + 1;  // diagonally dominant
    }
    Eigen::MatrixXd other = spd;  // same border, a different, non-symmetric leading block
    for (int i = 0; i < l; ++i)
      for (int j = 0; j < l; ++j) other(i, j) += 0.5 * n * u(rng);
    Eigen::VectorXd b(n);
    for (int i = 0; i < n; ++i) b(i) = u(rng);
    const Eigen::VectorXd want_spd = spd.llt().solve(b);
    const Eigen::VectorXd want_other = other.fullPivLu().solve(b);
    const Eigen::VectorXd want_other_t = other.transpose().fullPivLu().solve(b);
    auto close = [](const Eigen::VectorXd& got, const Eigen::VectorXd& want) {
      return (got - want).cwiseAbs().maxCoeff() <= 1e-11 * std::max(1.0, want.cwiseAbs().maxCoeff());
    };

    dense::Cholesky chol;
    REQUIRE(chol.compute(spd));
    Eigen::VectorXd x = b;
    chol.solve_in_place(x.data());
    CHECK(close(x, want_spd));
    dense::LU lu;
    REQUIRE(lu.compute(other));
    lu.solve(b.data(), x.data());
    CHECK(close(x, want_other));
    lu.solve_transpose(b.data(), x.data());
    CHECK(close(x, want_other_t));

    dense::SharedBorder border;
    REQUIRE(border.compute(spd, l));
    dense::Cholesky s_spd;
    dense::LU s_other;
    REQUIRE(s_spd.compute(border.schur(spd)));
    REQUIRE(s_other.compute(border.schur(other)));
    x = b;
    border.solve(x.data(), x.data(), [&](double* r, double* xr) {
      s_spd.solve_in_place(r);
      for (int i = 0; i < l; ++i) xr[i] = r[i];
    });
    CHECK(close(x, want_spd));
    border.solve(b.data(), x.data(), [&](const double* r, double* xr) { s_other.solve(r, xr); });
    CHECK(close(x, want_other));
    border.solve(b.data(), x.data(), [&](const double* r, double* xr) { s_other.solve_transpose(r, xr); });
    CHECK(close(x, want_other_t));
    // A right-hand side that is zero past the ring (the local problem's U1 solves): solve_ring
    // reads only b[0..l), matches Eigen, and gives solve()'s bits.
    Eigen::VectorXd b_ring = b;
    b_ring.tail(n - l).setZero();
    Eigen::VectorXd junk = b;  // solve_ring must not read past l: garbage there
    junk.tail(n - l).setConstant(1e300);
    const Eigen::VectorXd want_ring = other.fullPivLu().solve(b_ring);
    Eigen::VectorXd x_full(n);
    border.solve(b_ring.data(), x_full.data(), [&](const double* r, double* xr) { s_other.solve(r, xr); });
    border.solve_ring(junk.data(), x.data(), [&](const double* r, double* xr) { s_other.solve(r, xr); });
    CHECK(close(x, want_ring));
    CHECK(std::memcmp(x.data(), x_full.data(), sizeof(double) * size_t(n)) == 0);
    // In place, as the synthesis calls it.
    x = b_ring;
    border.solve_ring(x.data(), x.data(), [&](const double* r, double* xr) { s_other.solve(r, xr); });
    CHECK(std::memcmp(x.data(), x_full.data(), sizeof(double) * size_t(n)) == 0);
    // dot2 is two dot()s, bit for bit, at every length up to n.
    for (int len = 0; len <= n; ++len) {
      double d0 = 0, d1 = 0;
      dense::dot2(g.data(), b.data(), g.data() + n, b_ring.data(), len, d0, d1);
      const double e0 = dense::dot(g.data(), b.data(), len), e1 = dense::dot(g.data() + n, b_ring.data(), len);
      CHECK(std::memcmp(&d0, &e0, sizeof d0) == 0);
      CHECK(std::memcmp(&d1, &e1, sizeof d1) == 0);
    }
  }
  // Not positive definite: refused, not a wrong answer.
  Eigen::MatrixXd bad = Eigen::MatrixXd::Identity(6, 6);
  bad(5, 5) = -1;
  dense::Cholesky chol;
  CHECK_FALSE(chol.compute(bad));
  dense::SharedBorder border;
  CHECK_FALSE(border.compute(bad, 3));
}
