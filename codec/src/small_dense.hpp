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

// A = L L^T for a symmetric positive definite A (lower triangle used). L is kept by rows, so that
// both the factorisation and the two triangular solves run along contiguous memory.
class Cholesky {
 public:
  template <class Matrix>
  bool compute(const Matrix& a) {
    const int n = int(a.rows());
    l_.resize(n, n);
    for (int j = 0; j < n; ++j) {
      const double* lj = l_.data() + size_t(j) * size_t(n);
      const double d2 = a(j, j) - dot(lj, lj, j);
      if (!(d2 > 0)) return false;
      const double d = std::sqrt(d2);
      l_(j, j) = d;
      const double inv = 1.0 / d;
      for (int i = j + 1; i < n; ++i) l_(i, j) = (a(i, j) - dot(l_.data() + size_t(i) * size_t(n), lj, j)) * inv;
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
    for (int i = 0; i < n; ++i) x[i] = (x[i] - dot(l_.data() + size_t(i) * size_t(n), x, i)) / l_(i, i);
  }
  // x = L^-T x.
  void backward_in_place(double* x) const {
    const int n = int(l_.rows());
    for (int i = n - 1; i >= 0; --i) {
      const double xi = x[i] / l_(i, i);
      x[i] = xi;
      const double* li = l_.data() + size_t(i) * size_t(n);
      for (int p = 0; p < i; ++p) x[p] -= li[p] * xi;
    }
  }

 private:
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
    for (int j = 0; j < l_; ++j) o_.forward_in_place(y_.col(j).data());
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
    double* xs = x + l_;
    for (int i = 0; i < s_; ++i) {
      double v = z_[i];
      for (int j = 0; j < l_; ++j) v -= y_(i, j) * x[j];
      xs[i] = v;
    }
    o_.backward_in_place(xs);
  }

 private:
  int l_ = 0, s_ = 0;
  Cholesky o_;
  Eigen::MatrixXd y_, p_;  // Y (s x l), P (l x l)
  mutable Eigen::VectorXd z_, r_;
};

}  // namespace lodglobe::dense
