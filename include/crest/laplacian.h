// Point-cloud Laplace-Beltrami operator on the neighbour graph: heat-kernel weights with a
// per-point area estimate (Belkin, Sun, Wang, "Constructing Laplace operator from point clouds
// in R^d", SODA 2009), symmetrised as in Liu, Prabhakaran, Guo, "Point-Based Manifold
// Harmonics" (TVCG 2012) so that its spectrum is real and Spectra can compute it.
//
// Operator (strong form, acting on per-point values f):
//   (L f)_i = (1 / M_i) sum_j S_ij (f_j - f_i),   S_ij = A_i A_j G_ij,
//   G_ij = exp(-|p_i - p_j|^2 / (4 t_ij)) / (4 pi t_ij^2),  t_ij = (t_i + t_j) / 2,
// truncated at |p_i - p_j| < support * sqrt(t_ij). A_i is the area of p_i's Voronoi cell in its
// own tangent plane. Why this converges to div grad: the 2D heat kernel H_t = G t satisfies
// int H_t(y) (f(y) - f(0)) dy = t Delta f + O(t^2), so sum_j A_j G_ij (f_j - f_i) -> Delta f(p_i)
// (Absolute normalisation, M_i = A_i corrected for the truncated part of the kernel). The
// SelfNormalized variant divides instead by the measured second moment,
// M_i = (1/4) sum_j S_ij |p_i - p_j|^2, which is exact for quadratics whatever the truncation
// and cancels most of the area-estimate error; both are negative semidefinite and satisfy
// Delta x = -2 H n (unit sphere: Delta x = -2 x) in the limit.
//
// \note Delta = div grad (negative semidefinite): eigenvalues of -L are >= 0; on the unit
//       sphere they approach l (l + 1) with multiplicity 2 l + 1.
#pragma once

#include <crest/neighbor_graph.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace crest {

struct LaplacianParams {
  /// Which weights.
  enum class Weights {
    HeatKernel,   ///< the heat-kernel operator above (default: measured better, see below)
    /// Cotan weights of each point's fan in the Delaunay triangulation of its tangent-plane
    /// neighbours (all its graph neighbours, up to 64: give it >= 20), symmetrised by averaging both fans of an edge,
    /// mass = 1/3 of the fan area: the local-triangulation point-cloud Laplacian of Sharp and
    /// Crane (2020) without their tufted-cover intrinsic Delaunay flips. Positive weights,
    /// symmetric; kernel_width, support, normalization and correction_order do not apply.
    /// Compared with HeatKernel in tests/test_laplacian.cpp and tests/test_focal_curvature.cpp.
    DelaunayFan,
  };
  Weights weights = Weights::HeatKernel;
  enum class Normalization {
    Absolute,        ///< Belkin's 1 / (4 pi t^2) with the analytic truncation correction
    SelfNormalized,  ///< divide by the measured kernel second moment (default: measured better)
  };
  /// sqrt(t_i) in units of the local spacing h_i (h_i^2 = mean tangent-plane Voronoi area
  /// over the point's nearest neighbours). Larger: smoother, more bias, more neighbours
  /// (laplacianNeighbors: 63 at 0.8); smaller: the quadrature over the samples fails.
  /// Measured (ellipsoid, relative RMS of H at 5k/20k/80k points): 0.6 -> 1.3/0.6/1.7 % (rows
  /// break down), 0.8 -> 1.2/0.45/0.21 %, 1.0 -> 1.5/0.45/0.19 %, 1.4 -> 2.6/0.7/0.2 %.
  double kernel_width = 0.8;
  /// The kernel is cut at support * sqrt(t). 5 keeps the lost second moment at 1.4 %
  /// (research notes §3.6: cutting at 3 sqrt(t) loses 34 %).
  double support = 5.0;
  Normalization normalization = Normalization::SelfNormalized;
  /// Nearest neighbours that clip each tangent-plane Voronoi cell (the cell of a point is
  /// bounded after ~6-10 neighbours; 16 leaves margin for irregular sampling).
  int area_neighbors = 16;
  /// Pointwise operator only (apply()): reweight each row w_j -> w_j (1 + c . phi(u_j)) so the
  /// weighted tangent-plane moments of phi vanish. 0: none; 1: phi = (u, v), without which the
  /// tangential part of Delta x grows like 1 / spacing; 2 (default): also the traceless second
  /// moments (u^2 - v^2, 2uv), without which the normal part has a density-independent error
  /// floor of ~2 % in H on the ellipsoid (measured in tests/test_laplacian).
  int correction_order = 2;
  int threads = 0;  ///< <= 0: OpenMP default. Results do not depend on it.
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// The assembled operator: the symmetric form L = M^-1 S (S symmetric, rows summing to zero,
/// off-diagonal >= 0) for spectra, and the pointwise operator (same pattern, first-order
/// corrected rows, rows summing to zero) for evaluating Delta f at the points.
struct PointLaplacian {
  Eigen::SparseMatrix<double, Eigen::RowMajor> stiffness;  ///< S, N x N
  Eigen::SparseMatrix<double, Eigen::RowMajor> pointwise;  ///< the operator apply() uses
  Eigen::VectorXd mass;   ///< M_i > 0 (1 for points without an estimate)
  Eigen::VectorXd area;   ///< A_i, tangent-plane Voronoi area (0 for invalid points)
  Eigen::VectorXd t;      ///< heat-kernel time t_i (length^2)
  /// Points whose graph neighbourhood ends before support * sqrt(t_i): their kernel is
  /// truncated early. laplacianGraph() widens the graph so that this stays ~0.
  int undersupported = 0;

  int size() const { return static_cast<int>(mass.size()); }
  /// Delta f at the points (pointwise operator) for f of size N x m (one function per column).
  Eigen::MatrixXd apply(const Eigen::MatrixXd& f) const;
};

/// Tangent-plane Voronoi cell area of every point among its nearest `area_neighbors`
/// neighbours (cells are capped by a square of half-width the farthest of those neighbours,
/// so boundary points get a finite area). Points with a NaN normal get 0.
Eigen::VectorXd pointAreas(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                           const Eigen::Matrix3Xf& normals, int area_neighbors = 16, int threads = 0);

/// Neighbours per point needed to reach support * sqrt(t) on a uniform sampling
/// (pi support^2 kernel_width^2 points, plus 25 % margin for sampling irregularity).
int laplacianNeighbors(const LaplacianParams& params);

/// Whether `graph`'s neighbourhoods fall short of the kernel support (more than 1 % of the
/// points below support * sqrt(t) at the mean spacing), i.e. whether laplacianGraph() widens it.
bool laplacianNeedsWidening(const NeighborGraph& graph, const LaplacianParams& params);

/// The graph the Laplacian should be built on: `graph` itself when its neighbourhoods reach
/// the kernel support, otherwise a kNN graph with laplacianNeighbors(params) neighbours.
/// `widened` (optional) tells which happened.
NeighborGraph laplacianGraph(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                             const LaplacianParams& params, bool* widened = nullptr);

/// Assembles the operator on `graph` (any graph; it is symmetrised internally). `normals`
/// (unit, any orientation; NaN = point without an estimate) define the tangent planes of the
/// area estimate.
PointLaplacian buildPointLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                   const Eigen::Matrix3Xf& normals, const LaplacianParams& params = {});

/// Delta f at the points without assembling anything: the pointwise rows of
/// buildPointLaplacian() computed on the fly (over the symmetric closure of `graph`, from
/// graph.missingReverse(); not widened) and applied to f (m x N: one function per row, one point
/// per column, like the point matrix). Equals buildPointLaplacian(...).apply(f^T)^T up to
/// round-off (summation order). `area` (optional) receives A_i.
Eigen::MatrixXd applyPointLaplacian(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                    const Eigen::Matrix3Xf& normals, const Eigen::MatrixXd& f,
                                    const LaplacianParams& params = {}, Eigen::VectorXd* area = nullptr);

/// Smallest eigenpairs of -L, i.e. of the generalised problem -S phi = lambda M phi, computed
/// with Spectra (shift-invert on M^-1/2 (-S) M^-1/2, sparse Cholesky).
struct LaplacianSpectrum {
  Eigen::VectorXd eigenvalues;   ///< ascending, >= 0 (up to round-off)
  Eigen::MatrixXd eigenvectors;  ///< N x count, M-orthonormal: phi^T M phi = I
  bool converged = false;        ///< Spectra reported success
  int iterations = 0;            ///< restarts used by Spectra
};
/// Throws std::invalid_argument if count < 1 or count >= N.
LaplacianSpectrum smallestEigenpairs(const PointLaplacian& laplacian, int count,
                                     double tolerance = 1e-8, int max_iterations = 1000);

}  // namespace crest
