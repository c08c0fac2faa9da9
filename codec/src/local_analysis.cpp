#include "lodglobe/local_analysis.hpp"

#include <algorithm>
#include <cmath>

#include "small_dense.hpp"

namespace lodglobe {

namespace hat_products {

double signed_area(const Vec2& a, const Vec2& b, const Vec2& c) {
  return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

int intersect_triangles(const std::array<Vec2, 3>& t, const std::array<Vec2, 3>& clip,
                        std::array<Vec2, 9>& out) {
  // Sutherland-Hodgman: clip the convex polygon by the three half-planes of `clip`. Both are
  // convex, so the result is convex; each half-plane adds at most one corner (3 -> 6).
  std::array<Vec2, 9> buf;
  int n = 3;
  for (int i = 0; i < 3; ++i) out[i] = t[i];
  for (int e = 0; e < 3 && n > 0; ++e) {
    const Vec2& a = clip[e];
    const Vec2& b = clip[(e + 1) % 3];
    const double ex = b[0] - a[0], ey = b[1] - a[1];
    auto side = [&](const Vec2& p) { return ex * (p[1] - a[1]) - ey * (p[0] - a[0]); };
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const Vec2& p = out[i];
      const Vec2& q = out[(i + 1) % n];
      const double sp = side(p), sq = side(q);
      if (sp >= 0) buf[m++] = p;
      if ((sp > 0 && sq < 0) || (sp < 0 && sq > 0)) {
        const double s = sp / (sp - sq);
        buf[m++] = Vec2{p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])};
      }
    }
    n = m;
    for (int i = 0; i < n; ++i) out[i] = buf[i];
  }
  return n >= 3 ? n : 0;
}

namespace {
inline void barycentric(const std::array<Vec2, 3>& t, double area, const Vec2& q, double lam[3]) {
  lam[0] = signed_area(q, t[1], t[2]) / area;
  lam[1] = signed_area(t[0], q, t[2]) / area;
  lam[2] = 1.0 - lam[0] - lam[1];
}
}  // namespace

void mixed_products(const std::array<Vec2, 3>& tf, const std::array<Vec2, 3>& tc,
                    double m[3][3]) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) m[a][b] = 0.0;
  std::array<Vec2, 9> poly;
  const int n = intersect_triangles(tf, tc, poly);
  if (n == 0) return;
  const double af = signed_area(tf[0], tf[1], tf[2]);
  const double ac = signed_area(tc[0], tc[1], tc[2]);
  double lf[9][3], lc[9][3];
  for (int i = 0; i < n; ++i) {
    barycentric(tf, af, poly[i], lf[i]);
    barycentric(tc, ac, poly[i], lc[i]);
  }
  // The product of two functions linear on the piece is quadratic; on a triangle T with corner
  // values f_v, g_v:  int_T f g = |T|/12 (sum_v f_v g_v + (sum_v f_v)(sum_v g_v)).
  for (int i = 1; i + 1 < n; ++i) {
    const int v[3] = {0, i, i + 1};
    const double s = signed_area(poly[0], poly[i], poly[i + 1]);
    if (s <= 0) continue;  // a sliver from rounding: contributes nothing
    for (int a = 0; a < 3; ++a) {
      const double sc = lc[v[0]][a] + lc[v[1]][a] + lc[v[2]][a];
      for (int b = 0; b < 3; ++b) {
        const double sf = lf[v[0]][b] + lf[v[1]][b] + lf[v[2]][b];
        const double dot =
            lc[v[0]][a] * lf[v[0]][b] + lc[v[1]][a] * lf[v[1]][b] + lc[v[2]][a] * lf[v[2]][b];
        m[a][b] += s / 12.0 * (dot + sc * sf);
      }
    }
  }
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
  void u1_solve(const double* b, double* x) const {
    border.solve(b, x, [this](const double* r, double* xr) { u1.solve(r, xr); });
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
// Whether some side of the counter-clockwise triangle t has all of u on its outer side or on its
// line (then the two share no area).
bool separated(const std::array<Vec2, 3>& t, const std::array<Vec2, 3>& u) {
  for (int e = 0; e < 3; ++e) {
    const Vec2& a = t[e];
    const Vec2& b = t[(e + 1) % 3];
    const double ex = b[0] - a[0], ey = b[1] - a[1];
    bool outside = true;
    for (int v = 0; v < 3 && outside; ++v) outside = ex * (u[v][1] - a[1]) - ey * (u[v][0] - a[0]) <= 0;
    if (outside) return true;
  }
  return false;
}
}  // namespace

AssembleStatus LocalOperator::assemble(const LocalStencil& st, Use use) {
  using hat_products::signed_area;
  const int k = st.k, l = st.l;
  k_ = k;
  const auto& xy = st.xy;

  // Outer triangles are the same in T_f and T_c: accumulate them once into a (k+1)x(k+1) block.
  gf_.setZero(k + 1, k + 1);
  for (const auto& t : st.outer) {
    const double s = signed_area(xy[t[0]], xy[t[1]], xy[t[2]]);
    if (!(s > 0)) return AssembleStatus::degenerate_triangle;
    add_gram(gf_, t.data(), s, 0, k, 0);
  }
  // Coarse Gram = outer part (rows/cols 1..k) + coarse triangles of the polygon of influence.
  gc_ = gf_.bottomRightCorner(k, k);
  for (const auto& t : st.coarse) {
    const double s = signed_area(xy[t[0]], xy[t[1]], xy[t[2]]);
    if (!(s > 0)) return AssembleStatus::degenerate_triangle;
    add_gram(gc_, t.data(), s, 1, k, 1);
  }
  // Mixed products: outside the polygon of influence phi^c_i = phi^f_i, so the outer part carries
  // over; inside it, integrate over the pieces fan triangle ∩ coarse triangle.
  ucf_ = gf_.bottomRows(k);
  for (int i = 1; i <= l; ++i) {
    const int f[3] = {0, i, i % l + 1};
    const std::array<Vec2, 3> tf{xy[f[0]], xy[f[1]], xy[f[2]]};
    const double s = signed_area(tf[0], tf[1], tf[2]);
    if (!(s > 0)) return AssembleStatus::degenerate_triangle;
    add_gram(gf_, f, s, 0, k, 0);
    double fx0 = tf[0][0], fx1 = fx0, fy0 = tf[0][1], fy1 = fy0;
    for (const Vec2& p : tf) {
      fx0 = std::min(fx0, p[0]); fx1 = std::max(fx1, p[0]);
      fy0 = std::min(fy0, p[1]); fy1 = std::max(fy1, p[1]);
    }
    for (const auto& c : st.coarse) {
      const std::array<Vec2, 3> tc{xy[c[0]], xy[c[1]], xy[c[2]]};
      // Disjoint bounding boxes, or a side of either triangle with the whole other one on its
      // outer side (the coarse triangles share corners and edges with the fan, so most pairs only
      // touch): the pieces are empty and contribute nothing. Cheaper than clipping to nothing.
      if (std::max({tc[0][0], tc[1][0], tc[2][0]}) <= fx0 || std::min({tc[0][0], tc[1][0], tc[2][0]}) >= fx1 ||
          std::max({tc[0][1], tc[1][1], tc[2][1]}) <= fy0 || std::min({tc[0][1], tc[1][1], tc[2][1]}) >= fy1 ||
          separated(tf, tc) || separated(tc, tf))
        continue;
      double m[3][3];
      hat_products::mixed_products(tf, tc, m);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) ucf_(c[a] - 1, f[b]) += m[a][b];
    }
  }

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
  bt_.noalias() = gf_ * w_;
  const double norm2 = w_.dot(bt_);
  if (!(norm2 > 0)) return AssembleStatus::singular;
  bt_ /= std::sqrt(norm2);
  return AssembleStatus::ok;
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
  const double e2 = d.dot(gf_ * d) - dc.dot(ucf_d);
  return e2 > 0 ? e2 : 0.0;
}

}  // namespace lodglobe
