// Exact curvature fields of implicit surfaces F(x) = 0, for the crest-line tests: normal from
// grad F, principal curvatures and directions from the projected Hessian (convex positive for
// outward grad F), extremalities by central differences of the exact k_max / k_min along the
// exact principal direction on the surface (step 1e-4 in double: error ~1e-8 relative).
#pragma once

#include <crest/curvature_field.h>
#include <crest/neighbor_graph.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <utility>
#include <vector>

namespace crest_test {

struct Implicit {
  std::function<double(const Eigen::Vector3d&)> F;
  std::function<Eigen::Vector3d(const Eigen::Vector3d&)> grad;
  std::function<Eigen::Matrix3d(const Eigen::Vector3d&)> hess;
};

struct ExactFrame {
  Eigen::Vector3d n, t_max, t_min;
  double k_max = 0, k_min = 0;
};

inline Eigen::Vector3d projectOnto(const Implicit& s, Eigen::Vector3d y) {
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector3d g = s.grad(y);
    const double f = s.F(y);
    y -= f * g / g.squaredNorm();
    if (std::abs(f) < 1e-15) break;
  }
  return y;
}

inline ExactFrame exactFrame(const Implicit& s, const Eigen::Vector3d& x) {
  ExactFrame fr;
  const Eigen::Vector3d g = s.grad(x);
  const double gn = g.norm();
  fr.n = g / gn;
  Eigen::Vector3d u = fr.n.unitOrthogonal();
  Eigen::Vector3d v = fr.n.cross(u);
  const Eigen::Matrix3d H = s.hess(x);
  Eigen::Matrix2d A;
  A << u.dot(H * u), u.dot(H * v), v.dot(H * u), v.dot(H * v);
  A /= gn;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(A);
  fr.k_min = es.eigenvalues()(0);
  fr.k_max = es.eigenvalues()(1);
  const Eigen::Vector2d c = es.eigenvectors().col(1);
  fr.t_max = (c(0) * u + c(1) * v).normalized();
  fr.t_min = fr.n.cross(fr.t_max);
  return fr;
}

/// Exact fields at the given surface points (columns), e by central differences.
inline crest::CurvatureField exactField(const Implicit& s, const Eigen::Matrix3Xf& pts) {
  crest::CurvatureField f;
  const int n = static_cast<int>(pts.cols());
  f.resize(n, crest::EstimateQuality::Ok);
  const double d = 1e-4;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d x = projectOnto(s, pts.col(i).cast<double>());
    const ExactFrame fr = exactFrame(s, x);
    auto deriv = [&](const Eigen::Vector3d& t, bool max) {
      const ExactFrame a = exactFrame(s, projectOnto(s, x + d * t));
      const ExactFrame b = exactFrame(s, projectOnto(s, x - d * t));
      return max ? (a.k_max - b.k_max) / (2 * d) : (a.k_min - b.k_min) / (2 * d);
    };
    f.normal.col(i) = fr.n.cast<float>();
    f.t_max.col(i) = fr.t_max.cast<float>();
    f.t_min.col(i) = fr.t_min.cast<float>();
    f.k_max[i] = static_cast<float>(fr.k_max);
    f.k_min[i] = static_cast<float>(fr.k_min);
    f.e_max[i] = static_cast<float>(deriv(fr.t_max, true));
    f.e_min[i] = static_cast<float>(deriv(fr.t_min, false));
    f.residual[i] = 0.0f;
  }
  return f;
}

inline Implicit ellipsoid(double a, double b, double c) {
  Implicit s;
  const Eigen::Vector3d w(1 / (a * a), 1 / (b * b), 1 / (c * c));
  s.F = [w](const Eigen::Vector3d& x) { return x.cwiseProduct(x).dot(w) - 1.0; };
  s.grad = [w](const Eigen::Vector3d& x) { return Eigen::Vector3d(2 * w.cwiseProduct(x)); };
  s.hess = [w](const Eigen::Vector3d&) { return Eigen::Matrix3d(Eigen::Vector3d(2 * w).asDiagonal()); };
  return s;
}

/// Height field z = A exp(-x^2 / (2 w^2)) (a straight Gaussian ridge along y), outward = up.
inline Implicit gaussianRidge(double A, double w) {
  Implicit s;
  auto f = [A, w](double x) { return A * std::exp(-x * x / (2 * w * w)); };
  s.F = [f](const Eigen::Vector3d& x) { return x.z() - f(x.x()); };
  s.grad = [f, w](const Eigen::Vector3d& x) {
    const double fx = -x.x() / (w * w) * f(x.x());
    return Eigen::Vector3d(-fx, 0.0, 1.0);
  };
  s.hess = [f, w](const Eigen::Vector3d& x) {
    const double fxx = (x.x() * x.x() / (w * w) - 1.0) / (w * w) * f(x.x());
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    H(0, 0) = -fxx;
    return H;
  };
  return s;
}

/// Graph of a (rows x cols) parameter grid, 8-neighbourhood, optional wrap in columns; the
/// CSR rows sorted by distance as NeighborGraph requires.
inline crest::NeighborGraph gridGraph(const Eigen::Matrix3Xf& pts, int rows, int cols, bool wrap_cols) {
  crest::NeighborGraph g;
  g.offsets.assign(1, 0);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int i = r * cols + c;
      std::vector<std::pair<float, int>> nb;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (!dr && !dc) continue;
          const int rr = r + dr;
          int cc = c + dc;
          if (rr < 0 || rr >= rows) continue;
          if (wrap_cols) cc = (cc + cols) % cols;
          if (cc < 0 || cc >= cols) continue;
          const int j = rr * cols + cc;
          nb.push_back({(pts.col(i) - pts.col(j)).squaredNorm(), j});
        }
      std::sort(nb.begin(), nb.end());
      for (const auto& [d, j] : nb) {
        g.indices.push_back(j);
        g.sq_dists.push_back(d);
      }
      g.offsets.push_back(static_cast<std::int64_t>(g.indices.size()));
    }
  return g;
}

/// Ellipsoid on a (theta, phi) grid, theta in (0, pi) without the poles, phi wrapped.
inline Eigen::Matrix3Xf ellipsoidGrid(double a, double b, double c, int rows, int cols) {
  Eigen::Matrix3Xf p(3, rows * cols);
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) {
      const double th = M_PI * (r + 0.5) / rows, ph = 2 * M_PI * k / cols;
      p.col(r * cols + k) = Eigen::Vector3d(a * std::sin(th) * std::cos(ph), b * std::sin(th) * std::sin(ph),
                                            c * std::cos(th))
                                .cast<float>();
    }
  return p;
}

/// Points of a height field z = h(x, y) on a regular grid over [-L, L]^2.
inline Eigen::Matrix3Xf heightGrid(const Implicit& s, double L, int n) {
  Eigen::Matrix3Xf p(3, n * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double x = -L + 2 * L * c / (n - 1), y = -L + 2 * L * r / (n - 1);
      Eigen::Vector3d q(x, y, 0.0);
      q.z() = -s.F(q);  // F = z - h  =>  h = -F(x, y, 0)
      p.col(r * n + c) = q.cast<float>();
    }
  return p;
}

/// Uniform random samples of the ellipsoid (sphere samples mapped and thinned by the area ratio).
inline Eigen::Matrix3Xf ellipsoidSamples(double a, double b, double c, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double gmax = 1.0 / std::min(a, std::min(b, c));
  Eigen::Matrix3Xf p(3, count);
  int k = 0;
  while (k < count) {
    Eigen::Vector3d u(g(rng), g(rng), g(rng));
    u.normalize();
    const double ratio = std::sqrt(u.x() * u.x() / (a * a) + u.y() * u.y() / (b * b) + u.z() * u.z() / (c * c));
    if (u01(rng) * gmax > ratio) continue;
    p.col(k++) = Eigen::Vector3d(a * u.x(), b * u.y(), c * u.z()).cast<float>();
  }
  return p;
}

}  // namespace crest_test
