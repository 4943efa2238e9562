// Heat-kernel point-cloud Laplacian (Belkin-Sun-Wang 2009, symmetrised as in PBMH, Liu et al.
// 2012). Spectra is included only here (private dependency).
#include <crest/laplacian.h>

#include "detail/focal_laplacian.h"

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

// The cell {x : x . q <= |q|^2 / 2 for all q} inside the square [-half, half]^2, by
// Sutherland-Hodgman clipping with each bisector on fixed arrays (a convex cell clipped by
// `count` half-planes has at most 4 + count vertices). A bisector farther from the origin than
// every vertex (|q| / 2 > max vertex radius) cuts nothing and is skipped. With kLabels, edge k
// (vertex k to k + 1) is labelled by the index of the bisector it lies on, -1 for the square.
constexpr int kMaxCell = 4 + 64;
struct VoronoiCell {
  Eigen::Vector2d vertex[kMaxCell];
  int label[kMaxCell];
  int size = 0;  ///< 0 when the cell degenerated (fewer than 3 vertices)
  int next(int k) const { return k + 1 < size ? k + 1 : 0; }
};

template <bool kLabels>
void clipVoronoiCell(const Eigen::Vector2d* q, int count, double half, VoronoiCell& cell) {
  if (count > kMaxCell - 4) count = kMaxCell - 4;
  VoronoiCell scratch;
  VoronoiCell* poly = &cell;
  VoronoiCell* out = &scratch;
  poly->vertex[0] = {-half, -half};
  poly->vertex[1] = {half, -half};
  poly->vertex[2] = {half, half};
  poly->vertex[3] = {-half, half};
  if (kLabels) std::fill(poly->label, poly->label + 4, -1);
  poly->size = 4;
  double reach2 = 2.0 * half * half;  // max squared vertex radius (an upper bound)
  for (int s = 0; s < count; ++s) {
    const double c = 0.5 * q[s].squaredNorm();
    if (!(c > 0.0)) continue;  // a duplicate of the point clips nothing sensible
    if (0.5 * c > reach2) continue;  // |q|^2 / 4 > max |x|^2
    int m = 0;
    for (int k = 0; k < poly->size; ++k) {
      const Eigen::Vector2d& a = poly->vertex[k];
      const Eigen::Vector2d& b = poly->vertex[poly->next(k)];
      const double fa = a.dot(q[s]) - c, fb = b.dot(q[s]) - c;
      if (fa <= 0.0) {
        if (kLabels) out->label[m] = poly->label[k];
        out->vertex[m++] = a;
      }
      if ((fa < 0.0) != (fb < 0.0)) {
        // leaving the half-plane: along the new bisector; entering: the old edge
        if (kLabels) out->label[m] = fa < 0.0 ? s : poly->label[k];
        out->vertex[m++] = a + (fa / (fa - fb)) * (b - a);
      }
    }
    out->size = m;
    std::swap(poly, out);
    if (m < 3) break;
    reach2 = 0.0;
    for (int k = 0; k < m; ++k) reach2 = std::max(reach2, poly->vertex[k].squaredNorm());
  }
  if (poly != &cell) cell = *poly;
  if (cell.size < 3) cell.size = 0;
}

// Coordinates of the first `deg` graph neighbours of i in a tangent basis of the unit normal nrm
// (any rotation: cell areas and cotan weights do not depend on it), appended to q (cleared);
// returns the half-width of the clipping square, the distance to the deg-th neighbour.
double tangentNeighbours(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, int i, int deg,
                         const Eigen::Vector3d& nrm, std::vector<Eigen::Vector2d>& q) {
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
  return std::sqrt(static_cast<double>(graph.sqDistBegin(i)[deg - 1]));
}

// Area of the Voronoi cell of the origin among q, inside the square (see clipVoronoiCell).
double voronoiCellArea(const Eigen::Vector2d* q, int count, double half) {
  VoronoiCell cell;
  clipVoronoiCell<false>(q, count, half, cell);
  double area2 = 0.0;
  for (int k = 0; k < cell.size; ++k) {
    const Eigen::Vector2d& a = cell.vertex[k];
    const Eigen::Vector2d& b = cell.vertex[cell.next(k)];
    area2 += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * std::abs(area2);
}

// The 1-ring of the origin in the planar Delaunay triangulation of {0} and q, read off its
// Voronoi cell: the Delaunay neighbours are the q whose bisectors bound the cell, the cell
// vertices are the circumcentres of the fan triangles (0, q_a, q_b) with a, b consecutive around
// the cell (edges labelled -1 lie on the bounding square: the fan is open there). Outputs, per
// neighbour s, weight[s] = (Voronoi edge length) / |q_s| = (cot alpha + cot beta) / 2, the
// cotan weight of the edge in the local Delaunay triangulation (0 if not a Delaunay neighbour),
// and returns the area of the fan triangles.
double delaunayFan(const Eigen::Vector2d* q, int count, double half, double* weight) {
  if (count > kMaxCell - 4) count = kMaxCell - 4;
  std::fill(weight, weight + count, 0.0);
  VoronoiCell cell;
  clipVoronoiCell<true>(q, count, half, cell);
  double fan2 = 0.0;
  for (int k = 0; k < cell.size; ++k) {
    const int sa = cell.label[k], sb = cell.label[cell.next(k)];
    if (sa < 0) continue;
    const double len = (cell.vertex[cell.next(k)] - cell.vertex[k]).norm();
    weight[sa] += len / q[sa].norm();
    if (sb >= 0 && sb != sa) fan2 += std::abs(q[sa].x() * q[sb].y() - q[sa].y() * q[sb].x());
  }
  return 0.5 * fan2;
}

// ldlt.rcond() > 1e-8, skipping the estimate where a cheap bound already decides it: the
// estimate is 1 / (|A|_1 est|A^-1|_1) with est|A^-1|_1 <= |A^-1|_1 (it is |A^-1 x|_1 for some
// unit x), and |A^-1|_1 <= 2 |A^-1|_2 <= 2 |L^-1|_F^2 / min D for A = P^T L D L^T P (4 x 4), so a
// bound above 1e-6 means the estimate is above 1e-8 too (same decision; the estimate's
// solves were ~15 % of a heat-kernel row).
bool wellConditioned(const Eigen::Matrix4d& a, const Eigen::LDLT<Eigen::Matrix4d>& ldlt) {
  const Eigen::Vector4d d = ldlt.vectorD();
  if (d.minCoeff() > 0.0 && d.allFinite()) {
    // |A|_1 of the symmetric matrix the decomposition saw (its lower triangle).
    double norm1 = 0.0;
    for (int q = 0; q < 4; ++q) {
      double col = 0.0;
      for (int r = 0; r < 4; ++r) col += std::abs(r >= q ? a(r, q) : a(q, r));
      norm1 = std::max(norm1, col);
    }
    const Eigen::Matrix4d linv = ldlt.matrixL().solve(Eigen::Matrix4d::Identity());
    const double bound = d.minCoeff() / (2.0 * linv.squaredNorm() * norm1);
    if (std::isfinite(bound) && bound > 1e-6) return true;
  }
  return ldlt.rcond() > 1e-8;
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
  if (area_neighbors < 3 || area_neighbors > 64)
    throw std::invalid_argument("LaplacianParams.area_neighbors must be in [3, 64] (got " +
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
    for (int pos = 0; pos < n; ++pos) {
      const int i = graph.visit(pos);
      const Eigen::Vector3d nrm = normals.col(i).cast<double>();
      const int deg = std::min(graph.degree(i), area_neighbors);
      if (!nrm.allFinite() || deg < 3) continue;
      const double half = tangentNeighbours(points, graph, i, deg, nrm, q);
      area[i] = voronoiCellArea(q.data(), static_cast<int>(q.size()), half);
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
  for (int pos = 0; pos < n; ++pos) {
    const int i = graph.visit(pos);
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

bool laplacianNeedsWidening(const NeighborGraph& graph, const LaplacianParams& params) {
  params.validate();
  if (params.weights == LaplacianParams::Weights::DelaunayFan) return false;  // a 1-ring needs no kernel support
  // Cheap test on a uniform-density estimate: the graph reaches far enough when its mean
  // neighbourhood radius covers support * sqrt(t) at the mean spacing.
  const double h = graph.meanSpacing();
  // Voronoi area ~ (1.0-1.1) x nearest-neighbour distance squared on random samples; use the
  // mean kNN radius against the needed support computed from the mean area ~ (1.1 h)^2.
  const double required = params.support * params.kernel_width * 1.1 * h;
  int shortfall = 0, counted = 0;
  for (int i = 0; i < graph.size(); ++i) {
    const int deg = graph.degree(i);
    if (deg == 0) continue;
    const double r = std::sqrt(static_cast<double>(graph.sqDistBegin(i)[deg - 1]));
    if (!(r > 0.0)) continue;
    ++counted;
    if (r < required) ++shortfall;
  }
  return !(counted == 0 || shortfall <= counted / 100);
}

NeighborGraph laplacianGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const LaplacianParams& params, bool* widened) {
  const bool widen = laplacianNeedsWidening(graph, params);
  if (widened) *widened = widen;
  if (!widen) return graph;
  return buildNeighborGraph(points, NeighborhoodParams::knn(std::max(laplacianNeighbors(params), 8)), params.threads);
}

namespace {

// One heat-kernel row: point i over the neighbour list nb[0..deg). Kept neighbours (inside the
// cut, with an area) go to cols / value (the symmetric S_ij) / strong (the quadrature-corrected
// pointwise weight, already divided by the normalisation); diag and strong_diag are minus the
// row sums, mass is M_i. Shared by the assembled operator (on the symmetrised graph) and the
// matrix-free evaluation (on the graph as given), so both compute exactly the same rows on the
// same neighbour lists.
struct HeatRow {
  std::vector<int> cols;
  std::vector<double> value, strong;
  std::vector<Eigen::Vector4d> phi;
  std::vector<double> r2;
  double diag = 0.0, strong_diag = 0.0, mass = 1.0;
};

void heatKernelRow(int i, const Eigen::Matrix3Xf& points, const Eigen::Matrix3Xf& normals, const int* nb, int deg,
                   const int* nb2, int deg2, const Eigen::VectorXd& area, const Eigen::VectorXd& t, const LaplacianParams& params, HeatRow& row) {
  row.cols.clear();
  row.value.clear();
  row.strong.clear();
  row.phi.clear();
  row.r2.clear();
  row.diag = row.strong_diag = 0.0;
  row.mass = 1.0;
  if (!(area[i] > 0.0)) return;
  const double cut2 = params.support * params.support;
  const bool self_normalized = params.normalization == LaplacianParams::Normalization::SelfNormalized;
  const Eigen::Vector3d p = points.col(i).cast<double>();
  const Eigen::Vector3d nrm = normals.col(i).cast<double>();
  const Eigen::Vector3d e1 =
      (std::abs(nrm.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(nrm).normalized();
  const Eigen::Vector3d e2 = nrm.cross(e1);
  double sym_moment = 0.0;
  // Moments of the basis phi = (u, v, u^2 - v^2, 2 u v) for the quadrature correction.
  Eigen::Vector4d first = Eigen::Vector4d::Zero();
  Eigen::Matrix4d second = Eigen::Matrix4d::Zero();
  for (int a = 0; a < deg + deg2; ++a) {
    const int j = a < deg ? nb[a] : nb2[a - deg];
    if (!(area[j] > 0.0)) continue;
    const double tij = 0.5 * (t[i] + t[j]);
    const Eigen::Vector3d d = points.col(j).cast<double>() - p;
    const double r2 = d.squaredNorm();
    if (r2 >= cut2 * tij) continue;
    const double w = area[i] * area[j] * std::exp(-r2 / (4.0 * tij)) / (4.0 * M_PI * tij * tij);
    const Eigen::Vector2d u(d.dot(e1), d.dot(e2));
    const Eigen::Vector4d phi(u.x(), u.y(), u.x() * u.x() - u.y() * u.y(), 2.0 * u.x() * u.y());
    row.cols.push_back(j);
    row.value.push_back(w);
    row.phi.push_back(phi);
    row.r2.push_back(r2);
    row.diag -= w;
    sym_moment += w * r2;
    first += w * phi;
    // Lower triangle of (w phi) phi^T, as the full outer product computes it (mirrored below).
    const Eigen::Vector4d wphi = w * phi;
    for (int r = 0; r < 4; ++r)
      for (int q = 0; q <= r; ++q) second(r, q) += phi[q] * wphi[r];
  }
  // Quadrature correction of the pointwise row: w'_j = w_j (1 + c . phi_j) with c making the
  // corrected moments of phi vanish. Order 1 (u, v): without it the first-moment error
  // (cell centroids are not the samples) makes the tangential part of Delta x grow like
  // 1 / h. Order 2 (adds the traceless second moments): random samples have
  // <u^2> != <v^2>, which leaks (k1 - k2) into the normal part (a floor of ~2 % in H on
  // the ellipsoid at fixed t / h^2, not shrinking with density).
  for (int r = 1; r < 4; ++r)
    for (int q = 0; q < r; ++q) second(q, r) = second(r, q);
  Eigen::Vector4d c = Eigen::Vector4d::Zero();
  if (params.correction_order > 0) {
    // Scale-free conditioning: phi scaled by powers of the kernel's RMS radius l.
    const double l2 = -row.diag > 0.0 ? (second(0, 0) + second(1, 1)) / (-row.diag) : 0.0;
    if (l2 > 0.0) {
      const Eigen::Vector4d s4(1.0 / std::sqrt(l2), 1.0 / std::sqrt(l2), 1.0 / l2, 1.0 / l2);
      const Eigen::Matrix4d a = s4.asDiagonal() * second * s4.asDiagonal();
      const Eigen::Vector4d rhs = -(s4.asDiagonal() * first);
      if (params.correction_order == 1) {
        const Eigen::LDLT<Eigen::Matrix2d> ldlt(a.topLeftCorner<2, 2>());
        if (ldlt.info() == Eigen::Success && ldlt.rcond() > 1e-8)
          c.head<2>() = s4.head<2>().asDiagonal() * ldlt.solve(rhs.head<2>());
      } else {
        const Eigen::LDLT<Eigen::Matrix4d> ldlt(a);
        if (ldlt.info() == Eigen::Success && wellConditioned(a, ldlt)) c = s4.asDiagonal() * ldlt.solve(rhs);
      }
    }
  }
  const std::size_t kept = row.cols.size();
  row.strong.resize(kept);
  double moment = 0.0;
  for (int attempt = 0; attempt < 2; ++attempt) {
    row.strong_diag = 0.0;
    moment = 0.0;
    for (std::size_t a = 0; a < kept; ++a) {
      const double w = row.value[a] * (1.0 + c.dot(row.phi[a]));
      row.strong[a] = w;
      row.strong_diag -= w;
      moment += w * row.r2[a];
    }
    // A correction that flips the sign of the second moment (a lopsided neighbourhood, e.g.
    // on a boundary) is worse than none.
    if (moment > 0.0 && row.strong_diag < 0.0) break;
    c.setZero();
  }
  const double absolute_scale = 1.0 - truncatedMomentLoss(params.support);
  const double norm = self_normalized ? (moment > 0.0 ? 0.25 * moment : 1.0) : area[i] * absolute_scale;
  for (double& w : row.strong) w /= norm;
  row.strong_diag /= norm;
  if (self_normalized)
    row.mass = sym_moment > 0.0 ? 0.25 * sym_moment : 1.0;
  else
    row.mass = area[i] * absolute_scale;
}

void checkSizes(const char* who, const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                const Eigen::Matrix3Xf& normals) {
  if (points.cols() != graph.size() || normals.cols() != graph.size())
    throw std::invalid_argument(std::string(who) + ": points, graph and normals differ in size");
}

}  // namespace

namespace {

// Sharp and Crane 2020 style: cotan weights of each point's fan in the local Delaunay
// triangulation of its tangent-plane neighbours, symmetrised by averaging the two fans' views of
// an edge, mass = 1/3 of the fan area (the barycentric area of a mesh vertex).
PointLaplacian buildFanLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                 const Eigen::Matrix3Xf& normals, const LaplacianParams& params, int threads) {
  const int n = graph.size();
  PointLaplacian L;
  L.area = Eigen::VectorXd::Zero(n);
  L.t = Eigen::VectorXd::Zero(n);
  L.mass = Eigen::VectorXd::Ones(n);
  // Per point its fan weights to all its graph neighbours (up to 64). Fewer candidates miss
  // Delaunay neighbours: on random planar samples the mean fan area / 3 is 0.86 / 0.95 / 0.99 /
  // 1.005 of the true cell at 12 / 16 / 20 / 24 nearest neighbours.
  int kk = 0;
  for (int i = 0; i < n; ++i) kk = std::max(kk, std::min(graph.degree(i), 64));
  kk = std::max(kk, 1);
  std::vector<double> w(static_cast<std::size_t>(n) * kk, 0.0);
#pragma omp parallel num_threads(threads)
  {
    std::vector<Eigen::Vector2d> q;
#pragma omp for schedule(dynamic, 512)
    for (int pos = 0; pos < n; ++pos) {
      const int i = graph.visit(pos);
      const Eigen::Vector3d nrm = normals.col(i).cast<double>();
      const int deg = std::min(graph.degree(i), kk);
      if (!nrm.allFinite() || deg < 3) continue;
      const double half = tangentNeighbours(points, graph, i, deg, nrm, q);
      const double fan = delaunayFan(q.data(), deg, half, w.data() + static_cast<std::size_t>(i) * kk);
      L.area[i] = fan / 3.0;
    }
  }
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(n) * 14);
  for (int i = 0; i < n; ++i) {
    if (!(L.area[i] > 0.0)) continue;
    const int deg = std::min(graph.degree(i), kk);
    const int* nb = graph.begin(i);
    for (int a = 0; a < deg; ++a) {
      const double x = 0.5 * w[static_cast<std::size_t>(i) * kk + a];
      const int j = nb[a];
      if (!(x > 0.0) || !(L.area[j] > 0.0)) continue;
      trip.emplace_back(i, j, x);
      trip.emplace_back(j, i, x);
      trip.emplace_back(i, i, -x);
      trip.emplace_back(j, j, -x);
    }
  }
  Eigen::SparseMatrix<double> s(n, n);
  s.setFromTriplets(trip.begin(), trip.end());
  L.stiffness = s;
  for (int i = 0; i < n; ++i)
    if (L.area[i] > 0.0) L.mass[i] = L.area[i];
  L.pointwise = L.mass.cwiseInverse().asDiagonal() * L.stiffness;
  // A point whose cell stays open inside its neighbourhood has no closed fan: "undersupported".
  for (int i = 0; i < n; ++i) L.undersupported += !(L.area[i] > 0.0) && graph.degree(i) > 0;
  return L;
}

}  // namespace

PointLaplacian buildPointLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                   const Eigen::Matrix3Xf& normals, const LaplacianParams& params) {
  params.validate();
  checkSizes("buildPointLaplacian", points, graph, normals);
  const int n = graph.size();
  const int threads = resolveThreads(params.threads);
  if (params.weights == LaplacianParams::Weights::DelaunayFan) return buildFanLaplacian(points, graph, normals, params, threads);

  PointLaplacian L;
  L.area = pointAreas(points, graph, normals, params.area_neighbors, threads);
  L.t = kernelTimes(graph, L.area, params);
  // The rows of graph.symmetrized() (neighbours by (distance, index), duplicates dropped),
  // merged per row from the graph's own row and its missingReverse() edges instead of
  // scattering and sorting every edge twice (the sort dominated the assembly).
  const NeighborGraph extra = graph.missingReverse();
  const double cut2 = params.support * params.support;

  // Row i: its neighbours inside the cut, column-sorted, plus the diagonal.
  struct Entry {
    int col;
    double value;
    double strong;
    bool operator<(const Entry& o) const { return col < o.col; }
  };
  std::vector<std::vector<Entry>> rows(n);
  L.mass = Eigen::VectorXd::Ones(n);
  std::vector<char> short_support(n, 0);
#pragma omp parallel num_threads(threads)
  {
    HeatRow hr;
    std::vector<std::pair<float, int>> merged, tail;
    std::vector<int> nb;
#pragma omp for schedule(dynamic, 512)
    for (int pos = 0; pos < n; ++pos) {
      const int i = graph.visit(pos);
      merged.clear();
      tail.clear();
      for (int a = 0; a < graph.degree(i); ++a) merged.emplace_back(graph.sqDistBegin(i)[a], graph.begin(i)[a]);
      for (int a = 0; a < extra.degree(i); ++a) tail.emplace_back(extra.sqDistBegin(i)[a], extra.begin(i)[a]);
      if (!std::is_sorted(merged.begin(), merged.end())) std::sort(merged.begin(), merged.end());
      std::sort(tail.begin(), tail.end());
      const std::size_t head = merged.size();
      merged.insert(merged.end(), tail.begin(), tail.end());
      std::inplace_merge(merged.begin(), merged.begin() + head, merged.end());
      merged.erase(std::unique(merged.begin(), merged.end(),
                               [](const std::pair<float, int>& x, const std::pair<float, int>& y) { return x.second == y.second; }),
                   merged.end());
      nb.clear();
      for (const auto& m : merged) nb.push_back(m.second);
      auto& row = rows[i];
      const int deg = static_cast<int>(nb.size());
      heatKernelRow(i, points, normals, nb.data(), deg, nullptr, 0, L.area, L.t, params, hr);
      row.reserve(hr.cols.size() + 1);
      for (std::size_t a = 0; a < hr.cols.size(); ++a) row.push_back({hr.cols[a], hr.value[a], hr.strong[a]});
      row.push_back({i, hr.diag, hr.strong_diag});
      std::sort(row.begin(), row.end());
      if (!(L.area[i] > 0.0)) continue;
      const double reach2 = deg > 0 ? static_cast<double>(merged.back().first) : 0.0;
      short_support[i] = reach2 < cut2 * L.t[i];
      L.mass[i] = hr.mass;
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

Eigen::MatrixXd applyPointLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                    const Eigen::Matrix3Xf& normals, const Eigen::MatrixXd& f,
                                    const LaplacianParams& params, Eigen::VectorXd* area_out) {
  params.validate();
  checkSizes("applyPointLaplacian", points, graph, normals);
  const int n = graph.size();
  if (f.cols() != n) throw std::invalid_argument("applyPointLaplacian: f must have one column per point");
  const int threads = resolveThreads(params.threads);
  if (params.weights == LaplacianParams::Weights::DelaunayFan) {
    // The symmetrised fan weights need both fans of an edge: assemble (cheap: ~6 entries a row).
    const PointLaplacian L = buildFanLaplacian(points, graph, normals, params, threads);
    if (area_out) *area_out = L.area;
    return (L.pointwise * f.transpose()).transpose();
  }
  // The rows of the symmetric closure: each point's own neighbours plus the points that have it
  // as a neighbour (a tenth more on a kNN graph), without building symmetrized(). Measured
  // (clean ellipsoid, 20k, focal): the graph's own rows alone give the same k rel L2 (0.0255)
  // but twice the max-norm error of k_max (0.17 vs 0.08).
  return detail::applyHeatKernelLaplacian(points, graph, graph.missingReverse(), normals, f, params, area_out);
}

Eigen::MatrixXd detail::applyHeatKernelLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                                 const NeighborGraph& extra, const Eigen::Matrix3Xf& normals,
                                                 const Eigen::MatrixXd& f, const LaplacianParams& params,
                                                 Eigen::VectorXd* area_out) {
  const int n = graph.size();
  const int threads = resolveThreads(params.threads);
  const Eigen::VectorXd area = pointAreas(points, graph, normals, params.area_neighbors, threads);
  const Eigen::VectorXd t = kernelTimes(graph, area, params);
  const int m = static_cast<int>(f.rows());
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(m, n);
#pragma omp parallel num_threads(threads)
  {
    HeatRow hr;
    Eigen::VectorXd acc(m);
#pragma omp for schedule(dynamic, 512)
    for (int pos = 0; pos < n; ++pos) {
      const int i = graph.visit(pos);
      heatKernelRow(i, points, normals, graph.begin(i), graph.degree(i), extra.begin(i), extra.degree(i), area, t, params,
                    hr);
      if (hr.cols.empty()) continue;
      // sum_j w'_j (f_j - f_i): the row sums to zero, so this is the matrix row times f.
      acc.setZero();
      for (std::size_t a = 0; a < hr.cols.size(); ++a) acc.noalias() += hr.strong[a] * (f.col(hr.cols[a]) - f.col(i));
      out.col(i) = acc;
    }
  }
  if (area_out) *area_out = area;
  return out;
}

void detail::heatKernelNormalSums(const Eigen::Matrix3Xf& points, const NeighborGraph& graph, const NeighborGraph& extra,
                                  const Eigen::Matrix3Xf& normals, const LaplacianParams& params, Eigen::VectorXd& area,
                                  Eigen::VectorXd& s, Eigen::VectorXd& q) {
  const int n = graph.size();
  const int threads = resolveThreads(params.threads);
  area = pointAreas(points, graph, normals, params.area_neighbors, threads);
  const Eigen::VectorXd t = kernelTimes(graph, area, params);
  s.resize(n);
  q.resize(n);
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  // f = [x y z nx ny nz] as applyHeatKernelLaplacian's callers build it (columns of invalid
  // points zeroed there; they have no area, so they are in no row and have empty rows).
  auto column = [&](int j) {
    Vector6d c;
    c << points.col(j).cast<double>(), normals.col(j).cast<double>();
    return c;
  };
#pragma omp parallel num_threads(threads)
  {
    HeatRow hr;
    Vector6d acc;
#pragma omp for schedule(dynamic, 512)
    for (int pos = 0; pos < n; ++pos) {
      const int i = graph.visit(pos);
      heatKernelRow(i, points, normals, graph.begin(i), graph.degree(i), extra.begin(i), extra.degree(i), area, t, params,
                    hr);
      acc.setZero();
      if (!hr.cols.empty()) {
        const Vector6d fi = column(i);
        for (std::size_t a = 0; a < hr.cols.size(); ++a) acc.noalias() += hr.strong[a] * (column(hr.cols[a]) - fi);
      }
      const Eigen::Vector3d nrm = normals.col(i).cast<double>();
      s[i] = -acc.head<3>().dot(nrm);
      q[i] = -acc.tail<3>().dot(nrm);
    }
  }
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
