// Heat-kernel point-cloud Laplacian (Belkin-Sun-Wang 2009, symmetrised as in PBMH, Liu et al.
// 2012). Spectra is included only here (private dependency).
#include <crest/laplacian.h>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <Spectra/SymEigsShiftSolver.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <omp.h>
#include "detail/threads.h"

namespace crest {

namespace {

using detail::resolveThreads;

// Area of the cell {x : x . q <= |q|^2 / 2 for all q} inside the square [-half, half]^2
// (Sutherland-Hodgman clipping by each bisector).
double voronoiCellArea(const std::vector<Eigen::Vector2d>& q, double half) {
  std::vector<Eigen::Vector2d> poly = {{-half, -half}, {half, -half}, {half, half}, {-half, half}};
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& s : q) {
    const double c = 0.5 * s.squaredNorm();
    if (!(c > 0.0)) continue;  // a duplicate of the point clips nothing sensible
    out.clear();
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const Eigen::Vector2d& a = poly[k];
      const Eigen::Vector2d& b = poly[(k + 1) % poly.size()];
      const double fa = a.dot(s) - c, fb = b.dot(s) - c;
      if (fa <= 0.0) out.push_back(a);
      if ((fa < 0.0) != (fb < 0.0)) out.push_back(a + (fa / (fa - fb)) * (b - a));
    }
    poly.swap(out);
    if (poly.size() < 3) return 0.0;
  }
  double area2 = 0.0;
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const Eigen::Vector2d& a = poly[k];
    const Eigen::Vector2d& b = poly[(k + 1) % poly.size()];
    area2 += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * std::abs(area2);
}

// Fraction of the 2D second moment of exp(-r^2 / 4t) beyond r = support sqrt(t).
double truncatedMomentLoss(double support) {
  const double a = 0.25 * support * support;
  return (1.0 + a) * std::exp(-a);
}

}  // namespace

void LaplacianParams::validate() const {
  if (!(kernel_width > 0.0 && std::isfinite(kernel_width)))
    throw std::invalid_argument("LaplacianParams.kernel_width must be a positive finite number");
  if (!(support >= 2.0 && std::isfinite(support)))
    throw std::invalid_argument("LaplacianParams.support must be >= 2");
  if (correction_order < 0 || correction_order > 2)
    throw std::invalid_argument("LaplacianParams.correction_order must be 0, 1 or 2");
  if (area_neighbors < 3)
    throw std::invalid_argument("LaplacianParams.area_neighbors must be >= 3 (got " +
                                std::to_string(area_neighbors) + ")");
}

Eigen::MatrixXd PointLaplacian::apply(const Eigen::MatrixXd& f) const { return pointwise * f; }

Eigen::VectorXd pointAreas(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                           const Eigen::Matrix3Xf& normals, int area_neighbors, int threads) {
  const int n = graph.size();
  Eigen::VectorXd area = Eigen::VectorXd::Zero(n);
#pragma omp parallel num_threads(resolveThreads(threads))
  {
    std::vector<Eigen::Vector2d> q;
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d nrm = normals.col(i).cast<double>();
      const int deg = std::min(graph.degree(i), area_neighbors);
      if (!nrm.allFinite() || deg < 3) continue;
      // Any tangent basis: the cell area does not depend on its rotation.
      const Eigen::Vector3d e1 =
          (std::abs(nrm.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(nrm).normalized();
      const Eigen::Vector3d e2 = nrm.cross(e1);
      const Eigen::Vector3d p = points.col(i).cast<double>();
      q.clear();
      const int* nb = graph.begin(i);
      for (int a = 0; a < deg; ++a) {
        const Eigen::Vector3d d = points.col(nb[a]).cast<double>() - p;
        q.emplace_back(d.dot(e1), d.dot(e2));
      }
      const double half = std::sqrt(static_cast<double>(graph.sqDistBegin(i)[deg - 1]));
      area[i] = voronoiCellArea(q, half);
    }
  }
  return area;
}

int laplacianNeighbors(const LaplacianParams& params) {
  const double s = params.support * params.kernel_width;
  return static_cast<int>(std::ceil(1.25 * M_PI * s * s));
}

namespace {

// Kernel times: t_i = (kernel_width h_i)^2 with h_i^2 the mean area over the nearest
// area_neighbors (one cell alone is too irregular to set a scale).
Eigen::VectorXd kernelTimes(const NeighborGraph& graph, const Eigen::VectorXd& area,
                            const LaplacianParams& params) {
  const int n = graph.size();
  Eigen::VectorXd t = Eigen::VectorXd::Zero(n);
#pragma omp parallel for schedule(static) num_threads(resolveThreads(params.threads))
  for (int i = 0; i < n; ++i) {
    if (!(area[i] > 0.0)) continue;
    double s = area[i];
    int c = 1;
    const int deg = std::min(graph.degree(i), params.area_neighbors);
    const int* nb = graph.begin(i);
    for (int a = 0; a < deg; ++a)
      if (area[nb[a]] > 0.0) {
        s += area[nb[a]];
        ++c;
      }
    t[i] = params.kernel_width * params.kernel_width * s / c;
  }
  return t;
}

}  // namespace

NeighborGraph laplacianGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const LaplacianParams& params, bool* widened) {
  params.validate();
  const int need = laplacianNeighbors(params);
  // Cheap test on a uniform-density estimate: the graph reaches far enough when its mean
  // neighbourhood radius covers support * sqrt(t) at the mean spacing.
  const double h = graph.meanSpacing();
  const std::vector<float> radius = graph.neighborhoodRadius();
  // Voronoi area ~ (1.0-1.1) x nearest-neighbour distance squared on random samples; use the
  // mean kNN radius against the needed support computed from the mean area ~ (1.1 h)^2.
  int shortfall = 0, counted = 0;
  const double required = params.support * params.kernel_width * 1.1 * h;
  for (float r : radius)
    if (r > 0.0f) {
      ++counted;
      if (r < required) ++shortfall;
    }
  const bool wide = counted == 0 || shortfall <= counted / 100;
  if (widened) *widened = !wide;
  if (wide) return graph;
  return buildNeighborGraph(points, NeighborhoodParams::knn(std::max(need, 8)), params.threads);
}

PointLaplacian buildPointLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                   const Eigen::Matrix3Xf& normals, const LaplacianParams& params) {
  params.validate();
  const int n = graph.size();
  if (points.cols() != n || normals.cols() != n)
    throw std::invalid_argument("buildPointLaplacian: points, graph and normals differ in size");
  const int threads = resolveThreads(params.threads);

  PointLaplacian L;
  L.area = pointAreas(points, graph, normals, params.area_neighbors, threads);
  L.t = kernelTimes(graph, L.area, params);
  const NeighborGraph sym = graph.symmetrized();
  const double cut2 = params.support * params.support;
  const double absolute_scale = 1.0 - truncatedMomentLoss(params.support);

  // Row i: its neighbours inside the cut, column-sorted, plus the diagonal. `value` holds the
  // symmetric S_ij, `strong` the pointwise operator row (first-order corrected, normalised).
  struct Entry {
    int col;
    double value;
    double strong;
    bool operator<(const Entry& o) const { return col < o.col; }
  };
  std::vector<std::vector<Entry>> rows(n);
  L.mass = Eigen::VectorXd::Ones(n);
  std::vector<char> short_support(n, 0);
  const bool self_normalized = params.normalization == LaplacianParams::Normalization::SelfNormalized;
#pragma omp parallel num_threads(threads)
  {
    std::vector<Eigen::Vector4d> tangent;
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      auto& row = rows[i];
      if (!(L.area[i] > 0.0)) {
        row.push_back({i, 0.0, 0.0});
        continue;
      }
      const Eigen::Vector3d p = points.col(i).cast<double>();
      const Eigen::Vector3d nrm = normals.col(i).cast<double>();
      const Eigen::Vector3d e1 =
          (std::abs(nrm.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(nrm).normalized();
      const Eigen::Vector3d e2 = nrm.cross(e1);
      double diag = 0.0, moment = 0.0, sym_moment = 0.0;
      // Moments of the basis phi = (u, v, u^2 - v^2, 2 u v) for the quadrature correction.
      Eigen::Vector4d first = Eigen::Vector4d::Zero();
      Eigen::Matrix4d second = Eigen::Matrix4d::Zero();
      tangent.clear();
      const int* nb = sym.begin(i);
      const int deg = sym.degree(i);
      for (int a = 0; a < deg; ++a) {
        const int j = nb[a];
        if (!(L.area[j] > 0.0)) continue;
        const double tij = 0.5 * (L.t[i] + L.t[j]);
        const Eigen::Vector3d d = points.col(j).cast<double>() - p;
        const double r2 = d.squaredNorm();
        if (r2 >= cut2 * tij) continue;
        const double w = L.area[i] * L.area[j] * std::exp(-r2 / (4.0 * tij)) / (4.0 * M_PI * tij * tij);
        const Eigen::Vector2d u(d.dot(e1), d.dot(e2));
        const Eigen::Vector4d phi(u.x(), u.y(), u.x() * u.x() - u.y() * u.y(), 2.0 * u.x() * u.y());
        row.push_back({j, w, 0.0});
        tangent.push_back(phi);
        diag -= w;
        sym_moment += w * r2;
        first += w * phi;
        second += w * phi * phi.transpose();
      }
      // Quadrature correction of the pointwise row: w'_j = w_j (1 + c . phi_j) with c making the
      // corrected moments of phi vanish. Order 1 (u, v): without it the first-moment error
      // (cell centroids are not the samples) makes the tangential part of Delta x grow like
      // 1 / h. Order 2 (adds the traceless second moments): random samples have
      // <u^2> != <v^2>, which leaks (k1 - k2) into the normal part (a floor of ~2 % in H on
      // the ellipsoid at fixed t / h^2, not shrinking with density).
      const int m = params.correction_order == 0 ? 0 : (params.correction_order == 1 ? 2 : 4);
      Eigen::Vector4d c = Eigen::Vector4d::Zero();
      if (m > 0) {
        // Scale-free conditioning: phi scaled by powers of the kernel's RMS radius l.
        const double l2 = -diag > 0.0 ? (second(0, 0) + second(1, 1)) / (-diag) : 0.0;
        if (l2 > 0.0) {
          const Eigen::Vector4d s4(1.0 / std::sqrt(l2), 1.0 / std::sqrt(l2), 1.0 / l2, 1.0 / l2);
          const Eigen::MatrixXd a = (s4.asDiagonal() * second * s4.asDiagonal()).topLeftCorner(m, m);
          const Eigen::VectorXd rhs = -(s4.asDiagonal() * first).head(m);
          Eigen::LDLT<Eigen::MatrixXd> ldlt(a);
          if (ldlt.info() == Eigen::Success && ldlt.rcond() > 1e-8)
            c.head(m) = s4.head(m).asDiagonal() * ldlt.solve(rhs);
        }
      }
      double strong_diag = 0.0;
      for (int attempt = 0; attempt < 2; ++attempt) {
        strong_diag = 0.0;
        moment = 0.0;
        for (std::size_t a = 0; a < tangent.size(); ++a) {
          const double w = row[a].value * (1.0 + c.dot(tangent[a]));
          row[a].strong = w;
          strong_diag -= w;
          moment += w * (points.col(row[a].col).cast<double>() - p).squaredNorm();
        }
        // A correction that flips the sign of the second moment (a lopsided neighbourhood, e.g.
        // on a boundary) is worse than none.
        if (moment > 0.0 && strong_diag < 0.0) break;
        c.setZero();
      }
      row.push_back({i, diag, strong_diag});
      const double norm = self_normalized ? (moment > 0.0 ? 0.25 * moment : 1.0) : L.area[i] * absolute_scale;
      for (Entry& e : row) e.strong /= norm;
      std::sort(row.begin(), row.end());
      const double reach2 = deg > 0 ? static_cast<double>(sym.sqDistBegin(i)[deg - 1]) : 0.0;
      short_support[i] = reach2 < cut2 * L.t[i];
      if (self_normalized)
        L.mass[i] = sym_moment > 0.0 ? 0.25 * sym_moment : 1.0;
      else
        L.mass[i] = L.area[i] * absolute_scale;
    }
  }
  for (char s : short_support) L.undersupported += s;

  std::int64_t nnz = 0;
  for (const auto& r : rows) nnz += static_cast<std::int64_t>(r.size());
  L.stiffness.resize(n, n);
  L.stiffness.resizeNonZeros(nnz);
  L.pointwise.resize(n, n);
  L.pointwise.resizeNonZeros(nnz);
  auto* outer = L.stiffness.outerIndexPtr();
  outer[0] = 0;
  for (int i = 0; i < n; ++i) outer[i + 1] = outer[i] + static_cast<int>(rows[i].size());
  std::copy(outer, outer + n + 1, L.pointwise.outerIndexPtr());
  auto* inner = L.stiffness.innerIndexPtr();
  auto* inner_p = L.pointwise.innerIndexPtr();
  double* value = L.stiffness.valuePtr();
  double* value_p = L.pointwise.valuePtr();
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int i = 0; i < n; ++i) {
    int o = outer[i];
    for (const Entry& e : rows[i]) {
      inner[o] = inner_p[o] = e.col;
      value[o] = e.value;
      value_p[o] = e.strong;
      ++o;
    }
  }
  return L;
}

namespace {

// (B - sigma I)^-1 for the symmetric positive semidefinite B = M^-1/2 (-S) M^-1/2 and sigma < 0,
// by sparse Cholesky: Spectra's own SparseSymShiftSolve uses LU, twice as slow here.
class CholeskyShiftInvert {
 public:
  using Scalar = double;
  explicit CholeskyShiftInvert(const Eigen::SparseMatrix<double>& b) : b_(b) {}
  Eigen::Index rows() const { return b_.rows(); }
  Eigen::Index cols() const { return b_.cols(); }
  void set_shift(double sigma) {
    Eigen::SparseMatrix<double> shifted = b_;
    for (Eigen::Index i = 0; i < shifted.rows(); ++i) shifted.coeffRef(i, i) -= sigma;
    solver_.compute(shifted);
    if (solver_.info() != Eigen::Success)
      throw std::runtime_error("smallestEigenpairs: the shifted Laplacian is not positive definite");
  }
  void perform_op(const double* x_in, double* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, b_.rows());
    Eigen::Map<Eigen::VectorXd> y(y_out, b_.rows());
    y = solver_.solve(x);
  }

 private:
  const Eigen::SparseMatrix<double>& b_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver_;
};

}  // namespace

LaplacianSpectrum smallestEigenpairs(const PointLaplacian& laplacian, int count, double tolerance,
                                     int max_iterations) {
  const int n = laplacian.size();
  if (count < 1 || count >= n)
    throw std::invalid_argument("smallestEigenpairs: count must be in [1, N)");
  const Eigen::VectorXd inv_sqrt_mass = laplacian.mass.cwiseSqrt().cwiseInverse();
  Eigen::SparseMatrix<double> b = -(inv_sqrt_mass.asDiagonal() * laplacian.stiffness * inv_sqrt_mass.asDiagonal());
  b = 0.5 * (b + Eigen::SparseMatrix<double>(b.transpose()));  // exact symmetry for LDLT
  // Shift just below 0 (the bottom of the spectrum), scaled to the operator: the smallest
  // non-zero eigenvalue of a surface of diameter D is ~ 1/D^2 >> this for any sane cloud.
  const double scale = std::max(1e-30, b.diagonal().cwiseAbs().maxCoeff());
  const double sigma = -1e-6 * scale;
  CholeskyShiftInvert op(b);
  const int ncv = std::min(n, std::max(2 * count + 1, count + 20));
  Spectra::SymEigsShiftSolver<CholeskyShiftInvert> eigs(op, count, ncv, sigma);
  eigs.init();
  eigs.compute(Spectra::SortRule::LargestMagn, max_iterations, tolerance, Spectra::SortRule::SmallestAlge);
  LaplacianSpectrum out;
  out.converged = eigs.info() == Spectra::CompInfo::Successful;
  out.iterations = static_cast<int>(eigs.num_iterations());
  if (!out.converged) return out;
  out.eigenvalues = eigs.eigenvalues();
  out.eigenvectors = inv_sqrt_mass.asDiagonal() * eigs.eigenvectors();
  return out;
}

}  // namespace crest
