// Pure per-point kernels shared by the focal and tensor estimators (and the Laplacian):
// tangent bases, small least-squares fits in the tangent plane, 2x2 eigen-frames.
#pragma once

#include <Eigen/Dense>

#include <cmath>

namespace crest {
namespace detail {

/// Orthonormal (e1, e2) with e1 x e2 = n for a unit n.
inline void tangentBasis(const Eigen::Vector3d& n, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
  e1 = (std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(n).normalized();
  e2 = n.cross(e1);
}

/// Angle theta of the eigenvector (cos theta, sin theta) of the larger eigenvalue of the
/// symmetric 2x2 [[a, b], [b, c]], and both eigenvalues (l_max >= l_min).
inline double eigenAngle2(double a, double b, double c, double* l_max = nullptr, double* l_min = nullptr) {
  const double mean = 0.5 * (a + c), half = std::hypot(0.5 * (a - c), b);
  if (l_max) *l_max = mean + half;
  if (l_min) *l_min = mean - half;
  return 0.5 * std::atan2(2.0 * b, a - c);
}

/// Least-squares linear map y ~ A x over samples (x in R^2, y in R^m), accumulated one sample
/// at a time: A = (sum y x^T) (sum x x^T)^-1.
template <int M>
struct LinearFit2 {
  Eigen::Matrix2d xx = Eigen::Matrix2d::Zero();
  Eigen::Matrix<double, M, 2> yx = Eigen::Matrix<double, M, 2>::Zero();
  double yy = 0.0;
  int count = 0;
  void add(const Eigen::Vector2d& x, const Eigen::Matrix<double, M, 1>& y, double w = 1.0) {
    xx.noalias() += w * x * x.transpose();
    yx.noalias() += w * y * x.transpose();
    yy += w * y.squaredNorm();
    ++count;
  }
  /// False if fewer than 2 samples or the x spread is degenerate (collinear neighbours).
  bool solve(Eigen::Matrix<double, M, 2>& a, double* residual2 = nullptr) const {
    const double det = xx.determinant(), tr = xx.trace();
    if (count < 2 || !(det > 1e-6 * tr * tr)) return false;
    a = yx * xx.inverse();
    // sum |y - A x|^2 = sum |y|^2 - tr(A xx A^T) for the least-squares A.
    if (residual2) *residual2 = std::max(0.0, yy - (a * xx * a.transpose()).trace());
    return true;
  }
};

}  // namespace detail
}  // namespace crest
