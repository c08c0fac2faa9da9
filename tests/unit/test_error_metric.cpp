// The relative L2 error metric (error_metric.hpp): exact cases, an analytic case computed by hand,
// a comparison with the independent exact integrator of tests/support, the sphere.
#include <catch2/catch.hpp>

#include <cmath>
#include <algorithm>
#include <functional>

#include "lodglobe/error_metric.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/refiner.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/planar.hpp"
#include "../support/scanline_integral.hpp"
#include "../support/small_meshes.hpp"

using namespace lodglobe;

namespace {

ScalarMesh grid(int nx, int ny, const std::function<double(double, double)>& f, double jitter = 0,
                uint64_t seed = 1) {
  return testing::grid_mesh(nx, ny, f, jitter, seed);
}


double smooth(double x, double y) { return 40 * std::exp(-6 * ((x - .3) * (x - .3) + (y - .6) * (y - .6))) + 25 * std::sin(5 * x * y) + 3; }

double sphere_field(const Vec3& p) { return 2000 * std::sin(3 * p[0]) * std::cos(2 * p[1]) + 900 * p[2] + 300 * std::sin(9 * p[0] * p[1]) + 50; }

using testing::icosphere_with;

}  // namespace

TEST_CASE("error metric: identical meshes give zero") {
  ScalarMesh plane = make_planar_random(800, 3);
  for (size_t i = 0; i < plane.positions.size(); ++i) plane.values[i] = smooth(plane.positions[i][0], plane.positions[i][1]);
  ErrorStats st;
  CHECK(L2ErrorMeter(plane).relative_error(plane, &st) <= 1e-13);
  CHECK(st.fallbacks == 0);
  CHECK(st.outside == 0);

  const ScalarMesh sphere = icosphere_with(4, sphere_field);
  CHECK(relative_l2_error(sphere, sphere) <= 1e-13);
}

TEST_CASE("error metric: a linear function is reproduced by two triangles") {
  auto lin = [](double x, double y) { return 3 * x - 2 * y + 5; };
  const ScalarMesh fine = grid(21, 17, lin, 0.3);
  ScalarMesh square;
  square.domain = Domain::plane;
  square.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  square.triangles = {{0, 1, 2}, {0, 2, 3}};
  for (const auto& p : square.positions) square.values.push_back(lin(p[0], p[1]));
  CHECK(relative_l2_error(fine, square) <= 1e-13);
  // And the other way round: the fine mesh as the approximation of the two-triangle reference.
  CHECK(relative_l2_error(square, fine) <= 1e-13);
}

TEST_CASE("error metric: x^2 on nested grids matches the integral computed by hand") {
  // F_ref = the interpolant of x^2 on a grid of spacing h, F_approx on a grid of spacing H = 8h
  // (nested). Both depend on x only (every triangle spans two grid columns with equal values on
  // each), so the errors are 1-D integrals of piecewise-linear functions on the fine nodes:
  // integral of a linear piece with end values p, q over length h = h/3 (p^2 + pq + q^2).
  const int nf = 33, nc = 5;
  auto sq = [](double x, double) { return x * x; };
  const ScalarMesh fine = grid(nf, 9, sq), coarse = grid(nc, 3, sq);
  const double h = 1.0 / (nf - 1), H = 1.0 / (nc - 1);
  auto coarse_interp = [&](double x) {
    const int c = std::min(int(x / H), nc - 2);
    const double x0 = c * H, x1 = x0 + H, t = (x - x0) / H;
    return (1 - t) * x0 * x0 + t * x1 * x1;
  };
  double err2 = 0, norm2 = 0;
  for (int j = 0; j + 1 < nf; ++j) {
    const double x0 = j * h, x1 = (j + 1) * h;
    const double g0 = x0 * x0, g1 = x1 * x1, d0 = g0 - coarse_interp(x0), d1 = g1 - coarse_interp(x1);
    norm2 += h / 3 * (g0 * g0 + g0 * g1 + g1 * g1);
    err2 += h / 3 * (d0 * d0 + d0 * d1 + d1 * d1);
  }
  const L2ErrorMeter meter(fine);
  CHECK(meter.reference_norm() == Approx(std::sqrt(norm2)).epsilon(1e-13));
  CHECK(meter.area() == Approx(1.0).epsilon(1e-14));
  std::vector<double> abs_err;
  const std::vector<double> sets[] = {coarse.values};
  const double rel = meter.relative_errors(coarse.positions, coarse.triangles, sets, &abs_err)[0];
  CHECK(abs_err[0] == Approx(std::sqrt(err2)).epsilon(1e-10));
  CHECK(rel == Approx(std::sqrt(err2 / norm2)).epsilon(1e-10));
}

TEST_CASE("error metric: against an exact integrator when approximation edges cross the reference") {
  // The approximation's edges cut through reference triangles, so the integrand has kinks inside
  // them: the one source of quadrature error. Exact value: ||f - g||^2 = <f,f> - 2<f,g> + <g,g>
  // from the scanline integrator of tests/support (exact for products of piecewise-linear functions
  // on two different triangulations).
  const ScalarMesh ref = grid(17, 15, smooth, 0.35, 7);
  const ScalarMesh approx = grid(5, 4, smooth, 0.35, 11);
  const auto f = testing::from_mesh(ref), g = testing::from_mesh(approx);
  const double ff = testing::integrate_product(f, f), gg = testing::integrate_product(g, g),
               fg = testing::integrate_product(f, g);
  const double exact = std::sqrt((ff - 2 * fg + gg) / ff);
  const double bound[] = {1e-3, 1e-4, 1e-5, 1e-6};
  for (int sub : {0, 1, 2, 3}) {
    const double got = relative_l2_error(ref, approx, ErrorOptions{sub});
    const double rel_dev = std::abs(got - exact) / exact;
    INFO("subdivision " << sub << ": " << got << " vs exact " << exact << ", relative deviation " << rel_dev);
    // h/H ~ 1/4 here, coarser than in the benchmarks (1/10 and below); measured: 2.8e-5, 2.4e-5,
    // 1.2e-6, 1.1e-7 for subdivision 0..3 (the first split gains little: signs cancel unevenly).
    CHECK(rel_dev <= bound[sub]);
    // The degree-2 rule: exact where no kink is (e^2 quadratic), so it errs where the degree-6 rule
    // does, on the kinked pieces, several times more: measured 8.5e-4, 1.4e-4, 1.5e-5, 1.7e-6.
    const double got2 = relative_l2_error(ref, approx, ErrorOptions{sub, ErrorOptions::Rule::degree2});
    const double rel_dev2 = std::abs(got2 - exact) / exact;
    INFO("degree 2: " << got2 << ", relative deviation " << rel_dev2);
    CHECK(rel_dev2 <= 4 * bound[sub]);
  }
}

TEST_CASE("error metric: on the sphere the degree-2 rule measures a hierarchy as the degree-6 rule does") {
  // The lod writer's error curve uses the degree-2 rule at one split (a quarter of the default's
  // points). Against the degree-6 rule split three times, on a hierarchy's approximations from 5 %
  // of the vertices to 95 % (where nearly every input triangle is crossed): measured 4.8e-5 to
  // 7.4e-4 relative here, the default rule 1.3e-5 to 9.0e-4 (and on level 5 and 6 hierarchies
  // within 1.6e-4 and 5.3e-4; the degree-6 rule without splitting is off by up to 1.2e-2 there).
  const ScalarMesh m = testing::icosphere_with(4, [](const Vec3& p) {
    return 3000 * std::sin(7 * p[0]) * std::cos(5 * p[1]) + 1500 * p[2] + 400 * std::sin(23 * p[0] * p[1]);
  });
  BuildOptions opt;
  opt.base_vertices = 100;
  const Hierarchy h = build_hierarchy(m, opt);
  const L2ErrorMeter fine(m, ErrorOptions{3}), cheap(m, ErrorOptions{1, ErrorOptions::Rule::degree2}), plain(m, ErrorOptions{1});
  for (double fraction : {0.05, 0.3, 0.6, 0.95}) {
    const ScalarMesh a = reconstruct(h, std::max(h.m(), size_t(fraction * double(m.vertex_count()))));
    const double e = fine.relative_error(a);
    INFO("at " << a.vertex_count() << " vertices: " << e << ", degree 2 " << cheap.relative_error(a) << ", degree 6 " << plain.relative_error(a));
    CHECK(std::abs(cheap.relative_error(a) - e) <= 1e-3 * e);
    CHECK(std::abs(plain.relative_error(a) - e) <= 1e-3 * e);
  }
}

TEST_CASE("error metric: a reference coarser than the approximation needs more subdivision") {
  // Every reference triangle is then crossed by many approximation edges: the kink error is no
  // longer confined to a few triangles. Subdivision restores accuracy; the default (1) is meant
  // for the usual case of a reference finer than the approximation.
  const int nf = 33, nc = 5;
  auto sq = [](double x, double) { return x * x; };
  const ScalarMesh fine = grid(nf, 9, sq), coarse = grid(nc, 3, sq);
  const double want = relative_l2_error(fine, coarse) * l2_norm(fine);  // exact (previous test)
  const double d1 = std::abs(relative_l2_error(coarse, fine) * l2_norm(coarse) - want) / want;
  const double d4 = std::abs(relative_l2_error(coarse, fine, ErrorOptions{4}) * l2_norm(coarse) - want) / want;
  INFO("relative deviation, subdivision 1: " << d1 << ", 4: " << d4);
  CHECK(d1 <= 1e-2);
  CHECK(d4 <= 1e-4);  // (here 4 splits align the pieces with the fine grid: exact)
}

TEST_CASE("error metric: unrelated random point sets on the square locate every point") {
  // Reference triangles come sorted by vertex id, i.e. in random places: the Morton order must make
  // the walks short, and every point must be found without falling back.
  ScalarMesh ref = make_planar_random(20000, 5), approx = make_planar_random(700, 9);
  for (auto* m : {&ref, &approx})
    for (size_t i = 0; i < m->positions.size(); ++i) m->values[i] = smooth(m->positions[i][0], m->positions[i][1]);
  ErrorStats st;
  const double e = L2ErrorMeter(ref).relative_error(approx, &st);
  CHECK(e > 1e-4);
  CHECK(e < 1e-1);
  CHECK(st.fallbacks == 0);
  CHECK(st.outside == 0);
  CHECK(double(st.walk_steps) / double(st.points) < 0.5);
}

TEST_CASE("error metric: an offset field gives |c| sqrt(area) / ||F||") {
  ScalarMesh m = grid(12, 9, smooth, 0.3);
  std::vector<double> shifted(m.values);
  for (double& v : shifted) v += 2.5;
  CHECK(relative_l2_error_values(m, m, shifted) == Approx(2.5 / l2_norm(m)).epsilon(1e-12));
}

TEST_CASE("error metric: sphere, nested icospheres") {
  // Constant field: every approximation reproduces it, whatever the chords.
  const ScalarMesh fine = icosphere_with(4, [](const Vec3&) { return 7.0; });
  const ScalarMesh coarse = icosphere_with(2, [](const Vec3&) { return 7.0; });
  ErrorStats st;
  CHECK(L2ErrorMeter(fine).relative_error(coarse, &st) <= 1e-13);
  CHECK(st.fallbacks == 0);
  CHECK(st.outside == 0);
  // ||1|| = sqrt(chord area), a little under sqrt(4 pi).
  const L2ErrorMeter ones(icosphere_with(4, [](const Vec3&) { return 1.0; }));
  CHECK(ones.reference_norm() == Approx(std::sqrt(ones.area())).epsilon(1e-13));
  CHECK(ones.area() < 4 * M_PI);
  CHECK(ones.area() > 0.99 * 4 * M_PI);

  // A smooth field: the default rule agrees with a 64x finer one, and the error is what one
  // expects of a level-2 interpolant (a few percent).
  const ScalarMesh f5 = icosphere_with(5, sphere_field), f2 = icosphere_with(2, sphere_field);
  const double e1 = relative_l2_error(f5, f2), e3 = relative_l2_error(f5, f2, ErrorOptions{3});
  CHECK(e1 == Approx(e3).epsilon(1e-4));
  CHECK(e1 > 0.01);
  CHECK(e1 < 0.3);
}

TEST_CASE("error metric: with a no-data region, only the region with data counts") {
  // Data north of the equator only. The approximation is the reference with its values south of
  // z = -0.3 changed: every point with z > 0 lies in a level-3 triangle whose corners all have
  // z > -0.3 (edges are ~0.15 long), so over the data its error is exactly zero.
  const ScalarMesh ref = icosphere_with(3, sphere_field);
  ScalarMesh approx = ref;
  for (size_t i = 0; i < approx.positions.size(); ++i)
    if (approx.positions[i][2] < -0.3) approx.values[i] += 500.0;
  ErrorOptions north;
  north.has_data = [](const Vec3& p) { return p[2] > 0; };
  const L2ErrorMeter everywhere(ref), masked(ref, north);
  CHECK(everywhere.relative_error(approx) > 0.01);
  CHECK(masked.relative_error(approx) <= 1e-13);
  // The region's measure: about half the chord area (the points are a symmetric rule's, and the
  // icosphere is symmetric about z = 0 up to the points on the equator).
  CHECK(masked.area() == Approx(everywhere.area() / 2).epsilon(0.02));
  // A constant offset c over the data gives |c| sqrt(area) / ||F|| as without a mask.
  ScalarMesh shifted = ref;
  for (double& v : shifted.values) v += 2.5;
  CHECK(masked.relative_error(shifted) == Approx(2.5 * std::sqrt(masked.area()) / masked.reference_norm()).epsilon(1e-12));
  // Data everywhere: the quadrature's norm equals the exact one (F^2 is quadratic on each
  // triangle, which both rules integrate exactly), and the errors agree.
  ErrorOptions all;
  all.has_data = [](const Vec3&) { return true; };
  const L2ErrorMeter full(ref, all);
  CHECK(full.reference_norm() == Approx(everywhere.reference_norm()).epsilon(1e-12));
  CHECK(full.area() == Approx(everywhere.area()).epsilon(1e-12));
  CHECK(full.relative_error(approx) == Approx(everywhere.relative_error(approx)).epsilon(1e-12));
  // No data at all: refused, not a division by zero.
  ErrorOptions none;
  none.has_data = [](const Vec3&) { return false; };
  CHECK_THROWS_WITH(L2ErrorMeter(ref, none), Catch::Contains("where it has data"));
}

TEST_CASE("error metric: bad input is refused") {
  ScalarMesh m = grid(4, 4, smooth);
  ScalarMesh zero = m;
  std::fill(zero.values.begin(), zero.values.end(), 0.0);
  CHECK_THROWS_AS(L2ErrorMeter(zero), InputError);
  const ScalarMesh s = icosphere_with(1, sphere_field);
  CHECK_THROWS_AS(relative_l2_error(m, s), InputError);
  ScalarMesh short_values = m;
  short_values.values.pop_back();
  CHECK_THROWS_AS(relative_l2_error(m, short_values), InputError);
}
