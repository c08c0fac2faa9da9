// The relative L2 error ||F_ref - F_approx|| / ||F_ref|| of an approximation mesh against the
// full-resolution reference (the y axis of the paper's Figure 7).
//
// Where the integral is taken. Over the reference triangles, with their own measure: planar area in
// the plane, the area of the flat chord triangle on the sphere (F_ref is linear on the chord
// triangle, so the reference polyhedron is its natural domain; against the sphere's own measure this
// changes weights by a smooth factor 1 + O(h^2), which is nearly the same in the numerator and the
// denominator of the ratio).
//
// The rule. Each reference triangle is split 4-to-1 (ErrorOptions::subdivision levels) and every
// piece gets the 12-point symmetric rule of Dunavant (1985) of polynomial degree 6. A quadrature
// point p is mapped onto the approximation along the ray from the origin through p (sphere) or
// vertically (plane), and F_approx there is the barycentric combination in the approximation
// triangle that the ray meets.
//
// Why it is accurate. Write e = F_ref - F_approx.
//  - Plane, piece not crossed by an approximation edge: e is linear, e^2 quadratic, the rule is exact
//    up to rounding. Most pieces are like this when the approximation is coarser than the reference.
//  - Piece crossed by an approximation edge: e^2 is continuous and piecewise quadratic, with a jump
//    of its gradient along the crossing segment. A rule exact for linear functions errs on such a
//    piece by at most ~ |jump of grad e^2| * h_p * area_p (h_p the piece's diameter), and the sum of
//    that over all crossed pieces is ~ h_p^2 * sum over approximation edges of length * |jump|. With
//    |grad F_approx jump| ~ |e| / H (H the approximation's edge length) this is a relative error in
//    ||e||^2 of order c * (h_p / H)^2 with c <~ 1e-2 (errors of both signs partly cancel). The 4-to-1
//    split halves h_p and so divides this by ~4 asymptotically. test_error_metric.cpp measures it
//    against an exact integrator: with reference/approximation spacing h/H ~ 1/4 (coarser than any
//    benchmark), the relative error of ||e|| is 2.4e-5 at the default, 1.2e-6 and 1.1e-7 with 2 and
//    3 levels of splitting. (The ratio ||e|| / ||F_ref|| carries half the relative error of ||e||^2.)
//  - Sphere: in addition, the central projection from the reference chord plane to the approximation
//    chord plane is a projective map, so F_approx pulled back onto the reference triangle is a ratio
//    of linear functions rather than linear; over a piece it is smooth (the denominator varies by
//    O(h_p * H) relative), and the degree-6 rule integrates it to far below the kink error above.
//  - ||F_ref|| itself needs no quadrature: F_ref^2 is quadratic per triangle (exact formula).
//
// Point location. A remembering stochastic visibility walk (Devillers, Pion & Teillaud 2002) in the
// approximation mesh, starting from the triangle of the previous point; reference triangles are
// visited in Morton order of their centroids so that consecutive points are close and a walk is a
// step or two. The walk terminates with probability 1 on any planar triangulation; should it still
// exceed its step budget, or stop at a boundary edge (a point outside a non-convex domain), a brute
// force search over all approximation triangles takes over (counted in ErrorStats).
//
// Orientation tests in one form for both domains: a plane position (x, y, 0) is lifted to
// (x, y, 1), a sphere position is used as is; then for an approximation triangle ABC the numbers
// w_A = (B x C) . p, w_B = (C x A) . p, w_C = (A x B) . p are the (unnormalised) barycentric
// coordinates of the point where the ray through p meets the plane of ABC (sphere), or of p itself
// (plane, where the lift makes "the ray through (x, y, 1)" the vertical projection). p is in the
// triangle's cone exactly when all three are >= 0.
#include "lodglobe/error_metric.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

namespace lodglobe {
namespace {

inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

inline Vec3 lift(Domain d, const Vec3& p) { return d == Domain::plane ? Vec3{p[0], p[1], 1.0} : p; }

double triangle_area(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = cross(Vec3{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, Vec3{c[0] - a[0], c[1] - a[1], c[2] - a[2]});
  return 0.5 * std::sqrt(dot(n, n));
}

// One quadrature point in barycentric coordinates of the reference triangle, with its weight as a
// fraction of the triangle's area (the weights sum to 1).
struct QuadPoint {
  double l0, l1, l2, w;
};

// Dunavant's degree-6 rule on the reference triangle: 3 + 3 + 6 points.
std::vector<QuadPoint> dunavant6() {
  std::vector<QuadPoint> q;
  auto orbit3 = [&](double a, double w) {
    const double b = 1.0 - 2.0 * a;
    q.push_back({b, a, a, w});
    q.push_back({a, b, a, w});
    q.push_back({a, a, b, w});
  };
  orbit3(0.249286745170910, 0.116786275726379);
  orbit3(0.063089014491502, 0.050844906370207);
  const double a = 0.053145049844817, b = 0.310352451033784, c = 1.0 - a - b, w = 0.082851075618374;
  for (const auto& p : {std::array{a, b, c}, std::array{a, c, b}, std::array{b, a, c},
                        std::array{b, c, a}, std::array{c, a, b}, std::array{c, b, a}})
    q.push_back({p[0], p[1], p[2], w});
  return q;
}

// The interior 3-point rule of degree 2: (2/3, 1/6, 1/6) and its permutations, weight 1/3 each.
std::vector<QuadPoint> interior3() {
  const double a = 2.0 / 3.0, b = 1.0 / 6.0, w = 1.0 / 3.0;
  return {{a, b, b, w}, {b, a, b, w}, {b, b, a, w}};
}

// The rule on the 4^levels pieces of the reference triangle, expressed in the parent's barycentric
// coordinates; points of one piece stay together (coherent for the walk).
std::vector<QuadPoint> subdivided_rule(int levels, ErrorOptions::Rule rule) {
  using B = std::array<double, 3>;
  std::vector<std::array<B, 3>> pieces{{B{1, 0, 0}, B{0, 1, 0}, B{0, 0, 1}}};
  auto mid = [](const B& x, const B& y) { return B{0.5 * (x[0] + y[0]), 0.5 * (x[1] + y[1]), 0.5 * (x[2] + y[2])}; };
  for (int l = 0; l < levels; ++l) {
    std::vector<std::array<B, 3>> next;
    for (const auto& t : pieces) {
      const B ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
      next.push_back({t[0], ab, ca});
      next.push_back({ab, t[1], bc});
      next.push_back({ca, bc, t[2]});
      next.push_back({ab, bc, ca});
    }
    pieces = std::move(next);
  }
  const std::vector<QuadPoint> base = rule == ErrorOptions::Rule::degree2 ? interior3() : dunavant6();
  const double scale = 1.0 / double(pieces.size());
  std::vector<QuadPoint> out;
  out.reserve(pieces.size() * base.size());
  for (const auto& t : pieces)
    for (const QuadPoint& q : base) {
      QuadPoint p{};
      p.l0 = q.l0 * t[0][0] + q.l1 * t[1][0] + q.l2 * t[2][0];
      p.l1 = q.l0 * t[0][1] + q.l1 * t[1][1] + q.l2 * t[2][1];
      p.l2 = q.l0 * t[0][2] + q.l1 * t[1][2] + q.l2 * t[2][2];
      p.w = q.w * scale;
      out.push_back(p);
    }
  return out;
}

// Spreads the low 21 bits of x so that two zero bits follow each (for a 63-bit 3-D Morton key).
uint64_t spread3(uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

void check_mesh(const ScalarMesh& m, const char* what, size_t values) {
  if (m.triangles.empty()) throw InputError(std::string("error metric: the ") + what + " mesh has no triangles");
  if (values != m.positions.size())
    throw InputError(std::string("error metric: the ") + what + " mesh has " + std::to_string(values) +
                     " values for " + std::to_string(m.positions.size()) + " vertices");
  for (const Triangle& t : m.triangles)
    for (uint32_t v : t)
      if (v >= m.positions.size())
        throw InputError(std::string("error metric: the ") + what + " mesh names vertex " + std::to_string(v) +
                         " of " + std::to_string(m.positions.size()));
}

// The approximation prepared for point location: per triangle the three edge normals (w_i = n_i . p)
// and the neighbour across the edge opposite each corner.
class Locator {
 public:
  Locator(Domain domain, const std::vector<Vec3>& positions, const std::vector<Triangle>& triangles)
      : tris_(triangles) {
    const size_t nt = triangles.size();
    normals_.resize(nt);
    for (size_t t = 0; t < nt; ++t) {
      const Vec3 a = lift(domain, positions[triangles[t][0]]);
      const Vec3 b = lift(domain, positions[triangles[t][1]]);
      const Vec3 c = lift(domain, positions[triangles[t][2]]);
      normals_[t] = {cross(b, c), cross(c, a), cross(a, b)};
    }
    // Neighbours through a vertex -> triangles table (CSR): the triangle across the edge u->v of t
    // is the one holding the directed edge v->u.
    const size_t nv = positions.size();
    std::vector<uint32_t> start(nv + 1, 0);
    for (const Triangle& t : triangles)
      for (uint32_t v : t) ++start[v + 1];
    for (size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
    std::vector<uint32_t> incident(start[nv]);
    {
      std::vector<uint32_t> cursor(start.begin(), start.end() - 1);
      for (size_t t = 0; t < nt; ++t)
        for (uint32_t v : triangles[t]) incident[cursor[v]++] = uint32_t(t);
    }
    neighbour_.assign(nt * 3, -1);
    for (size_t t = 0; t < nt; ++t)
      for (int i = 0; i < 3; ++i) {
        const uint32_t u = triangles[t][(i + 1) % 3], v = triangles[t][(i + 2) % 3];
        for (uint32_t k = start[v]; k < start[v + 1]; ++k) {
          const Triangle& g = triangles[incident[k]];
          const int r = g[0] == v ? 0 : (g[1] == v ? 1 : 2);
          if (g[(r + 1) % 3] == u) {
            neighbour_[t * 3 + i] = int32_t(incident[k]);
            break;
          }
        }
      }
    step_limit_ = 64 + size_t(8 * std::sqrt(double(nt)));
  }

  // Finds the triangle whose cone holds p (lifted), starting at `t`; fills the barycentric
  // coordinates (clamped to the triangle when p lies outside every triangle).
  uint32_t locate(const Vec3& p, uint32_t t, double lambda[3], ErrorStats& stats) {
    int came_from = -1;
    for (size_t step = 0; step < step_limit_; ++step) {
      const auto& n = normals_[t];
      const double w[3] = {dot(n[0], p), dot(n[1], p), dot(n[2], p)};
      const double s = w[0] + w[1] + w[2];
      const double tol = -1e-12 * std::abs(s);
      // Test the edges starting from a pseudo-random one (what makes the walk terminate on any
      // triangulation); never go back through the edge just crossed.
      const int e0 = int(next_random() % 3);
      int cross_edge = -1;
      bool outside_an_edge = false;
      for (int k = 0; k < 3; ++k) {
        const int e = (e0 + k) % 3;
        // A triangle facing away from p (s <= 0, only on the sphere) is left by any negative edge.
        if (s > 0 ? w[e] >= tol : w[e] >= 0) continue;
        outside_an_edge = true;
        const int32_t nb = neighbour_[t * 3 + e];
        if (nb < 0 || nb == came_from) continue;  // the boundary, or back where we came from
        cross_edge = e;
        break;
      }
      if (cross_edge < 0) {
        if (!outside_an_edge) {
          barycentric(w, s, lambda);
          return t;
        }
        break;  // against the boundary of the domain: search everything
      }
      came_from = int(t);
      t = uint32_t(neighbour_[t * 3 + cross_edge]);
      ++stats.walk_steps;
    }
    ++stats.fallbacks;
    return brute_force(p, lambda, stats);
  }

  const Triangle& triangle(uint32_t t) const { return tris_[t]; }

 private:
  static void barycentric(const double w[3], double s, double lambda[3]) {
    if (w[0] >= 0 && w[1] >= 0 && w[2] >= 0) {
      for (int i = 0; i < 3; ++i) lambda[i] = w[i] / s;
      return;
    }
    // Within the tolerance of an edge, or outside the domain: the nearest point of the triangle
    // in barycentric terms.
    double c[3], cs = 0;
    for (int i = 0; i < 3; ++i) cs += (c[i] = std::max(w[i], 0.0));
    for (int i = 0; i < 3; ++i) lambda[i] = cs > 0 ? c[i] / cs : 1.0 / 3.0;
  }

  uint32_t brute_force(const Vec3& p, double lambda[3], ErrorStats& stats) const {
    uint32_t best = 0;
    double best_score = -INFINITY, bw[3] = {1, 1, 1}, bs = 3;
    for (size_t t = 0; t < normals_.size(); ++t) {
      const auto& n = normals_[t];
      const double w[3] = {dot(n[0], p), dot(n[1], p), dot(n[2], p)};
      const double s = w[0] + w[1] + w[2];
      if (!(s > 0)) continue;
      const double score = std::min({w[0], w[1], w[2]}) / s;
      if (score > best_score) {
        best_score = score;
        best = uint32_t(t);
        bw[0] = w[0], bw[1] = w[1], bw[2] = w[2];
        bs = s;
      }
    }
    if (best_score < -1e-9) ++stats.outside;
    barycentric(bw, bs, lambda);
    return best;
  }

  uint64_t next_random() {
    rng_ ^= rng_ << 13;
    rng_ ^= rng_ >> 7;
    rng_ ^= rng_ << 17;
    return rng_;
  }

  const std::vector<Triangle>& tris_;
  std::vector<std::array<Vec3, 3>> normals_;
  std::vector<int32_t> neighbour_;
  size_t step_limit_ = 0;
  uint64_t rng_ = 0x9e3779b97f4a7c15ULL;  // fixed seed: the result is deterministic
};

}  // namespace

double l2_norm(const ScalarMesh& mesh) {
  check_mesh(mesh, "input", mesh.values.size());
  double sum = 0;
  for (const Triangle& t : mesh.triangles) {
    const double a = mesh.values[t[0]], b = mesh.values[t[1]], c = mesh.values[t[2]];
    const double area = triangle_area(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
    sum += area / 6.0 * (a * a + b * b + c * c + a * b + b * c + c * a);
  }
  return std::sqrt(sum);
}

L2ErrorMeter::L2ErrorMeter(const ScalarMesh& reference, ErrorOptions options)
    : ref_(reference), options_(options) {
  check_mesh(reference, "reference", reference.values.size());
  if (options_.subdivision < 0 || options_.subdivision > 5)
    throw InputError("error metric: subdivision " + std::to_string(options_.subdivision) + " is outside 0..5");
  for (const QuadPoint& q : subdivided_rule(options_.subdivision, options_.rule)) rule_.push_back({q.l0, q.l1, q.l2, q.w});
  if (options_.has_data) {
    // The region with data, point by point; both norms are the quadrature's over it.
    const size_t q = rule_.size();
    counts_.assign(reference.triangles.size() * q, 0);
    double sum = 0;
    for (size_t f = 0; f < reference.triangles.size(); ++f) {
      const Triangle& t = reference.triangles[f];
      const Vec3 &a = reference.positions[t[0]], &b = reference.positions[t[1]], &c = reference.positions[t[2]];
      const double fa = reference.values[t[0]], fb = reference.values[t[1]], fc = reference.values[t[2]];
      const double area = triangle_area(a, b, c);
      double tri = 0, tri_area = 0;
      for (size_t k = 0; k < q; ++k) {
        const auto& [l0, l1, l2, weight] = rule_[k];
        const Vec3 p{l0 * a[0] + l1 * b[0] + l2 * c[0], l0 * a[1] + l1 * b[1] + l2 * c[1], l0 * a[2] + l1 * b[2] + l2 * c[2]};
        if (!options_.has_data(p)) continue;
        counts_[f * q + k] = 1;
        const double fr = l0 * fa + l1 * fb + l2 * fc;
        tri += weight * fr * fr;
        tri_area += weight;
      }
      sum += area * tri;
      area_ += area * tri_area;
    }
    reference_norm_ = std::sqrt(sum);
    if (!(reference_norm_ > 0))
      throw InputError("error metric: the reference field is zero where it has data; the relative error is undefined");
  } else {
    reference_norm_ = l2_norm(reference);
    if (!(reference_norm_ > 0)) throw InputError("error metric: the reference field is zero; the relative error is undefined");
    for (const Triangle& t : reference.triangles)
      area_ += triangle_area(reference.positions[t[0]], reference.positions[t[1]], reference.positions[t[2]]);
  }

  // Morton order of the centroids within the bounding box.
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (const Vec3& p : reference.positions)
    for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], p[i]), hi[i] = std::max(hi[i], p[i]);
  std::vector<std::pair<uint64_t, uint32_t>> keys(reference.triangles.size());
  for (size_t f = 0; f < keys.size(); ++f) {
    const Triangle& t = reference.triangles[f];
    uint64_t key = 0;
    for (int i = 0; i < 3; ++i) {
      const double c = (reference.positions[t[0]][i] + reference.positions[t[1]][i] + reference.positions[t[2]][i]) / 3.0;
      const double span = hi[i] - lo[i];
      const double u = span > 0 ? (c - lo[i]) / span : 0.0;
      key |= spread3(uint64_t(std::clamp(u, 0.0, 1.0) * double(0x1fffff))) << i;
    }
    keys[f] = {key, uint32_t(f)};
  }
  std::sort(keys.begin(), keys.end());
  order_.resize(keys.size());
  for (size_t f = 0; f < keys.size(); ++f) order_[f] = keys[f].second;
}

std::vector<double> L2ErrorMeter::relative_errors(const std::vector<Vec3>& positions,
                                                  const std::vector<Triangle>& triangles,
                                                  std::span<const std::vector<double>> value_sets,
                                                  std::vector<double>* absolute,
                                                  ErrorStats* stats_out) const {
  if (triangles.empty()) throw InputError("error metric: the approximation mesh has no triangles");
  for (const Triangle& t : triangles)
    for (uint32_t v : t)
      if (v >= positions.size()) throw InputError("error metric: an approximation triangle names a missing vertex");
  for (const auto& vs : value_sets)
    if (vs.size() != positions.size())
      throw InputError("error metric: a value set has " + std::to_string(vs.size()) + " values for " +
                       std::to_string(positions.size()) + " approximation vertices");

  const Domain domain = ref_.domain;
  Locator loc(domain, positions, triangles);

  const size_t sets = value_sets.size();
  std::vector<double> sum(sets, 0.0), comp(sets, 0.0), tri_sum(sets);
  ErrorStats stats;
  uint32_t current = 0;
  for (uint32_t f : order_) {
    const Triangle& rt = ref_.triangles[f];
    const Vec3 &a = ref_.positions[rt[0]], &b = ref_.positions[rt[1]], &c = ref_.positions[rt[2]];
    const double fa = ref_.values[rt[0]], fb = ref_.values[rt[1]], fc = ref_.values[rt[2]];
    const double area = triangle_area(a, b, c);
    std::fill(tri_sum.begin(), tri_sum.end(), 0.0);
    const uint8_t* counts = counts_.empty() ? nullptr : &counts_[size_t(f) * rule_.size()];
    for (size_t q = 0; q < rule_.size(); ++q) {
      if (counts && !counts[q]) continue;
      ++stats.points;
      const auto& [l0, l1, l2, weight] = rule_[q];
      const Vec3 p = lift(domain, Vec3{l0 * a[0] + l1 * b[0] + l2 * c[0], l0 * a[1] + l1 * b[1] + l2 * c[1],
                                       l0 * a[2] + l1 * b[2] + l2 * c[2]});
      const double fr = l0 * fa + l1 * fb + l2 * fc;
      double lambda[3];
      current = loc.locate(p, current, lambda, stats);
      const Triangle& at = loc.triangle(current);
      for (size_t k = 0; k < sets; ++k) {
        const std::vector<double>& v = value_sets[k];
        const double e = fr - (lambda[0] * v[at[0]] + lambda[1] * v[at[1]] + lambda[2] * v[at[2]]);
        tri_sum[k] += weight * e * e;
      }
    }
    // Neumaier summation over ~10^6 triangles keeps the total at full precision.
    for (size_t k = 0; k < sets; ++k) {
      const double x = area * tri_sum[k], t = sum[k] + x;
      comp[k] += std::abs(sum[k]) >= std::abs(x) ? (sum[k] - t) + x : (x - t) + sum[k];
      sum[k] = t;
    }
  }
  std::vector<double> rel(sets);
  if (absolute) absolute->resize(sets);
  for (size_t k = 0; k < sets; ++k) {
    const double abs_err = std::sqrt(std::max(0.0, sum[k] + comp[k]));
    if (absolute) (*absolute)[k] = abs_err;
    rel[k] = abs_err / reference_norm_;
  }
  if (stats_out) *stats_out = stats;
  return rel;
}

double L2ErrorMeter::relative_error(const ScalarMesh& approx, ErrorStats* stats) const {
  if (approx.domain != ref_.domain) throw InputError("error metric: the approximation's domain differs from the reference's");
  const std::vector<double>* v = &approx.values;
  return relative_errors(approx.positions, approx.triangles, std::span(v, 1), nullptr, stats)[0];
}

double relative_l2_error(const ScalarMesh& reference, const ScalarMesh& approx, const ErrorOptions& options) {
  return L2ErrorMeter(reference, options).relative_error(approx);
}

double relative_l2_error_values(const ScalarMesh& reference, const ScalarMesh& approx,
                                std::span<const double> approx_values, const ErrorOptions& options) {
  if (approx.domain != reference.domain) throw InputError("error metric: the approximation's domain differs from the reference's");
  const std::vector<double> values(approx_values.begin(), approx_values.end());
  return L2ErrorMeter(reference, options).relative_errors(approx.positions, approx.triangles, std::span(&values, 1))[0];
}

}  // namespace lodglobe
