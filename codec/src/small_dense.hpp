// Unblocked Cholesky and LU for the small dense systems of one removal (k ~ 10..60). Eigen's
// decompositions switch to blocked, BLAS-3 style kernels at these sizes, whose set-up cost dominated
// the builder's profile; the plain textbook loops are 2-4x faster here. Internal to codec/src.
#pragma once
#include <Eigen/Dense>
#include <cmath>
#include <vector>

namespace lodglobe::dense {

// A = L L^T for a symmetric positive definite A (lower triangle used).
class Cholesky {
 public:
  bool compute(const Eigen::MatrixXd& a) {
    const int n = int(a.rows());
    l_ = a;
    for (int j = 0; j < n; ++j) {
      double d = l_(j, j);
      for (int p = 0; p < j; ++p) d -= l_(j, p) * l_(j, p);
      if (!(d > 0)) return false;
      d = std::sqrt(d);
      l_(j, j) = d;
      for (int i = j + 1; i < n; ++i) {
        double s = l_(i, j);
        for (int p = 0; p < j; ++p) s -= l_(i, p) * l_(j, p);
        l_(i, j) = s / d;
      }
    }
    return true;
  }
  // x = A^-1 b, in place.
  void solve_in_place(double* x) const {
    const int n = int(l_.rows());
    for (int i = 0; i < n; ++i) {
      double s = x[i];
      for (int p = 0; p < i; ++p) s -= l_(i, p) * x[p];
      x[i] = s / l_(i, i);
    }
    for (int i = n - 1; i >= 0; --i) {
      double s = x[i];
      for (int p = i + 1; p < n; ++p) s -= l_(p, i) * x[p];
      x[i] = s / l_(i, i);
    }
  }

 private:
  Eigen::MatrixXd l_;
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

}  // namespace lodglobe::dense
