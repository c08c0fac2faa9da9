// The local decomposition / reconstruction of Bonneau & Gerussi (1998), section 4 — the one place
// where the method's mathematics lives. The builder (analysis) and the refiner (synthesis) both call
// it with a LocalStencil gathered by the same code (stencil.hpp), so they compute identical matrices.
//
// Notation (codec/README.md, "The method"): local vertex 0 is the removed vertex M, 1..l its
// 1-neighbours in counter-clockwise order, l+1..k the further vertices of its K-ring in T_f.
// Fine hats phi^f_0..phi^f_k live on T_f, coarse hats phi^c_1..phi^c_k on T_c; only the hats of
// 0..l differ. With the Gram matrices
//     Gf  = (<phi^f_i, phi^f_j>)  (k+1)x(k+1),   Gc = (<phi^c_i, phi^c_j>)  k x k,
//     Ucf = (<phi^c_i, phi^f_j>)  k x (k+1),     A  = Gc^-1 Ucf,
// the analysis is  a^c = A a^f  (the L2 projection with all coefficients outside the K-ring frozen)
// and  b = B a^f  with  B^T = Gf w / sqrt(w^T Gf w),  A w = 0,  w_0 > 0;  the synthesis inverts
// [A; B] exactly.
#pragma once
#include <Eigen/Dense>
#include <array>
#include <memory>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

// Everything the local problem needs, in the 2-D coordinates of the analysis plane (the plane itself
// for planar data, the gnomonic projection about M for the sphere: see stencil.hpp).
struct LocalStencil {
  int l = 0;  // number of 1-neighbours of M (the polygon of influence has l corners)
  int k = 0;  // local vertices are 0..k
  // Coordinates: entries 0..k are the local vertices, entries k+1.. the extra vertices that only
  // appear as corners of outer triangles.
  std::vector<Vec2> xy;
  // Triangles of T_f (equally of T_c) not incident to M with at least one local corner, CCW.
  std::vector<std::array<int, 3>> outer;
  // The re-triangulated polygon of influence in T_c, corners in 1..l, CCW. (The fan of T_f is
  // implicit: (0, i, i % l + 1) for i = 1..l.)
  std::vector<std::array<int, 3>> coarse;
};

enum class AssembleStatus { ok, degenerate_triangle, singular };

class LocalOperator {
 public:
  // What the operator will be used for: analysis (analyse, removal_error2) needs the Cholesky
  // factor of Gc; synthesis (the synthesise* family, fit_value_delta, synthesis_gain) does not, and
  // a decoder skips it — about a tenth of its work per record.
  enum class Use { analysis, synthesis };

  // Computes Gf, Gc, Ucf, the null vector w and B. Fails (and must not be used) when a triangle has
  // non-positive area in the analysis plane or a matrix is singular.
  AssembleStatus assemble(const LocalStencil& stencil, Use use = Use::analysis);

  int k() const { return k_; }

  // a_f: k+1 fine coefficients (local order); a_c: k coarse coefficients for local 1..k.
  void analyse(const double* a_f, double* a_c, double& detail) const;
  // Inverse of analyse: a_f from a_c (k values) and the detail coefficient.
  void synthesise(const double* a_c, double detail, double* a_f) const;
  // The synthesis parametrized by the value of M instead of b (the stream's form, FORMAT.md): the
  // solutions of A x = a_c are x = X + t w (w_0 = 1, X_0 = 0), so x_0 - x_0(b = 0) = t - t_0 is the
  // change of M's value that the detail causes. `predicted_m` receives x_0 at b = 0; a_f is
  // synthesised with x_0 = predicted_m + value_delta.
  void synthesise_value(const double* a_c, double value_delta, double* a_f, double* predicted_m = nullptr) const;
  // The value_delta whose synthesis from a_c is closest to `target` (k+1 values) in the L2 norm of
  // the fine hats (x^T Gf x): how the encoder steers a decoder that holds approximate a_c.
  double fit_value_delta(const double* a_c, const double* target) const;
  // How much the synthesis can amplify an error in the coarse coefficients: the infinity norm of
  // the map a_c -> a_f at b = 0. Errors compound over the levels a vertex takes part in, so the
  // builder refuses removals whose synthesis would amplify strongly (see builder.cpp).
  double synthesis_gain() const;
  // ||F^f - F^c||^2 for the projection of a_f: the exact L2 error of the removal.
  double removal_error2(const double* a_f) const;

  // For tests and inspection.
  Eigen::MatrixXd gram_fine() const;  // formed from the fine triangles (the operator never needs it whole)
  const Eigen::MatrixXd& gram_coarse() const { return gc_; }
  const Eigen::MatrixXd& mixed() const { return ucf_; }
  const Eigen::VectorXd& dual_wavelet() const { return bt_; }  // B^T
  // Coefficients of the unit wavelet psi = sum_j w_j phi^f_j / ||.|| (orthogonal to the local
  // coarse hats, unit L2 norm); b = <psi, F^f>.
  // (B^T = Gf w / ||w||, so w . B^T is that norm.)
  Eigen::VectorXd wavelet() const { return w_ / w_.dot(bt_); }

 private:
  int k_ = 0;
  // Gf is used only through products with vectors (B^T = Gf w / ||w||, the removal's error), which
  // are sums over its triangles: kept as their corners and areas instead of a (k+1)^2 matrix.
  struct FineTriangle {
    std::array<int, 3> c;  // local corners; k + 1 for an extra vertex (no hat in the problem)
    double area;
  };
  std::vector<FineTriangle> fine_;
  // out = Gf x (k+1 values each).
  void gram_fine_apply(const double* x, double* out) const;
  // x (k+1 values) copied into gx_ with a zero in slot k + 1, the extra vertices' slot, so that
  // the sums over the fine triangles need no branch per corner.
  const std::vector<double>& padded(const double* x) const;
  mutable std::vector<double> gx_, gout_;
  Eigen::MatrixXd gc_, ucf_;
  Eigen::MatrixXd delta_;  // U1 - Gc on the ring block (l x l): the only place where they differ
  Eigen::VectorXd w_, bt_;
  struct Factors;  // Gc and Ucf[:, 1..k] through their shared outer block: its Cholesky, then the
                   // Schur complements (Gc's for Use::analysis only; small_dense.hpp)
  std::shared_ptr<Factors> f_;
  mutable Eigen::VectorXd t1_, t2_;
  mutable Eigen::VectorXd g_x_, g_y_, g_xi_, g_z_, g_v_, g_u_;  // synthesis_gain's scratch
  // The particular solution X = [0; U1^-1 Gc (a_c - base)] of A x = a_c - base into t2_, with
  // base = mean(a_c) (constants pass through unchanged); returns base.
  double particular_solution(const double* a_c) const;
};

// Exact integrals of products of hat functions used by the assembly; exposed for the tests, which
// check them against an independent quadrature.
namespace hat_products {
// Signed area of (a, b, c).
double signed_area(const Vec2& a, const Vec2& b, const Vec2& c);
// The mixed products over a polygon of influence: for every coarse hat a = 1..l and fine hat
// b = 0..l, out[(a - 1) * row_stride + b * col_stride] += integral over P of phi^c_a phi^f_b.
// xy[0] is M, xy[1..l] the ring (counter-clockwise); the fan triangles (M, i, i % l + 1) must have
// positive area (P is then star-shaped about M) and `coarse` (corners in 1..l, counter-clockwise)
// must tile P. Integrated exactly, without clipping (codec/README.md, "Scalar products"). Returns
// false when a piece is not finite (degenerate geometry).
bool polygon_mixed_products(const Vec2* xy, int l, const std::vector<std::array<int, 3>>& coarse, double* out,
                            int row_stride, int col_stride);
}  // namespace hat_products

}  // namespace lodglobe
