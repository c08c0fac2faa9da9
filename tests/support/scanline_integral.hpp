// An exact integrator for products of piecewise-linear functions on two different planar
// triangulations of one domain, written independently of codec/: no clipping, no per-triangle
// formulas. For a horizontal line y, the integrand is piecewise quadratic in x between the points
// where the line crosses an edge of either mesh, so Simpson's rule per x-interval is exact; the
// integral over x is then a polynomial of degree <= 3 in y between consecutive "events" (vertex
// heights and heights where an edge of one mesh crosses an edge of the other), so 3-point
// Gauss-Legendre per y-interval is exact.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe::testing {

struct PlanarPL {  // a piecewise-linear function on a planar triangulation
  std::vector<std::array<double, 2>> xy;
  std::vector<std::array<int, 3>> tris;
  std::vector<double> values;

  // Value at (x, y); false when (x, y) is outside every triangle.
  bool eval(double x, double y, double& out) const {
    for (const auto& t : tris) {
      const auto &a = xy[t[0]], &b = xy[t[1]], &c = xy[t[2]];
      const double d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
      const double l1 = ((x - a[0]) * (c[1] - a[1]) - (y - a[1]) * (c[0] - a[0])) / d;
      const double l2 = ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])) / d;
      const double l0 = 1 - l1 - l2;
      const double eps = -1e-12;
      if (l0 >= eps && l1 >= eps && l2 >= eps) {
        out = l0 * values[t[0]] + l1 * values[t[1]] + l2 * values[t[2]];
        return true;
      }
    }
    return false;
  }
  std::vector<std::array<int, 2>> edges() const {
    std::vector<std::array<int, 2>> e;
    for (const auto& t : tris)
      for (int i = 0; i < 3; ++i) e.push_back({std::min(t[i], t[(i + 1) % 3]), std::max(t[i], t[(i + 1) % 3])});
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
    return e;
  }
};

// A planar ScalarMesh as a PlanarPL.
inline PlanarPL from_mesh(const ScalarMesh& m) {
  PlanarPL p;
  for (const auto& q : m.positions) p.xy.push_back({q[0], q[1]});
  for (const auto& t : m.triangles) p.tris.push_back({int(t[0]), int(t[1]), int(t[2])});
  p.values = m.values;
  return p;
}

// Integral of f * g over the domain (where both are defined).
inline double integrate_product(const PlanarPL& f, const PlanarPL& g) {
  using P = std::array<double, 2>;
  struct Seg { P a, b; };
  std::vector<Seg> segs;
  for (const PlanarPL* m : {&f, &g})
    for (auto e : m->edges()) segs.push_back({m->xy[e[0]], m->xy[e[1]]});
  std::vector<double> ys;
  for (const auto& s : segs) { ys.push_back(s.a[1]); ys.push_back(s.b[1]); }
  for (size_t i = 0; i < segs.size(); ++i)
    for (size_t j = i + 1; j < segs.size(); ++j) {
      const P &p = segs[i].a, &r = segs[i].b, &q = segs[j].a, &s = segs[j].b;
      const double d = (r[0] - p[0]) * (s[1] - q[1]) - (r[1] - p[1]) * (s[0] - q[0]);
      if (d == 0) continue;
      const double t = ((q[0] - p[0]) * (s[1] - q[1]) - (q[1] - p[1]) * (s[0] - q[0])) / d;
      const double u = ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])) / d;
      if (t > 0 && t < 1 && u > 0 && u < 1) ys.push_back(p[1] + t * (r[1] - p[1]));
    }
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());

  auto line_integral = [&](double y) {
    std::vector<double> xs;
    for (const auto& s : segs) {
      const double y0 = s.a[1], y1 = s.b[1];
      if ((y0 - y) * (y1 - y) <= 0 && y0 != y1) xs.push_back(s.a[0] + (y - y0) / (y1 - y0) * (s.b[0] - s.a[0]));
    }
    std::sort(xs.begin(), xs.end());
    double sum = 0;
    for (size_t i = 0; i + 1 < xs.size(); ++i) {
      const double x0 = xs[i], x1 = xs[i + 1];
      if (x1 - x0 <= 0) continue;
      double fv[3], gv[3];
      bool inside = true;
      const double xm[3] = {x0, 0.5 * (x0 + x1), x1};
      // Evaluate slightly inside the interval ends (the functions are continuous, so the limit is the
      // value) to avoid ambiguity exactly on an edge.
      for (int k = 0; k < 3; ++k) {
        const double xe = k == 0 ? x0 + 1e-13 * (x1 - x0) : (k == 2 ? x1 - 1e-13 * (x1 - x0) : xm[k]);
        inside = inside && f.eval(xe, y, fv[k]) && g.eval(xe, y, gv[k]);
      }
      if (!inside) continue;
      sum += (x1 - x0) / 6.0 * (fv[0] * gv[0] + 4 * fv[1] * gv[1] + fv[2] * gv[2]);
    }
    return sum;
  };
  const double gx[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)};
  const double gw[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  double total = 0;
  for (size_t i = 0; i + 1 < ys.size(); ++i) {
    const double y0 = ys[i], y1 = ys[i + 1], h = 0.5 * (y1 - y0), c = 0.5 * (y0 + y1);
    for (int k = 0; k < 3; ++k) total += gw[k] * h * line_integral(c + h * gx[k]);
  }
  return total;
}

// The hat of vertex i on mesh m (a copy of m with values e_i).
inline PlanarPL hat(const PlanarPL& m, int i) {
  PlanarPL h = m;
  std::fill(h.values.begin(), h.values.end(), 0.0);
  h.values[i] = 1.0;
  return h;
}

}  // namespace lodglobe::testing
