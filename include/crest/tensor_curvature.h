// Curvature-tensor fitting from normal differences (Rusinkiewicz, "Estimating curvatures and
// their derivatives on triangle meshes", 3DPVT 2004), on neighbour pairs instead of faces:
//
// 1. Per point p, in its tangent frame (u, v) (u x v = n): for each neighbour q with tangent
//    offset x = (u_q, v_q), least squares on the tangential part of the normal difference
//    dn = n_q - n_p ~ II x with II = [[e, f], [f, g]] symmetric (our sign: dn = +II dp, outward
//    normals, so a sphere of radius R gives II = I / R). k_max >= k_min are its eigenvalues.
// 2. Per point, with every neighbour's tensor carried into p's frame by the minimal rotation
//    taking n_q to n_p (as Rusinkiewicz carries face tensors to vertices):
//    dII = II_q - II_p ~ C(x) with the symmetric derivative tensor C = grad II,
//      dII_uu = a u + b v,  dII_uv = b u + c v,  dII_vv = c u + d v,
//    fitted by least squares; in the principal frame e_max = a, e_min = d (the eigenvector's
//    own rotation does not enter at first order because t_max is stationary for II(t, t)).
//
// Normals are re-fitted at each point first (degree-2 jet, as for the focal estimator): the
// finite differences divide normal errors by the spacing, and a PCA normal is the normal of the
// neighbourhood's centroid, not of p.
//
// \note Conventions (DESIGN.md): outward normals, convex positive, k_max >= k_min,
//       t_max x t_min = normal, e = dk/ds along the stored t (flip t, flip e).
#pragma once

#include <crest/curvature_field.h>
#include <crest/neighbor_graph.h>
#include <crest/progress.h>

#include <Eigen/Core>

namespace crest {

struct TensorParams {
  /// Re-fit the normals at each point with a jet of degree normal_degree (2-4) before the
  /// differences; false: use the given normals as they are (they must then be pointwise
  /// estimates: PCA normals bias k by tens of percent).
  bool refine_normals = true;
  /// Degree 3 is 8 % better on clean data (ellipsoid k 0.0160 vs 0.0173) but 3x worse at
  /// 0.2-spacing noise (1.99 vs 0.66): 2.
  int normal_degree = 2;
  /// Neighbours of the tensor fit (stage 1): the first this many of the graph (0 = all).
  int tensor_neighbors = 0;
  /// Neighbours of the derivative fit (stage 2): differencing estimated tensors amplifies their
  /// error by 1 / spacing, so this stage wants a wider neighbourhood (research notes §5.3).
  /// 0 = the graph as given; larger than the graph's degree: a kNN graph of that size is built.
  /// Measured (clean ellipsoid, 20k points, 20-NN graph): |e_min| rel L2 0.196 / 0.111 / 0.089
  /// with 20 / 40 / 60, |e_max| 0.168 / 0.127 / 0.127.
  int derivative_neighbors = 60;
  /// Gaussian weight exp(-|x|^2 / (sigma r)^2) of each pair, r the fit's farthest neighbour;
  /// 0 = uniform weights. 1.0 measured better than uniform on clean data (ellipsoid k rel L2
  /// 0.0173 vs 0.0197), 3 % worse at 0.2-spacing noise.
  double weight_sigma = 1.0;
  /// Noise adaptation. eta = median over the points of the normal fit's RMS residual divided by
  /// twice the mean nearest-neighbour distance (about sigma / mean spacing for noise along the
  /// normal). If eta > noise_threshold, the normals and both stages use a kNN graph of
  /// noisy_neighbors points instead (derivative stage: the larger of it and
  /// derivative_neighbors). Measured (20k points, 0.2-spacing noise, degree-2 normals): ellipsoid
  /// k rel L2 0.66 / 0.17 / 0.093 / 0.063 with 20 / 40 / 60 / 90 neighbours, Monge patch
  /// 1.84 / 0.47 / 0.24 / 0.12; clean data would lose accuracy (ellipsoid 0.017 -> 0.042 at 90),
  /// hence the switch. 0 disables.
  double noise_threshold = 0.05;
  int noisy_neighbors = 90;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Per-point tensor curvature; same output fields and conventions as estimateJetCurvature.
/// `normal_guess` (3 x N, outward, NaN allowed) orients the result. The residual field holds
/// the RMS residual of the stage-1 normal-difference fit (dimensionless: normal units).
/// Independent of `threads`.
CurvatureField estimateTensorCurvature(const Eigen::Matrix3Xf& points, const NeighborGraph& graph,
                                       const Eigen::Matrix3Xf& normal_guess, const TensorParams& params = {},
                                       int threads = 0, const ProgressCallback& progress = {});

}  // namespace crest
