// Curvature from focal surfaces on the point-cloud Laplacian (the point version that
// Kalogerakis-style estimators are compared against in the focal-surface crest-line paper):
//
//   s = k_max + k_min   = -(Delta r) . n        (mean curvature from positions)
//   q = k_max^2 + k_min^2 = -(Delta n) . n      (from normals)
//   k_max,min = (s +- sqrt(max(0, 2 q - s^2))) / 2
//   f_max = r - n / k_max,  f_min = r - n / k_min   (centres of curvature, our sign)
//
// Delta is the heat-kernel operator of crest/laplacian.h. Per point, the Jacobian J (3 x 2)
// of the focal map over the tangent-plane coordinates (x, y) (x cross y = n) is fitted by least
// squares over the graph neighbours whose curvature has the same sign (focal surfaces go to
// infinity on parabolic lines). In lines-of-curvature coordinates
//   J_max = [ (e_max / k_max^2) n ,  (1 - k_min / k_max) t_min + (dk_max/dt_min / k_max^2) n ],
// so the tangential block of J_max is I - W / k_max (W the shape operator) and the focal area
// element is D_max = J_x x J_y = -e_max (k_max - k_min) / k_max^3 * t_max (DESIGN.md; the sign
// was checked against the exact e of the ellipsoid in tests/test_focal_curvature.cpp). The
// same holds with max and min exchanged.
//
// \note Conventions (DESIGN.md): outward normals, convex positive, k_max >= k_min,
//       t_max x t_min = normal, e = dk/ds along the stored t (flip t, flip e).
#pragma once

#include <crest/curvature_field.h>
#include <crest/laplacian.h>
#include <crest/neighbor_graph.h>
#include <crest/progress.h>

#include <Eigen/Core>

namespace crest {

/// The Laplacian settings FocalParams starts from (support 3.5, see FocalParams::laplacian).
inline LaplacianParams focalLaplacianDefaults() {
  LaplacianParams p;
  p.support = 3.5;
  return p;
}

struct FocalParams {
  /// How e (and t) are read off the fitted focal Jacobian.
  enum class Derivative {
    /// t from the shape operator W = k (I - tangential block of J) averaged over both focal
    /// surfaces; e_max = -(D_max . t_max) k_max^3 / (k_max - k_min) from the focal area element.
    AreaElement,
    /// Same t; e_max = k_max^2 (n . J_max t_max), the normal component of the Jacobian (no
    /// division by k_max - k_min, so it stays finite at umbilics).
    NormalComponent,
  };
  /// The Laplacian. Its kernel is cut at 3.5 sqrt(t) here instead of the Laplacian's default
  /// 5 (the self-normalisation absorbs the cut): on the 20-NN graph no widening is needed.
  /// Measured (clean ellipsoid, 20k points): k rel L2 0.0254 vs 0.0272, 3x less time at 200k
  /// points; the max-norm of e_min is worse (2.8 vs 0.7).
  LaplacianParams laplacian = focalLaplacianDefaults();
  /// Evaluate Delta r and Delta n row by row (applyPointLaplacian: the same rows as the
  /// assembled operator, no symmetrised graph, no sparse matrix). false: assemble
  /// buildPointLaplacian() and multiply. Same result to round-off (tests/test_focal_curvature);
  /// matrix-free is the faster one (apps/bench_estimators).
  bool matrix_free = true;
  /// Project Delta r and Delta n on a normal fitted at the point itself (a degree-2 jet);
  /// false: use the given normals as they are. The PCA normal of a neighbourhood is the normal
  /// at its centroid and biases H by 4-16 % (research notes §3.6), so keep this on unless the
  /// input normals are already point-wise fits.
  bool refine_normals = true;
  /// Degree of that jet (2-4).
  int normal_degree = 2;
  /// One step of neighbour averaging of the positions before anything else (the paper smooths
  /// its meshes). Shrinks curvature by O(spacing^2 k^2), damps noise.
  bool presmooth = false;
  /// Spectral low-pass filter of the positions: keep this many lowest Laplacian eigenvectors
  /// (0 = off). For noisy clouds of moderate size only (cost ~ a sparse Cholesky of N x N plus
  /// Lanczos with 2 x modes vectors). Measured on the ellipsoid with 0.2-spacing noise (on top of
  /// the automatic presmoothing / wider kernel), 1 thread, loaded machine: 5k points, modes
  /// 0 / 50 / 150 / 300: k rel L2 0.315 / 0.295 / 0.253 / 0.265, points without an estimate
  /// 138 / 12 / 24 / 42, 0.3 / 1.7 / 3.5 / 48 s; 20k points, 150 modes: k 0.223 vs 0.398 off,
  /// 23 vs 399 invalid, 82 s vs ~1.3 s. Still 4x the tensor estimator's error: off by default.
  int lowpass_modes = 0;
  Derivative derivative = Derivative::NormalComponent;
  /// Neighbours used for the focal Jacobian: the first `jacobian_neighbors` of the graph
  /// (0 = all). At least 3 same-sign neighbours are needed.
  int jacobian_neighbors = 0;
  /// Noise adaptation. eta = median over the points of the RMS residual
  /// of the pointwise normal fits / (2 x mean nearest-neighbour distance), about sigma / mean
  /// spacing for noise along the normal. If eta > noise_threshold, presmooth is switched on and
  /// the kernel widened to noisy_kernel_width. Measured (ellipsoid, 20k points, 0.2-spacing
  /// noise, support 3.5): k rel L2 5.62 as is, 1.00 smoothed, 0.40 smoothed + width 1.5, 0.24
  /// smoothed + width 2.5 (but ~300 neighbours per point); on clean data the same settings
  /// cost 0.025 -> 0.21, hence the switch. 0 disables.
  double noise_threshold = 0.05;
  double noisy_kernel_width = 1.5;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Per-point focal-surface curvature. `graph` gives the Jacobian neighbourhoods (and the
/// normal fits); the Laplacian uses laplacianGraph(), which widens a too-short graph.
/// `normal_guess` (3 x N, outward, NaN allowed) orients the result. The residual field holds
/// the RMS residual of the f_max Jacobian fit (length). Independent of `threads`.
CurvatureField estimateFocalCurvature(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                      const Eigen::Matrix3Xf& normal_guess, const FocalParams& params = {},
                                      int threads = 0, const ProgressCallback& progress = {});

/// The normals the estimators project on: a least-squares height polynomial of the given degree
/// at each point (no IRLS, no adaptive scale; the normal of a plain osculating jet) over the graph neighbourhood, oriented like `normal_guess`; points whose fit
/// fails keep their guess. `residual` (optional, size N): RMS height residual of each fit
/// (length; NaN where it failed) - a per-point noise estimate.
Eigen::Matrix3Xf pointwiseNormals(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                  const Eigen::Matrix3Xf& normal_guess, int degree = 2, int threads = 0,
                                  Eigen::VectorXf* residual = nullptr);

}  // namespace crest
