// The relative L2 error of an approximation against the full-resolution input, as in the paper's
// Figure 7: ||F_ref - F_approx|| / ||F_ref||, both functions piecewise linear, integrated over the
// domain of the reference mesh.
//
// F_ref is linear on each reference triangle (a flat chord triangle on the sphere); F_approx is
// linear on each approximation triangle, which in general cuts across many reference triangles.
// The integral is taken over the reference triangles: each is split 4-to-1 (more with
// ErrorOptions::subdivision) and every piece gets the 12-point symmetric Dunavant rule of degree 6.
// At a quadrature point p, F_approx is evaluated in the approximation triangle that p projects into
// (central projection through the origin on the sphere, vertical projection in the plane), found by
// a walk in the approximation mesh. Why this is accurate, and what error remains, is written at the
// top of error_metric.cpp; in short: exact wherever no approximation edge crosses the piece (plane);
// the kinks of F_approx along approximation edges leave a relative error of order 1e-2 * (h/H)^2
// (h, H the reference and approximation edge lengths), measured at 2.4e-5 for h/H = 1/4.
#pragma once
#include <array>
#include <cstddef>
#include <functional>
#include <span>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

struct ErrorOptions {
  // Each reference triangle is split into 4^subdivision pieces before the rule is applied (0..5).
  // 1 is the default; tests use more to show convergence.
  int subdivision = 1;
  // The rule on each piece: Dunavant's 12 points of degree 6, or 3 interior points of degree 2.
  // Where no approximation edge crosses a piece, e^2 is quadratic in the plane and nearly so on the
  // sphere, and both are exact; on the crossed pieces (the kinks of F_approx) the degree-2 rule errs
  // more: in the plane with h/H ~ 1/4, 1.4e-4 relative against 2.4e-5 at one split; on a sphere
  // hierarchy's approximations both stay within 1e-3 of a three-times-split degree-6 measurement
  // (test_error_metric.cpp). At a quarter of the points, for error curves that are drawn.
  enum class Rule { degree6, degree2 };
  Rule rule = Rule::degree6;
  // Where the field is data (null: everywhere): both norms are then integrated over that region
  // only, each quadrature point counting when has_data(point) (sphere: a point of the chord
  // triangle, on the ray through its place on the sphere). For a grid's missing cells, which the
  // input fills from their neighbours (ValidityMask): their error is not the approximation's.
  // With it the reference norm is the quadrature's too instead of exact.
  std::function<bool(const Vec3&)> has_data = nullptr;
};

struct ErrorStats {
  size_t points = 0;          // quadrature points evaluated
  size_t walk_steps = 0;      // triangle-to-triangle moves of the point location
  size_t fallbacks = 0;       // walks that gave up and fell back to a brute-force search
  size_t outside = 0;         // points covered by no approximation triangle (clamped to the nearest)
};

// Prepares a reference mesh once (a spatially coherent order of its triangles) so that many
// approximations can be measured against it. Holds a reference to `reference`, which must outlive
// the meter.
class L2ErrorMeter {
 public:
  explicit L2ErrorMeter(const ScalarMesh& reference, ErrorOptions options = {});

  // ||F_ref||, exact (F_ref^2 is quadratic on each flat triangle).
  double reference_norm() const { return reference_norm_; }
  // The measure of the domain: the total area of the reference triangles (chord area on the
  // sphere, so slightly less than 4 pi for a unit icosphere).
  double area() const { return area_; }

  // ||F_ref - F_approx|| / ||F_ref|| for every value set in `value_sets` (each one value per
  // approximation vertex) on the one approximation geometry `positions` / `triangles`: the point
  // location is done once and shared, which halves the cost of comparing the L2 method with
  // sub-sampling on the same mesh. `absolute` (optional) receives ||F_ref - F_approx|| per set.
  std::vector<double> relative_errors(const std::vector<Vec3>& positions,
                                      const std::vector<Triangle>& triangles,
                                      std::span<const std::vector<double>> value_sets,
                                      std::vector<double>* absolute = nullptr,
                                      ErrorStats* stats = nullptr) const;

  double relative_error(const ScalarMesh& approx, ErrorStats* stats = nullptr) const;

 private:
  const ScalarMesh& ref_;  // must outlive the meter
  ErrorOptions options_;
  std::vector<uint32_t> order_;  // reference triangles in Morton order of their centroids
  std::vector<std::array<double, 4>> rule_;  // quadrature points: barycentric l0, l1, l2, weight
  // With ErrorOptions::has_data: whether quadrature point q of reference triangle f counts, at
  // f * rule_.size() + q (empty without a mask: every point counts).
  std::vector<uint8_t> counts_;
  double reference_norm_ = 0, area_ = 0;
};

// ||F_ref - F_approx|| / ||F_ref||; `reference` is the full-resolution input T_n, `approx` any
// triangulation of the same domain (typically T_N, whose vertices are a subset of T_n's). Throws
// InputError when the domains differ, a mesh is empty or ||F_ref|| = 0.
double relative_l2_error(const ScalarMesh& reference, const ScalarMesh& approx,
                         const ErrorOptions& options = {});

// The same with `approx_values` in place of approx.values (e.g. sub-sampled values on the
// reconstruction's geometry).
double relative_l2_error_values(const ScalarMesh& reference, const ScalarMesh& approx,
                                std::span<const double> approx_values,
                                const ErrorOptions& options = {});

// ||F|| for the piecewise-linear function of a mesh, exact: per triangle of area S (chord area on
// the sphere) S/6 * (a^2 + b^2 + c^2 + ab + bc + ca).
double l2_norm(const ScalarMesh& mesh);

}  // namespace lodglobe
