// The per-point differential geometry that every estimator (jet, tensor, focal) writes and the
// crest-line stage reads. One struct so the estimators stay interchangeable.
//
// Sign conventions (see README "Conventions"): normals point outward; convex is positive, so a
// sphere of radius R has k_max = k_min = +1/R. e_max = d k_max / ds along t_max and
// e_min = d k_min / ds along t_min, in the stored orientation of t (flip t, flip e).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace crest {

/// Why a point has no estimate. Stored per point; 0 means the estimate is valid.
enum class EstimateQuality : std::uint8_t {
  Ok = 0,
  NonFinitePoint = 1,     ///< the input point is NaN/Inf
  TooFewNeighbors = 2,    ///< fewer neighbours than the fit needs
  IllConditioned = 3,     ///< the local system is (nearly) singular
  FitFailed = 4,          ///< the solve or the robust iterations failed
  NoNormal = 5,           ///< no normal could be estimated
  Outlier = 6,            ///< the point lies far off the surface its own refit found through its
                          ///< neighbours (JetParams::refit_outlier_cut)
};
const char* toString(EstimateQuality q);

/// Per-point curvature fields, column/entry i belongs to input point i. Invalid points hold
/// NaN in every float field and a non-Ok quality.
struct CurvatureField {
  Eigen::Matrix3Xf normal;   ///< unit outward normal (refined by the estimator)
  Eigen::Matrix3Xf t_max;    ///< unit principal direction of k_max
  Eigen::Matrix3Xf t_min;    ///< unit principal direction of k_min, t_max x t_min = normal
  Eigen::VectorXf k_max;     ///< larger principal curvature (signed)
  Eigen::VectorXf k_min;     ///< smaller principal curvature (signed)
  Eigen::VectorXf e_max;     ///< d k_max / ds along t_max
  Eigen::VectorXf e_min;     ///< d k_min / ds along t_min
  Eigen::VectorXf residual;  ///< fit residual scale (estimator-specific units: length)
  /// Predicted standard deviation of k_max and k_min (1/length) from the covariance of the fit
  /// that produced them, at the scale actually used: sigma^2 (A^T W A)^-1 of the weighted
  /// least-squares jet (sigma = its robust residual scale, W the final IRLS weights), carried
  /// to the curvature along the stored principal direction to first order. It is the variance
  /// of the fit only, not its bias: on clean data the residual is the model error of the
  /// polynomial, so the figure is then a (small) proxy for that error, not a noise level. The
  /// fits of neighbouring points share most of their samples, so their errors are strongly
  /// correlated: averaging n neighbours does not divide the variance by n. Near umbilics the
  /// ordering k_max >= k_min biases both (not included either). The jet estimator fills it
  /// (measured calibrated within ~10 % on noisy spheres and planes, tests/test_jet_fit); the
  /// tensor and focal estimators leave NaN (no fit covariance): consumers must fall back.
  Eigen::VectorXf sigma_k_max;
  Eigen::VectorXf sigma_k_min;
  std::vector<std::uint8_t> quality;  ///< EstimateQuality per point

  int size() const { return static_cast<int>(k_max.size()); }
  bool valid(int i) const { return quality[i] == 0; }
  int countValid() const;
  /// Allocates n entries, all NaN with the given quality.
  void resize(int n, EstimateQuality fill = EstimateQuality::FitFailed);
  /// Marks point i invalid: NaN everywhere, quality q.
  void invalidate(int i, EstimateQuality q);
};

}  // namespace crest
