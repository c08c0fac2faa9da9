// Unblocked Cholesky and LU for the small dense systems of one removal (k ~ 10..80), and the
// elimination of a block two such systems share (SharedBorder). Eigen's decompositions switch to
// blocked, BLAS-3 style kernels at these sizes, whose set-up cost dominated the builder's profile;
// the plain textbook loops are 2-4x faster here. Internal to codec/src; tested against Eigen in
// tests/unit/test_local_analysis.cpp.
#pragma once
#include <Eigen/Dense>
#include <cmath>
#include <vector>

namespace lodglobe::dense {

// sum_p a[p] b[p] for p < n, in four interleaved partial sums: the loops below are dot products of
// contiguous rows, and one running sum would wait on each addition's latency. (A fixed order, so
// every build of the same code gives the same bits; no -ffast-math needed.)
inline double dot(const double* a, const double* b, int n) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  int p = 0;
  for (; p + 4 <= n; p += 4) {
    s0 += a[p] * b[p];
    s1 += a[p + 1] * b[p + 1];
    s2 += a[p + 2] * b[p + 2];
    s3 += a[p + 3] * b[p + 3];
  }
  for (; p < n; ++p) s0 += a[p] * b[p];
  return (s0 + s1) + (s2 + s3);
}

// dot(a0, b0, n) and dot(a1, b1, n) in one loop, each summed exactly as dot() sums it (the same
// bits): at these lengths (mostly under 16) the loop's own overhead and the final reductions cost
// as much as the products, and two independent sums also fill the pipeline better.
inline void dot2(const double* a0, const double* b0, const double* a1, const double* b1, int n, double& r0,
                 double& r1) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0, t0 = 0, t1 = 0, t2 = 0, t3 = 0;
  int p = 0;
  for (; p + 4 <= n; p += 4) {
    s0 += a0[p] * b0[p];
    t0 += a1[p] * b1[p];
    s1 += a0[p + 1] * b0[p + 1];
    t1 += a1[p + 1] * b1[p + 1];
    s2 += a0[p + 2] * b0[p + 2];
    t2 += a1[p + 2] * b1[p + 2];
    s3 += a0[p + 3] * b0[p + 3];
    t3 += a1[p + 3] * b1[p + 3];
  }
  for (; p < n; ++p) {
    s0 += a0[p] * b0[p];
    t0 += a1[p] * b1[p];
  }
  r0 = (s0 + s1) + (s2 + s3);
  r1 = (t0 + t1) + (t2 + t3);
}

// A = L L^T for a symmetric positive definite A (lower triangle used). L is kept by rows, so that
// both the factorisation and the two triangular solves run along contiguous memory.
class Cholesky {
 public:
  template <class Matrix>
  bool compute(const Matrix& a) {
    const int n = int(a.rows());
    l_.resize(n, n);
    for (int j = 0; j < n; ++j) {
      const double* lj = row(j);
      const double d2 = a(j, j) - dot(lj, lj, j);
      if (!(d2 > 0)) return false;
      const double d = std::sqrt(d2);
      l_(j, j) = d;
      const double inv = 1.0 / d;
      int i = j + 1;
      for (; i + 2 <= n; i += 2) {  // two rows per pass (dot2)
        double d0, d1;
        dot2(row(i), lj, row(i + 1), lj, j, d0, d1);
        l_(i, j) = (a(i, j) - d0) * inv;
        l_(i + 1, j) = (a(i + 1, j) - d1) * inv;
      }
      if (i < n) l_(i, j) = (a(i, j) - dot(row(i), lj, j)) * inv;
    }
    return true;
  }
  // x = A^-1 b, in place: L y = b by rows, then L^T x = y by columns of L^T (rows of L).
  void solve_in_place(double* x) const {
    forward_in_place(x);
    backward_in_place(x);
  }
  // x = L^-1 x.
  void forward_in_place(double* x) const {
    const int n = int(l_.rows());
    for (int i = 0; i < n; ++i) x[i] = (x[i] - dot(row(i), x, i)) / l_(i, i);
  }
  // x0 = L^-1 x0 and x1 = L^-1 x1, each with the bits of forward_in_place.
  void forward_in_place2(double* x0, double* x1) const {
    const int n = int(l_.rows());
    for (int i = 0; i < n; ++i) {
      double d0, d1;
      dot2(row(i), x0, row(i), x1, i, d0, d1);
      x0[i] = (x0[i] - d0) / l_(i, i);
      x1[i] = (x1[i] - d1) / l_(i, i);
    }
  }
  // x = L^-T x.
  void backward_in_place(double* x) const {
    const int n = int(l_.rows());
    for (int i = n - 1; i >= 0; --i) {
      const double xi = x[i] / l_(i, i);
      x[i] = xi;
      const double* li = row(i);
      for (int p = 0; p < i; ++p) x[p] -= li[p] * xi;
    }
  }

 private:
  const double* row(int i) const { return l_.data() + size_t(i) * size_t(l_.cols()); }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> l_;
};

// P A = L U with partial pivoting.
class LU {
 public:
  template <class Matrix>
  bool compute(const Matrix& a) {
    const int n = int(a.rows());
    lu_ = a;
    perm_.resize(size_t(n));
    for (int i = 0; i < n; ++i) perm_[size_t(i)] = i;
    for (int j = 0; j < n; ++j) {
      int pivot = j;
      double best = std::abs(lu_(j, j));
      for (int i = j + 1; i < n; ++i)
        if (std::abs(lu_(i, j)) > best) {
          best = std::abs(lu_(i, j));
          pivot = i;
        }
      if (!(best > 0) || !std::isfinite(best)) return false;
      if (pivot != j) {
        lu_.row(j).swap(lu_.row(pivot));
        std::swap(perm_[size_t(j)], perm_[size_t(pivot)]);
      }
      const double inv = 1.0 / lu_(j, j);
      for (int i = j + 1; i < n; ++i) {
        const double f = lu_(i, j) * inv;
        lu_(i, j) = f;
        if (f != 0)
          for (int c = j + 1; c < n; ++c) lu_(i, c) -= f * lu_(j, c);
      }
    }
    return true;
  }
  // x = A^-T b (A = P^T L U, so A^T = U^T L^T P); b and x may not alias.
  void solve_transpose(const double* b, double* x) const {
    const int n = int(lu_.rows());
    scratch_.resize(size_t(n));
    double* r = scratch_.data();
    for (int i = 0; i < n; ++i) {  // U^T s = b (lower triangular)
      double s = b[i];
      for (int p = 0; p < i; ++p) s -= lu_(p, i) * r[p];
      r[i] = s / lu_(i, i);
    }
    for (int i = n - 1; i >= 0; --i) {  // L^T r = s (unit upper triangular)
      double s = r[i];
      for (int p = i + 1; p < n; ++p) s -= lu_(p, i) * r[p];
      r[i] = s;
    }
    for (int i = 0; i < n; ++i) x[perm_[size_t(i)]] = r[i];
  }
  // x = A^-1 b; b and x may not alias.
  void solve(const double* b, double* x) const {
    const int n = int(lu_.rows());
    for (int i = 0; i < n; ++i) {
      double s = b[perm_[size_t(i)]];
      for (int p = 0; p < i; ++p) s -= lu_(i, p) * x[p];
      x[i] = s;
    }
    for (int i = n - 1; i >= 0; --i) {
      double s = x[i];
      for (int p = i + 1; p < n; ++p) s -= lu_(i, p) * x[p];
      x[i] = s / lu_(i, i);
    }
  }

 private:
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> lu_;
  std::vector<int> perm_;
  mutable std::vector<double> scratch_;
};

// Systems whose n x n matrices share all but their leading l x l block:
//     M = [[M_rr, C^T], [C, O]],   O (s x s, s = n - l) symmetric positive definite,
// with the same C and O for every M (the local problem's Gc and Ucf[:, 1..k] differ only where the
// polygon of influence is: rows and columns of the ring). Eliminating the shared block once,
// O = L L^T, Y = L^-1 C, P = Y^T Y, leaves for each M only its l x l Schur complement S = M_rr - P
// to factor:  M x = b  <=>  z = L^-1 b_s,  S x_r = b_r - Y^T z,  x_s = L^-T (z - Y x_r),  and the
// same with S^T for M^T. About s^3/6 + l s^2/2 + l^2 s/2 operations once instead of n^3/6
// (Cholesky of Gc) plus n^3/3 (LU of Ucf).
class SharedBorder {
 public:
  // Reads the rows and columns l.. of `m` (its C and O). False when O is not positive definite.
  template <class Matrix>
  bool compute(const Matrix& m, int l) {
    const int n = int(m.rows());
    l_ = l;
    s_ = n - l;
    if (!o_.compute(m.bottomRightCorner(s_, s_))) return false;
    y_ = m.bottomLeftCorner(s_, l_);
    int c = 0;  // two columns per pass (forward_in_place2)
    for (; c + 2 <= l_; c += 2) o_.forward_in_place2(y_.col(c).data(), y_.col(c + 1).data());
    if (c < l_) o_.forward_in_place(y_.col(c).data());
    p_.resize(l_, l_);
    for (int j = 0; j < l_; ++j)
      for (int i = j; i < l_; ++i) p_(i, j) = p_(j, i) = dot(y_.col(i).data(), y_.col(j).data(), s_);
    z_.resize(s_);
    r_.resize(l_);
    return true;
  }
  int l() const { return l_; }
  // S = m_rr - P for one of the matrices.
  template <class Matrix>
  Eigen::MatrixXd schur(const Matrix& m) const {
    return m.topLeftCorner(l_, l_) - p_;
  }
  // x = M^-1 b (or M^-T b), with `solve_s(r, x_r)` solving S x_r = r (or S^T x_r = r); b and x may
  // alias.
  template <class SolveS>
  void solve(const double* b, double* x, SolveS&& solve_s) const {
    for (int i = 0; i < s_; ++i) z_[i] = b[l_ + i];
    o_.forward_in_place(z_.data());
    for (int i = 0; i < l_; ++i) r_[i] = b[i] - dot(y_.col(i).data(), z_.data(), s_);
    solve_s(r_.data(), x);
    back_substitute(z_.data(), x);
  }
  // The same for a right-hand side that is zero outside its first l entries (only those are read):
  // z = 0 and r = b_r, so the forward solve and the l dot products are skipped — every right-hand
  // side of the local problem's U1 solves is such (codec/src/local_analysis.cpp). Gives the same
  // bits as solve() with the zeros written out. b and x may alias.
  template <class SolveS>
  void solve_ring(const double* b, double* x, SolveS&& solve_s) const {
    for (int i = 0; i < l_; ++i) r_[i] = b[i];
    solve_s(r_.data(), x);
    for (int i = 0; i < s_; ++i) z_[i] = 0.0;
    back_substitute(z_.data(), x);
  }

 private:
  // x_s = L^-T (z - Y x_r), x_r = x[0..l).
  void back_substitute(const double* z, double* x) const {
    double* xs = x + l_;
    for (int i = 0; i < s_; ++i) {
      double v = z[i];
      for (int j = 0; j < l_; ++j) v -= y_(i, j) * x[j];
      xs[i] = v;
    }
    o_.backward_in_place(xs);
  }

  int l_ = 0, s_ = 0;
  Cholesky o_;
  Eigen::MatrixXd y_, p_;  // Y (s x l), P (l x l)
  mutable Eigen::VectorXd z_, r_;
};

}  // namespace lodglobe::dense
