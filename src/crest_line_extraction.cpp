// Explicit instantiations of CrestLineExtraction for the common point types, the
// PointCurvature -> CurvatureField conversion and the subset helpers of setIndices.
#include <crest/crest_line_extraction.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace crest {

CurvatureField toCurvatureField(const pcl::PointCloud<PointCurvature>& cloud) {
  const int n = static_cast<int>(cloud.size());
  CurvatureField f;
  f.resize(n, EstimateQuality::Ok);
  for (int i = 0; i < n; ++i) {
    const PointCurvature& p = cloud[i];
    f.normal.col(i) << p.normal_x, p.normal_y, p.normal_z;
    f.t_max.col(i) << p.tmax_x, p.tmax_y, p.tmax_z;
    f.t_min.col(i) << p.tmin_x, p.tmin_y, p.tmin_z;
    f.k_max[i] = p.k_max;
    f.k_min[i] = p.k_min;
    f.e_max[i] = p.e_max;
    f.e_min[i] = p.e_min;
    f.residual[i] = p.residual;
    // NaN where the estimator has no fit covariance (tensor, focal): the crest significance
    // test then falls back to the local spread of k.
    f.sigma_k_max[i] = p.sigma_k_max;
    f.sigma_k_min[i] = p.sigma_k_min;
    f.quality[i] = static_cast<std::uint8_t>(p.quality);
    const bool finite = f.normal.col(i).allFinite() && f.t_max.col(i).allFinite() && f.t_min.col(i).allFinite() &&
                        std::isfinite(p.k_max) && std::isfinite(p.k_min) && std::isfinite(p.e_max) &&
                        std::isfinite(p.e_min);
    if (p.quality != 0 || !finite)
      f.invalidate(i, p.quality != 0 ? static_cast<EstimateQuality>(p.quality) : EstimateQuality::FitFailed);
  }
  return f;
}

namespace detail {

NeighborGraph restrictGraph(const NeighborGraph& graph, const pcl::Indices& indices, const std::vector<int>& labels) {
  NeighborGraph g;
  const int m = static_cast<int>(indices.size());
  g.offsets.assign(m + 1, 0);
  for (int r = 0; r < m; ++r) {
    const int i = indices[r];
    for (std::int64_t o = graph.offsets[i]; o < graph.offsets[i + 1]; ++o) {
      const int j = labels[graph.indices[o]];
      if (j < 0) continue;
      g.indices.push_back(j);
      g.sq_dists.push_back(graph.sq_dists[o]);
    }
    g.offsets[r + 1] = static_cast<std::int64_t>(g.indices.size());
  }
  return g;
}

}  // namespace detail
}  // namespace crest

#define CREST_INSTANTIATE_CrestLineExtraction(T) template class crest::CrestLineExtraction<T>;
CREST_CRESTLINE_POINT_TYPES(CREST_INSTANTIATE_CrestLineExtraction)
