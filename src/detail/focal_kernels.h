// Pure per-point kernels shared by the focal and tensor estimators (and the Laplacian):
// tangent bases, small least-squares fits in the tangent plane, 2x2 eigen-frames.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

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

namespace crest {
namespace detail {

/// Unit normal at p of a least-squares height polynomial of the given degree (2-4) fitted to the
/// neighbours in the frame of `guess` (fitted with its constant term, so p itself need not lie
/// on the fit), re-fitted once in the frame of the first fitted normal. Oriented like `guess`.
/// This is the pointwise normal of a plain (non-robust) osculating jet, without the curvature
/// and extremality outputs: the focal and tensor estimators only need the normal, and the small
/// normal-equation solve here is several times cheaper than the full jet machinery.
/// `nb` gives `count` neighbour indices into `points`. Returns false (normal untouched) if fewer
/// samples than coefficients or the system is singular.
/// `residual` (optional): RMS height residual of the last fit, in length units.
/// One degree's fit with fixed-size matrices (6 / 10 / 15 coefficients): the dynamic-size version
/// spent most of its time in size bookkeeping (measured 15 % of the focal estimator).
template <int Degree>
bool jetNormalFixed(const Eigen::Matrix3Xf& points, const Eigen::Vector3d& p, const int* nb, int count,
                    const Eigen::Vector3d& guess, Eigen::Vector3d& normal, double* residual) {
  constexpr int terms = (Degree + 1) * (Degree + 2) / 2;
  using Mat = Eigen::Matrix<double, terms, terms>;
  using Vec = Eigen::Matrix<double, terms, 1>;
  if (count < terms + 1) return false;
  // The neighbour offsets, read once for both passes (on the stack for the usual sizes).
  constexpr int kStack = 64;
  Eigen::Vector3d stack[kStack];
  std::vector<Eigen::Vector3d> heap;
  Eigen::Vector3d* off = stack;
  if (count > kStack) {
    heap.resize(count);
    off = heap.data();
  }
  double r2 = 0.0;
  for (int a = 0; a < count; ++a) {
    off[a] = points.col(nb[a]).cast<double>() - p;
    r2 = std::max(r2, off[a].squaredNorm());
  }
  if (!(r2 > 0.0)) return false;
  const double inv_r = 1.0 / std::sqrt(r2);
  for (int a = 0; a < count; ++a) off[a] *= inv_r;  // scaled once for both passes
  Eigen::Vector3d n = guess;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector3d e1, e2;
    tangentBasis(n, e1, e2);
    Mat ata = Mat::Zero();
    Vec atb = Vec::Zero();
    Vec row;
    double zz = 0.0;
    for (int a = 0; a < count; ++a) {
      const Eigen::Vector3d& d = off[a];
      const double x = d.dot(e1), y = d.dot(e2), z = d.dot(n);
      double xp[5] = {1, x, 0, 0, 0}, yp[5] = {1, y, 0, 0, 0};
      for (int k = 2; k <= Degree; ++k) {
        xp[k] = xp[k - 1] * x;
        yp[k] = yp[k - 1] * y;
      }
      int t = 0;
      for (int k = 0; k <= Degree; ++k)  // monomials x^(k-j) y^j by total degree: 1, x, y, x^2, ...
        for (int j = 0; j <= k; ++j) row[t++] = xp[k - j] * yp[j];
      // Lower triangle of row row^T only (mirrored after the loop; products commute, so this
      // is the full outer product to the bit), and row[0] = 1 needs no product.
      ata(0, 0) += 1.0;
      for (int r = 1; r < terms; ++r) {
        ata(r, 0) += row[r];
        for (int c = 1; c <= r; ++c) ata(r, c) += row[r] * row[c];
      }
      atb.noalias() += z * row;
      zz += z * z;
    }
    for (int r = 1; r < terms; ++r)
      for (int c = 0; c < r; ++c) ata(c, r) = ata(r, c);
    // p itself is a sample too (z = 0 at the origin).
    ata(0, 0) += 1.0;
    const Eigen::LDLT<Mat> ldlt(ata);
    if (ldlt.info() != Eigen::Success) return false;
    const Vec c = ldlt.solve(atb);
    if (!c.allFinite()) return false;
    // Least squares: sum of squared residuals = z.z - c . A^T z (scaled units).
    if (residual) *residual = std::sqrt(std::max(0.0, zz - c.dot(atb)) / (count + 1)) / inv_r;
    // Height z = c0 + c1 x + c2 y + ...: normal (-c1, -c2, 1) at the origin (scaling cancels).
    const Eigen::Vector3d m = (n - c[1] * e1 - c[2] * e2).normalized();
    if (!m.allFinite()) return false;
    n = m;
  }
  normal = n.dot(guess) >= 0.0 ? n : -n;
  return true;
}

inline bool jetNormal(const Eigen::Matrix3Xf& points, const Eigen::Vector3d& p, const int* nb, int count,
                      const Eigen::Vector3d& guess, int degree, Eigen::Vector3d& normal, double* residual = nullptr) {
  switch (degree) {
    case 2: return jetNormalFixed<2>(points, p, nb, count, guess, normal, residual);
    case 3: return jetNormalFixed<3>(points, p, nb, count, guess, normal, residual);
    case 4: return jetNormalFixed<4>(points, p, nb, count, guess, normal, residual);
    default: return false;
  }
}

// The cloud's noise level for the estimators' noise switches: the median finite fit residual in
// units of twice the mean spacing; NaN when nothing is finite or the spacing is not positive.
inline double medianNoiseRatio(const Eigen::VectorXf& residual, double mean_spacing) {
  std::vector<float> r;
  r.reserve(residual.size());
  for (Eigen::Index i = 0; i < residual.size(); ++i)
    if (std::isfinite(residual[i])) r.push_back(residual[i]);
  if (r.empty() || !(mean_spacing > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  return r[r.size() / 2] / (2.0 * mean_spacing);
}

}  // namespace detail
}  // namespace crest
