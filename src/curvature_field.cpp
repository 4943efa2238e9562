#include <crest/curvature_field.h>

#include <algorithm>
#include <limits>

namespace crest {

const char* toString(EstimateQuality q) {
  switch (q) {
    case EstimateQuality::Ok: return "ok";
    case EstimateQuality::NonFinitePoint: return "non-finite point";
    case EstimateQuality::TooFewNeighbors: return "too few neighbours";
    case EstimateQuality::IllConditioned: return "ill-conditioned";
    case EstimateQuality::FitFailed: return "fit failed";
    case EstimateQuality::NoNormal: return "no normal";
    case EstimateQuality::Outlier: return "outlier";
  }
  return "unknown";
}

int CurvatureField::countValid() const {
  return static_cast<int>(std::count(quality.begin(), quality.end(), std::uint8_t(0)));
}

void CurvatureField::resize(int n, EstimateQuality fill) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  normal.setConstant(3, n, nan);
  t_max.setConstant(3, n, nan);
  t_min.setConstant(3, n, nan);
  k_max.setConstant(n, nan);
  k_min.setConstant(n, nan);
  e_max.setConstant(n, nan);
  e_min.setConstant(n, nan);
  residual.setConstant(n, nan);
  sigma_k_max.setConstant(n, nan);
  sigma_k_min.setConstant(n, nan);
  quality.assign(n, static_cast<std::uint8_t>(fill));
}

void CurvatureField::invalidate(int i, EstimateQuality q) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  normal.col(i).setConstant(nan);
  t_max.col(i).setConstant(nan);
  t_min.col(i).setConstant(nan);
  k_max[i] = k_min[i] = e_max[i] = e_min[i] = residual[i] = sigma_k_max[i] = sigma_k_min[i] = nan;
  quality[i] = static_cast<std::uint8_t>(q);
}

}  // namespace crest
