#include "lodglobe/local_analysis.hpp"

#include <algorithm>
#include <cmath>

#include "lodglobe/retriangulate.hpp"  // kMaxRingSize
#include "small_dense.hpp"

namespace lodglobe {

namespace hat_products {

double signed_area(const Vec2& a, const Vec2& b, const Vec2& c) {
  return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

// The polygon P, seen from M (the origin below), is the union of the wedges W_j between the rays
// through ring vertices j and j + 1, and W_j ∩ P is fan triangle j. A coarse triangle T is cut by
// the rays into the pieces T ∩ W_j, on each of which both hats are linear. Instead of clipping
// them out, integrate over cones from M: for any polygon Q and polynomial f,
//     ∫_Q f = Σ over the edges [p, q] of Q (counter-clockwise) of ∫ f over the signed triangle (M, p, q),
// and the edges of T ∩ W_j that lie on the rays add nothing (their triangle with M is flat). So
// each edge x -> y of T is split where it crosses the rays, and each part [p, q] in wedge j adds
// the signed triangle (M, p, q), on which phi^c (linear on all of it, extended beyond T where M lies
// outside T) and phi^f (linear on W_j) are integrated exactly:
//     ∫_(M,p,q) f g = S/12 (Σ_v f_v g_v + Σ_v f_v Σ_v g_v),  S signed.
// The corner values are known without barycentric coordinates: along the edge the coarse hats
// interpolate between x and y (the third is 0), along a ray the fine hats between M and the ring
// vertex, and at M the coarse hats take M's barycentric coordinates in T (once per triangle).
// Seen from M an edge with M on its left sweeps counter-clockwise across the rays x+1 .. y-1 (P is
// star-shaped about M: its fan triangles are positive), one with M on its right clockwise across
// y+1 .. x-1 (negative pieces); one through M adds nothing.
bool polygon_mixed_products(const Vec2* xy, int l, const std::vector<std::array<int, 3>>& coarse, double* out,
                            int row_stride, int col_stride) {
  if (l < 3 || l > kMaxRingSize) return false;
  auto cross = [](const Vec2& u, const Vec2& v) { return u[0] * v[1] - u[1] * v[0]; };
  std::array<Vec2, kMaxRingSize + 1> r;  // ring relative to M, 1-based
  std::array<double, kMaxRingSize + 1> fan2;  // twice the area of fan triangle j
  for (int i = 1; i <= l; ++i) r[i] = Vec2{xy[i][0] - xy[0][0], xy[i][1] - xy[0][1]};
  for (int i = 1; i <= l; ++i) fan2[i] = cross(r[i], r[i % l + 1]);
  const auto next = [l](int j) { return j % l + 1; };
  const auto prev = [l](int j) { return j == 1 ? l : j - 1; };
  bool finite = true;
  for (const auto& t : coarse) {
    const double t2 = cross(Vec2{r[t[1]][0] - r[t[0]][0], r[t[1]][1] - r[t[0]][1]},
                            Vec2{r[t[2]][0] - r[t[0]][0], r[t[2]][1] - r[t[0]][1]});
    double at_m[3];  // the coarse hats at M: its barycentric coordinates in t
    for (int c = 0; c < 3; ++c) at_m[c] = cross(r[t[(c + 1) % 3]], r[t[(c + 2) % 3]]) / t2;
    for (int e = 0; e < 3; ++e) {
      const int x = t[e], y = t[(e + 1) % 3];
      const Vec2& rx = r[x];
      const Vec2 d{r[y][0] - rx[0], r[y][1] - rx[1]};
      const double side = cross(rx, r[y]);  // > 0: M on the left of x -> y
      if (side == 0) continue;
      // Coarse hat values along the part: corner e (x) = 1 - u, corner e+1 (y) = u, corner e+2 = 0.
      // Fine hat values: at the part's ends, the ray parameters s_from, s_to (ring vertex = 1).
      double u_from = 0, s_from = 1;
      for (int j = x; j != y;) {
        const int ray_to = side > 0 ? next(j) : prev(j);  // the ray the part ends on
        const int wedge = side > 0 ? j : ray_to;          // the fan triangle it lies in
        double u_to = 1, s_to = 1;
        if (ray_to != y) {
          const double den = cross(r[ray_to], d);
          u_to = cross(rx, r[ray_to]) / den;
          s_to = side / den;
        }
        // Corners of the piece: M, p (on ray j, parameter s_from), q (on ray_to, s_to).
        const double s2 = s_from * s_to * (side > 0 ? fan2[wedge] : -fan2[wedge]);
        const double w = s2 / 24.0;  // S/12 with S = s2/2
        // Coarse hats (corners e, e+1, e+2 of t) at (M, p, q): (m_a, cp_a, cq_a), with cp = cq = 0
        // for e+2; fine hats (M, ray j, ray_to): (1, 1 - s_from, 1 - s_to), (0, s_from, 0),
        // (0, 0, s_to). The products written out: most corner values are 0 or 1.
        const double fm_p = 1 - s_from, fm_q = 1 - s_to;
        const double sum_fm = 1 + fm_p + fm_q;
        const double cp[2] = {1 - u_from, u_from}, cq[2] = {1 - u_to, u_to};
        double* col_m = out;
        double* col_p = out + j * col_stride;
        double* col_q = out + ray_to * col_stride;
        for (int a = 0; a < 2; ++a) {
          const double ma = at_m[(e + a) % 3];
          const double sc = ma + cp[a] + cq[a];
          const int row = (t[(e + a) % 3] - 1) * row_stride;
          col_m[row] += w * (ma + cp[a] * fm_p + cq[a] * fm_q + sc * sum_fm);
          col_p[row] += w * (cp[a] * s_from + sc * s_from);
          col_q[row] += w * (cq[a] * s_to + sc * s_to);
        }
        {  // the corner opposite the edge: 0 at p and q
          const double ma = at_m[(e + 2) % 3];
          const int row = (t[(e + 2) % 3] - 1) * row_stride;
          col_m[row] += w * (ma + ma * sum_fm);
          col_p[row] += w * (ma * s_from);
          col_q[row] += w * (ma * s_to);
        }
        finite = finite && std::isfinite(w) && std::isfinite(u_to);
        u_from = u_to;
        s_from = s_to;
        j = ray_to;
      }
    }
  }
  return finite;
}

}  // namespace hat_products

// Gc and U1 = Ucf[:, 1..k] agree outside the ring's rows and columns (see assemble), so they are
// factored through their shared border: Schur complements of l x l only (small_dense.hpp).
struct LocalOperator::Factors {
  dense::SharedBorder border;  // the outer block of Gc and U1, eliminated once
  dense::Cholesky gc;          // Gc's Schur complement (Use::analysis)
  dense::LU u1;                // U1's Schur complement
  // x = Gc^-1 x, in place.
  void gc_solve(double* x) const {
    border.solve(x, x, [this](double* r, double* xr) {
      gc.solve_in_place(r);
      for (int i = 0; i < border.l(); ++i) xr[i] = r[i];
    });
  }
  // x = U1^-1 b for a b that is zero outside the ring's rows (only b[0..l) is read): the null
  // vector's right-hand side -Ucf[:, 0] (the fine hat of M meets only the ring's coarse hats) and
  // the [D d_r; 0] of the synthesis are.
  void u1_solve(const double* b, double* x) const {
    border.solve_ring(b, x, [this](const double* r, double* xr) { u1.solve(r, xr); });
  }
  void u1_solve_transpose(const double* b, double* x) const {
    border.solve(b, x, [this](const double* r, double* xr) { u1.solve_transpose(r, xr); });
  }
};

namespace {
// Adds the Gram contributions of one triangle with corners (p, q, r) to the matrix restricted to
// local indices [first, last]: S/6 on the diagonal, S/12 off it. `offset` shifts row/column.
template <class Matrix>
void add_gram(Matrix& g, const int c[3], double s, int first, int last, int offset) {
  for (int a = 0; a < 3; ++a) {
    if (c[a] < first || c[a] > last) continue;
    for (int b = 0; b < 3; ++b) {
      if (c[b] < first || c[b] > last) continue;
      g(c[a] - offset, c[b] - offset) += (a == b) ? s / 6.0 : s / 12.0;
    }
  }
}
}  // namespace

AssembleStatus LocalOperator::assemble(const LocalStencil& st, Use use) {
  using hat_products::signed_area;
  const int k = st.k, l = st.l;
  k_ = k;
  const auto& xy = st.xy;

  // Outer triangles are the same in T_f and T_c: their Gram block (rows and columns 1..k) starts
  // both Gc and Ucf[:, 1..k].
  fine_.clear();
  gc_.setZero(k, k);
  for (const auto& t : st.outer) {
    const double s = signed_area(xy[t[0]], xy[t[1]], xy[t[2]]);
    if (!(s > 0)) return AssembleStatus::degenerate_triangle;
    fine_.push_back({{std::min(t[0], k + 1), std::min(t[1], k + 1), std::min(t[2], k + 1)}, s});
    add_gram(gc_, t.data(), s, 1, k, 1);
  }
  // Mixed products: outside the polygon of influence phi^c_i = phi^f_i, so the outer part carries
  // over; inside it, the exact integrals over the pieces fan triangle ∩ coarse triangle.
  ucf_.resize(k, k + 1);
  ucf_.col(0).setZero();
  ucf_.rightCols(k) = gc_;
  // Coarse Gram = outer part + coarse triangles of the polygon of influence.
  for (const auto& t : st.coarse) {
    const double s = signed_area(xy[t[0]], xy[t[1]], xy[t[2]]);
    if (!(s > 0)) return AssembleStatus::degenerate_triangle;
    add_gram(gc_, t.data(), s, 1, k, 1);
  }
  for (int i = 1; i <= l; ++i) {
    const std::array<int, 3> f{0, i, i % l + 1};
    const double s = signed_area(xy[f[0]], xy[f[1]], xy[f[2]]);
    if (!(s > 0)) return AssembleStatus::degenerate_triangle;
    fine_.push_back({f, s});
  }
  if (!hat_products::polygon_mixed_products(xy.data(), l, st.coarse, ucf_.data(), 1, int(ucf_.outerStride())))
    return AssembleStatus::degenerate_triangle;

  if (!f_) f_ = std::make_shared<Factors>();
  // Gc and U1 share their rows and columns l+1..k (0-based l..k-1): the outer Gram matrix, where
  // the coarse and the fine hats are the same functions.
  if (!f_->border.compute(gc_, l)) return AssembleStatus::singular;
  if (use == Use::analysis && !f_->gc.compute(f_->border.schur(gc_))) return AssembleStatus::singular;

  // w spans ker A = ker Ucf (Gc is invertible). Normalised by w_0 = 1 (so encoder and decoder agree
  // on its sign): the remaining k entries solve  Ucf[:, 1..k] w' = -Ucf[:, 0].  That block holds the
  // products of the coarse hats with the fine hats of the same vertices — close to the coarse mass
  // matrix, hence well conditioned; w_0 = 0 would mean the fine hat of M were not needed at all.
  if (!f_->u1.compute(f_->border.schur(ucf_.rightCols(k)))) return AssembleStatus::singular;
  delta_ = ucf_.block(0, 1, l, l) - gc_.topLeftCorner(l, l);
  w_.resize(k + 1);
  w_(0) = 1.0;
  {
    const Eigen::VectorXd rhs = -ucf_.col(0);
    f_->u1_solve(rhs.data(), w_.data() + 1);
  }
  if (!w_.allFinite()) return AssembleStatus::singular;
  bt_.resize(k + 1);
  gram_fine_apply(w_.data(), bt_.data());
  const double norm2 = w_.dot(bt_);
  if (!(norm2 > 0)) return AssembleStatus::singular;
  bt_ /= std::sqrt(norm2);
  return AssembleStatus::ok;
}

const std::vector<double>& LocalOperator::padded(const double* x) const {
  gx_.assign(x, x + k_ + 1);
  gx_.push_back(0.0);
  return gx_;
}

void LocalOperator::gram_fine_apply(const double* x, double* out) const {
  const int k = k_;
  // Extra vertices share slot k + 1, which holds 0 and whose sums are dropped.
  const std::vector<double>& px = padded(x);
  gout_.assign(size_t(k) + 2, 0.0);
  // (Gf x)_a = sum over the triangles at a of S/6 x_a + S/12 sum_(b != a) x_b = S/12 (x_a + sum_b x_b).
  for (const FineTriangle& t : fine_) {
    const double x0 = px[t.c[0]], x1 = px[t.c[1]], x2 = px[t.c[2]];
    const double sum = x0 + x1 + x2, w = t.area / 12.0;
    gout_[t.c[0]] += w * (x0 + sum);
    gout_[t.c[1]] += w * (x1 + sum);
    gout_[t.c[2]] += w * (x2 + sum);
  }
  for (int i = 0; i <= k; ++i) out[i] = gout_[i];
}

Eigen::MatrixXd LocalOperator::gram_fine() const {
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(k_ + 1, k_ + 1);
  for (const FineTriangle& t : fine_) add_gram(g, t.c.data(), t.area, 0, k_, 0);
  return g;
}

void LocalOperator::analyse(const double* a_f, double* a_c, double& detail) const {
  const int k = k_;
  Eigen::Map<const Eigen::VectorXd> af(a_f, k + 1);
  Eigen::Map<Eigen::VectorXd> ac(a_c, k);
  // Constants are reproduced exactly by the projection (A 1 = 1, B 1 = 0); working on a_f - a_f[0]
  // keeps rounding relative to the local variation instead of the absolute level (sea floor at
  // -5000 m would otherwise cost digits).
  const double base = a_f[0];
  const Eigen::VectorXd d = af.array() - base;
  ac = ucf_ * d;
  f_->gc_solve(ac.data());
  ac.array() += base;
  detail = bt_.dot(d);
}

double LocalOperator::particular_solution(const double* a_c) const {
  const int k = k_;
  Eigen::Map<const Eigen::VectorXd> ac(a_c, k);
  const double base = ac.sum() / k;
  // U1^-1 Gc d = d - U1^-1 [D d_r; 0] (D = U1 - Gc, non-zero on the ring block only): a solve and
  // an l x l product instead of a solve and a k x k product.
  t2_.resize(k + 1);
  t2_(0) = 0;
  t2_.tail(k) = ac.array() - base;
  t1_.setZero(k);
  const int l = int(delta_.rows());
  t1_.head(l).noalias() = delta_ * t2_.segment(1, l);
  f_->u1_solve(t1_.data(), t1_.data());
  t2_.tail(k) -= t1_;
  return base;
}

void LocalOperator::synthesise(const double* a_c, double detail, double* a_f) const {
  Eigen::Map<Eigen::VectorXd> af(a_f, k_ + 1);
  // Every solution of A x = a_c is x = X + t w with X = [0; U1^-1 Gc a_c] (U1 = Ucf[:, 1..k], so
  // Ucf X = Gc a_c); the detail fixes t through B x = b. Constants pass through unchanged, so work
  // relative to the mean of a_c.
  const double base = particular_solution(a_c);
  const double t = (detail - bt_.dot(t2_)) / bt_.dot(w_);
  af = t2_ + t * w_;
  af.array() += base;
}

void LocalOperator::synthesise_value(const double* a_c, double value_delta, double* a_f,
                                     double* predicted_m) const {
  Eigen::Map<Eigen::VectorXd> af(a_f, k_ + 1);
  const double base = particular_solution(a_c);
  const double t0 = -bt_.dot(t2_) / bt_.dot(w_);  // t at b = 0
  if (predicted_m) *predicted_m = t0 + base;
  af = t2_ + (t0 + value_delta) * w_;
  af.array() += base;
}

double LocalOperator::fit_value_delta(const double* a_c, const double* target) const {
  Eigen::Map<const Eigen::VectorXd> f(target, k_ + 1);
  const double base = particular_solution(a_c);
  const double t0 = -bt_.dot(t2_) / bt_.dot(w_);
  // min_t ||X + t w + base - f||_Gf:  t = w^T Gf (f - base - X) / (w^T Gf w); Gf w = bt ||w||.
  const Eigen::VectorXd r = (f.array() - base).matrix() - t2_;
  const double t = bt_.dot(r) / bt_.dot(w_);
  return t - t0;
}

double LocalOperator::synthesis_gain() const {
  // The map a_c -> a_f at b = 0 is Z = (I - w B / (B w)) X, X = [0; U1^-1 Gc] (see synthesise).
  // ||Z||_inf = ||Z^T||_1 is estimated with Hager's method (a few products with Z and Z^T, each one
  // small solve) instead of forming Z with k solves: it returns a lower bound that is almost always
  // exact, which is what a guard needs at a quarter of the cost.
  const int k = k_;
  const double bw = bt_.dot(w_);
  // Scratch kept in the operator: the estimate runs once per removal the builder considers.
  Eigen::VectorXd &x = g_x_, &y = g_y_, &xi = g_xi_, &z = g_z_, &v = g_v_, &u = g_u_;
  x.setConstant(k + 1, 1.0 / (k + 1));
  y.resize(k), xi.resize(k), z.resize(k + 1), v.resize(k), u.resize(k + 1);
  // With D = U1 - Gc (the ring block only): U1^-1 Gc = I - U1^-1 D and Gc U1^-T = I - D^T U1^-T,
  // so each product is one solve and an l x l product.
  const int l = int(delta_.rows());
  auto apply_zt = [&](const Eigen::VectorXd& in, Eigen::VectorXd& out) {  // out = Z^T in
    u = in - bt_ * (w_.dot(in) / bw);
    f_->u1_solve_transpose(u.data() + 1, v.data());
    out = u.tail(k);
    out.head(l).noalias() -= delta_.transpose() * v.head(l);
  };
  auto apply_z = [&](const Eigen::VectorXd& in, Eigen::VectorXd& out) {  // out = Z in
    t1_.setZero(k);
    t1_.head(l).noalias() = delta_ * in.head(l);
    f_->u1_solve(t1_.data(), t1_.data());
    out(0) = 0;
    out.tail(k) = in - t1_;
    out -= w_ * (bt_.dot(out) / bw);
  };
  // Each ||Z^T x||_1 with ||x||_1 = 1 is a lower bound: keep the largest seen. At least two rounds:
  // the first starts from the uniform x, and when Z^T x has one sign everywhere the next z is
  // Z 1 = 1 (constants pass through), which meets the stopping test exactly whatever Z is — the
  // estimate would stop at 1, or not, by rounding. The second round starts from a unit vector.
  double estimate = 0;
  for (int iter = 0; iter < 5; ++iter) {
    apply_zt(x, y);
    estimate = std::max(estimate, y.cwiseAbs().sum());
    for (int i = 0; i < k; ++i) xi(i) = y(i) >= 0 ? 1.0 : -1.0;
    apply_z(xi, z);
    Eigen::Index j;
    const double zmax = z.cwiseAbs().maxCoeff(&j);
    if (iter > 0 && zmax <= z.dot(x)) break;
    x.setZero();
    x(j) = 1.0;
  }
  return estimate;
}

double LocalOperator::removal_error2(const double* a_f) const {
  const int k = k_;
  Eigen::Map<const Eigen::VectorXd> af(a_f, k + 1);
  const Eigen::VectorXd d = af.array() - a_f[0];
  const Eigen::VectorXd ucf_d = ucf_ * d;
  Eigen::VectorXd dc = ucf_d;
  f_->gc_solve(dc.data());
  // ||F^f||^2 - 2 <F^c, F^f> + ||F^c||^2 with Gc dc = Ucf d reduces to d'Gf d - dc'Ucf d.
  // d' Gf d = sum over the fine triangles of S/12 (sum_v d_v^2 + (sum_v d_v)^2).
  const std::vector<double>& pd = padded(d.data());
  double dgd = 0;
  for (const FineTriangle& t : fine_) {
    const double d0 = pd[t.c[0]], d1 = pd[t.c[1]], d2 = pd[t.c[2]];
    const double sum = d0 + d1 + d2;
    dgd += t.area / 12.0 * (d0 * d0 + d1 * d1 + d2 * d2 + sum * sum);
  }
  const double e2 = dgd - dc.dot(ucf_d);
  return e2 > 0 ? e2 : 0.0;
}

}  // namespace lodglobe
